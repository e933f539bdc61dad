#pragma once
// Metrics: the service's Prometheus series. Event-driven series (jobs, durations) are recorded as
// they happen; state series (queue depth, busy workers, cache sizes) are read at scrape time
// through gauges callbacks, so they are never stale.

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <prometheus/counter.h>
#include <prometheus/family.h>
#include <prometheus/histogram.h>
#include <prometheus/registry.h>

#include "core/util/lru_cache.h"

namespace prometheus {
class Exposer;
}

namespace tryon::server {

struct StateProbes {
  std::function<int()> queue_depth;
  std::function<int()> workers_busy;
  std::function<int()> workers_total;
  // name -> stats, e.g. {"assets", ...}, {"solvers", ...}
  std::vector<std::pair<std::string, std::function<util::CacheStats()>>> caches;
};

class Metrics {
 public:
  Metrics();
  ~Metrics();

  void SetStateProbes(StateProbes probes);

  // Starts the HTTP exposer on HOST:PORT; returns the bound port, or -1 with `error` set.
  int Serve(const std::string& address, std::string* error);
  // Stops the HTTP exposer (civetweb takes up to 2 s to stop its listener thread).
  void StopServing();

  // `tenant` ("" without --auth-tokens) also counts the job in tryon_tenant_jobs_total: its
  // cardinality is the token file's tenants, which the operator bounds.
  void JobFinished(const std::string& type, const std::string& code, double seconds,
                   const std::string& tenant = "");
  void StageFinished(const std::string& type, const std::string& stage, double seconds);
  void QueueWait(double seconds);
  void RpcRejected(const std::string& method, const std::string& code);

  // The text exposition (what /metrics serves), for tests.
  std::string Scrape() const;

 private:
  class StateCollector;
  std::shared_ptr<prometheus::Registry> registry_;
  std::shared_ptr<StateCollector> state_;
  prometheus::Family<prometheus::Counter>& jobs_total_;
  prometheus::Family<prometheus::Counter>& tenant_jobs_total_;
  prometheus::Family<prometheus::Counter>& rejected_total_;
  prometheus::Family<prometheus::Histogram>& job_duration_;
  prometheus::Family<prometheus::Histogram>& stage_duration_;
  prometheus::Histogram& queue_wait_;
  std::unique_ptr<prometheus::Exposer> exposer_;
};

}  // namespace tryon::server
