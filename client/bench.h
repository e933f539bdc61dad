#pragma once
// `tryon bench`: a ghz-style load test of one job type against a running server. Each request is
// a full Run stream; the report has ghz's summary plus what ghz cannot give, per-stage timing
// percentiles from the job events and the server-side queue wait.

#include <map>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "client/latency_stats.h"
#include "client/tryon_client.h"
#include "tryon/v1/tryon.pb.h"

namespace tryon::client {

struct BenchOptions {
  int concurrency = 1;         // -c: requests in flight
  int total = 200;             // -n: requests in all (ignored when only -z is given)
  double duration_s = 0;       // -z: stop issuing after this long (0 = no limit)
  double rps = 0;              // --rps: rate limit over all workers (0 = none)
  int connections = 1;         // --connections: TCP connections shared round-robin
  bool connect_first = false;  // --connect-first: connect them before the clock starts
  ConnectionOptions connection;
};

struct BenchReport {
  int concurrency = 0;
  int connections = 0;
  double total_ms = 0;
  double requests_per_second = 0;
  LatencySummary latency_ms;
  std::map<std::string, int> status_codes;  // "OK" -> 198, "RESOURCE_EXHAUSTED" -> 2
  std::map<std::string, int> errors;        // "CODE: message" -> count
  std::map<std::string, LatencySummary> stage_wall_ms;
  LatencySummary queue_ms;
  LatencySummary server_run_ms;
  // Where the time outside the job goes, from the events' server timestamps (whole ms, the
  // machine's wall clock: meaningful when client and server share a host). request: the Run
  // call until the server accepted the job (serialise, send, receive, parse, admit); response:
  // the result event until the stream ended on the client (send, receive, parse the result).
  LatencySummary request_ms;
  LatencySummary response_ms;
};

absl::StatusOr<BenchReport> RunBench(const BenchOptions& options, const v1::JobRequest& request);

std::string FormatBenchSummary(const BenchReport& report);
std::string FormatBenchJson(const BenchReport& report);

}  // namespace tryon::client
