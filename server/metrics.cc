#include "server/metrics.h"

#include <mutex>

#include <prometheus/collectable.h>
#include <prometheus/exposer.h>
#include <prometheus/metric_family.h>
#include <prometheus/text_serializer.h>

namespace tryon::server {
namespace {

using prometheus::ClientMetric;
using prometheus::MetricFamily;
using prometheus::MetricType;

// Seconds, from a 2 ms stage to a 5-minute job.
const prometheus::Histogram::BucketBoundaries kDurationBuckets = {
    0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60, 120, 300};

MetricFamily Family(std::string name, std::string help, MetricType type) {
  MetricFamily family;
  family.name = std::move(name);
  family.help = std::move(help);
  family.type = type;
  return family;
}

ClientMetric Sample(double value, MetricType type, std::vector<ClientMetric::Label> labels = {}) {
  ClientMetric metric;
  metric.label = std::move(labels);
  if (type == MetricType::Counter) {
    metric.counter.value = value;
  } else {
    metric.gauge.value = value;
  }
  return metric;
}

}  // namespace

class Metrics::StateCollector : public prometheus::Collectable {
 public:
  void Set(StateProbes probes) {
    std::lock_guard<std::mutex> lock(mu_);
    probes_ = std::move(probes);
  }

  std::vector<MetricFamily> Collect() const override {
    std::lock_guard<std::mutex> lock(mu_);
    std::vector<MetricFamily> out;
    auto gauge = [&](const char* name, const char* help, const std::function<int()>& probe) {
      if (!probe) return;
      MetricFamily f = Family(name, help, MetricType::Gauge);
      f.metric.push_back(Sample(probe(), MetricType::Gauge));
      out.push_back(std::move(f));
    };
    gauge("tryon_queue_depth", "Jobs waiting for a worker.", probes_.queue_depth);
    gauge("tryon_workers_busy", "Workers running a job.", probes_.workers_busy);
    gauge("tryon_workers", "Worker threads.", probes_.workers_total);
    if (probes_.caches.empty()) return out;
    MetricFamily hits =
        Family("tryon_cache_hits_total", "Cache lookups that hit.", MetricType::Counter);
    MetricFamily misses =
        Family("tryon_cache_misses_total", "Cache lookups that missed.", MetricType::Counter);
    MetricFamily evictions =
        Family("tryon_cache_evictions_total", "Entries evicted to stay within the byte bound.",
               MetricType::Counter);
    MetricFamily bytes = Family("tryon_cache_bytes", "Bytes held.", MetricType::Gauge);
    MetricFamily capacity = Family("tryon_cache_capacity_bytes", "Byte bound.", MetricType::Gauge);
    MetricFamily entries = Family("tryon_cache_entries", "Entries held.", MetricType::Gauge);
    for (const auto& [name, probe] : probes_.caches) {
      const util::CacheStats s = probe();
      const std::vector<ClientMetric::Label> label = {{"cache", name}};
      hits.metric.push_back(Sample(static_cast<double>(s.hits), MetricType::Counter, label));
      misses.metric.push_back(Sample(static_cast<double>(s.misses), MetricType::Counter, label));
      evictions.metric.push_back(
          Sample(static_cast<double>(s.evictions), MetricType::Counter, label));
      bytes.metric.push_back(Sample(static_cast<double>(s.bytes), MetricType::Gauge, label));
      capacity.metric.push_back(
          Sample(static_cast<double>(s.capacity_bytes), MetricType::Gauge, label));
      entries.metric.push_back(Sample(static_cast<double>(s.entries), MetricType::Gauge, label));
    }
    for (MetricFamily* f : {&hits, &misses, &evictions, &bytes, &capacity, &entries}) {
      out.push_back(std::move(*f));
    }
    return out;
  }

 private:
  mutable std::mutex mu_;
  StateProbes probes_;
};

Metrics::Metrics()
    : registry_(std::make_shared<prometheus::Registry>()),
      state_(std::make_shared<StateCollector>()),
      jobs_total_(prometheus::BuildCounter()
                      .Name("tryon_jobs_total")
                      .Help("Jobs finished, by job type and gRPC status code.")
                      .Register(*registry_)),
      tenant_jobs_total_(prometheus::BuildCounter()
                             .Name("tryon_tenant_jobs_total")
                             .Help("Jobs finished, by tenant (--auth-tokens), job type and code.")
                             .Register(*registry_)),
      rejected_total_(prometheus::BuildCounter()
                          .Name("tryon_rpc_rejected_total")
                          .Help("Requests refused before a job was created, by method and code.")
                          .Register(*registry_)),
      job_duration_(prometheus::BuildHistogram()
                        .Name("tryon_job_duration_seconds")
                        .Help("Time from a worker taking a job to its end, by job type.")
                        .Register(*registry_)),
      stage_duration_(prometheus::BuildHistogram()
                          .Name("tryon_stage_duration_seconds")
                          .Help("Wall time of each job stage, by job type and stage.")
                          .Register(*registry_)),
      queue_wait_(prometheus::BuildHistogram()
                      .Name("tryon_queue_wait_seconds")
                      .Help("Time a job waited in the queue for a worker.")
                      .Register(*registry_)
                      .Add({}, kDurationBuckets)) {}

Metrics::~Metrics() = default;

void Metrics::SetStateProbes(StateProbes probes) { state_->Set(std::move(probes)); }

int Metrics::Serve(const std::string& address, std::string* error) {
  try {
    exposer_ = std::make_unique<prometheus::Exposer>(address);
  } catch (const std::exception& e) {  // CivetException when the port is taken
    *error = e.what();
    return -1;
  }
  exposer_->RegisterCollectable(registry_);
  exposer_->RegisterCollectable(state_);
  const std::vector<int> ports = exposer_->GetListeningPorts();
  return ports.empty() ? -1 : ports.front();
}

void Metrics::StopServing() { exposer_.reset(); }

void Metrics::JobFinished(const std::string& type, const std::string& code, double seconds,
                          const std::string& tenant) {
  jobs_total_.Add({{"type", type}, {"code", code}}).Increment();
  if (!tenant.empty()) {
    tenant_jobs_total_.Add({{"tenant", tenant}, {"type", type}, {"code", code}}).Increment();
  }
  job_duration_.Add({{"type", type}}, kDurationBuckets).Observe(seconds);
}

void Metrics::StageFinished(const std::string& type, const std::string& stage, double seconds) {
  stage_duration_.Add({{"type", type}, {"stage", stage}}, kDurationBuckets).Observe(seconds);
}

void Metrics::QueueWait(double seconds) { queue_wait_.Observe(seconds); }

void Metrics::RpcRejected(const std::string& method, const std::string& code) {
  rejected_total_.Add({{"method", method}, {"code", code}}).Increment();
}

std::string Metrics::Scrape() const {
  std::vector<MetricFamily> families = registry_->Collect();
  for (MetricFamily& f : state_->Collect()) families.push_back(std::move(f));
  return prometheus::TextSerializer().Serialize(families);
}

}  // namespace tryon::server
