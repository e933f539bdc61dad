#include "client/bench.h"

#include <atomic>
#include <mutex>
#include <optional>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"

namespace tryon::client {
namespace {

using Clock = std::chrono::steady_clock;

struct Sample {
  double latency_ms = 0;
  grpc::StatusCode code = grpc::StatusCode::OK;
  std::string message;
  std::vector<std::pair<std::string, double>> stages;
  double queue_ms = -1;
  double run_ms = -1;
  // Differences of whole-ms server timestamps: may come out slightly negative, kept as they are.
  std::optional<double> request_ms;
  std::optional<double> response_ms;
};

double UnixMs(std::chrono::system_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(t.time_since_epoch()).count();
}

std::string CodeName(grpc::StatusCode code) {
  return absl::StatusCodeToString(static_cast<absl::StatusCode>(code));
}

std::string JsonEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          absl::StrAppendFormat(&out, "\\u%04x", c);
        } else {
          out += c;
        }
    }
  }
  return out;
}

std::string SummaryJson(const LatencySummary& s) {
  std::vector<std::string> pct;
  for (const auto& [p, v] : s.percentiles) pct.push_back(absl::StrFormat("\"p%g\": %.3f", p, v));
  return absl::StrFormat(
      "{\"count\": %d, \"fastest\": %.3f, \"slowest\": %.3f, \"average\": %.3f%s%s}", s.count,
      s.fastest, s.slowest, s.average, pct.empty() ? "" : ", ", absl::StrJoin(pct, ", "));
}

std::string PercentileLine(const LatencySummary& s) {
  std::vector<std::string> parts;
  for (const auto& [p, v] : s.percentiles) parts.push_back(absl::StrFormat("p%g %.2f", p, v));
  return absl::StrJoin(parts, "  ");
}

}  // namespace

absl::StatusOr<BenchReport> RunBench(const BenchOptions& options, const v1::JobRequest& request) {
  if (options.concurrency < 1) return absl::InvalidArgumentError("-c must be >= 1");
  if (options.connections < 1) return absl::InvalidArgumentError("--connections must be >= 1");
  if (options.total < 1 && options.duration_s <= 0) {
    return absl::InvalidArgumentError("give -n >= 1 or -z > 0");
  }
  if (options.rps < 0) return absl::InvalidArgumentError("--rps must be >= 0");
  const bool by_count = options.total > 0;
  const int concurrency =
      by_count ? std::min(options.concurrency, options.total) : options.concurrency;

  std::vector<std::shared_ptr<grpc::Channel>> channels;
  for (int i = 0; i < options.connections; ++i) {
    channels.push_back(MakeChannel(options.connection, i));
  }

  if (options.connect_first) {
    for (const auto& channel : channels) {
      if (!channel->WaitForConnected(std::chrono::system_clock::now() +
                                     options.connection.timeout)) {
        return absl::UnavailableError(
            absl::StrCat("--connect-first: cannot connect to ", options.connection.server));
      }
    }
  }
  std::atomic<int> issued{0};
  std::mutex mu;
  std::vector<Sample> samples;
  const Clock::time_point start = Clock::now();
  const Clock::time_point stop_at =
      options.duration_s > 0 ? start + std::chrono::duration_cast<Clock::duration>(
                                           std::chrono::duration<double>(options.duration_s))
                             : Clock::time_point::max();

  auto worker = [&](int index) {
    TryonClient client(channels[index % channels.size()], options.connection.timeout,
                       options.connection.token);
    for (;;) {
      const int n = issued.fetch_add(1);
      if (by_count && n >= options.total) return;
      if (options.rps > 0) {
        // Request n starts no earlier than n / rps seconds after the start.
        std::this_thread::sleep_until(start + std::chrono::duration_cast<Clock::duration>(
                                                  std::chrono::duration<double>(n / options.rps)));
      }
      if (Clock::now() >= stop_at) return;
      Sample sample;
      const Clock::time_point t0 = Clock::now();
      const double t0_unix_ms = UnixMs(std::chrono::system_clock::now());
      double result_unix_ms = -1;
      grpc::Status status = client.Run(request, [&](const v1::JobEvent& event) {
        if (event.has_accepted()) {
          sample.request_ms = static_cast<double>(event.time_unix_ms()) - t0_unix_ms;
        } else if (event.has_stage_finished()) {
          sample.stages.emplace_back(event.stage_finished().name(),
                                     event.stage_finished().wall_ms());
        } else if (event.has_result()) {
          sample.queue_ms = event.result().queue_ms();
          sample.run_ms = event.result().run_ms();
          result_unix_ms = static_cast<double>(event.time_unix_ms());
        }
      });
      sample.latency_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
      if (result_unix_ms >= 0) {
        sample.response_ms = UnixMs(std::chrono::system_clock::now()) - result_unix_ms;
      }
      sample.code = status.error_code();
      sample.message = status.error_message();
      std::lock_guard<std::mutex> lock(mu);
      samples.push_back(std::move(sample));
    }
  };
  std::vector<std::thread> threads;
  for (int i = 0; i < concurrency; ++i) threads.emplace_back(worker, i);
  for (std::thread& t : threads) t.join();

  BenchReport report;
  report.concurrency = concurrency;
  report.connections = options.connections;
  report.total_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  std::vector<double> latencies, queue, run, request_ms, response_ms;
  std::map<std::string, std::vector<double>> stages;
  for (const Sample& s : samples) {
    latencies.push_back(s.latency_ms);
    ++report.status_codes[CodeName(s.code)];
    if (s.code != grpc::StatusCode::OK) {
      ++report.errors[absl::StrCat(CodeName(s.code), ": ", s.message)];
      continue;
    }
    for (const auto& [name, ms] : s.stages) stages[name].push_back(ms);
    if (s.queue_ms >= 0) queue.push_back(s.queue_ms);
    if (s.run_ms >= 0) run.push_back(s.run_ms);
    if (s.request_ms) request_ms.push_back(*s.request_ms);
    if (s.response_ms) response_ms.push_back(*s.response_ms);
  }
  report.latency_ms = Summarize(latencies);
  report.requests_per_second =
      report.total_ms > 0 ? 1000.0 * static_cast<double>(samples.size()) / report.total_ms : 0;
  for (auto& [name, values] : stages) report.stage_wall_ms[name] = Summarize(std::move(values));
  report.queue_ms = Summarize(std::move(queue));
  report.server_run_ms = Summarize(std::move(run));
  report.request_ms = Summarize(std::move(request_ms));
  report.response_ms = Summarize(std::move(response_ms));
  return report;
}

std::string FormatBenchSummary(const BenchReport& r) {
  std::string out = "\nSummary:\n";
  absl::StrAppendFormat(&out, "  Count:        %d\n", r.latency_ms.count);
  absl::StrAppendFormat(&out, "  Total:        %.2f ms\n", r.total_ms);
  absl::StrAppendFormat(&out, "  Slowest:      %.2f ms\n", r.latency_ms.slowest);
  absl::StrAppendFormat(&out, "  Fastest:      %.2f ms\n", r.latency_ms.fastest);
  absl::StrAppendFormat(&out, "  Average:      %.2f ms\n", r.latency_ms.average);
  absl::StrAppendFormat(&out, "  Requests/sec: %.2f\n", r.requests_per_second);
  absl::StrAppendFormat(&out, "  Concurrency:  %d over %d connection(s)\n", r.concurrency,
                        r.connections);
  out += "\nLatency distribution:\n";
  for (const auto& [p, v] : r.latency_ms.percentiles) {
    absl::StrAppendFormat(&out, "  %g %% in %.2f ms\n", p, v);
  }
  out += "\nStatus code distribution:\n";
  for (const auto& [code, n] : r.status_codes) {
    absl::StrAppendFormat(&out, "  [%s]   %d responses\n", code, n);
  }
  if (!r.errors.empty()) {
    out += "\nError distribution:\n";
    for (const auto& [message, n] : r.errors)
      absl::StrAppendFormat(&out, "  [%d]   %s\n", n, message);
  }
  if (!r.stage_wall_ms.empty()) {
    out += "\nStage wall time, successful jobs (ms):\n";
    for (const auto& [name, s] : r.stage_wall_ms) {
      absl::StrAppendFormat(&out, "  %-10s avg %.2f  %s\n", name, s.average, PercentileLine(s));
    }
    absl::StrAppendFormat(&out, "  %-10s avg %.2f  %s\n", "queue", r.queue_ms.average,
                          PercentileLine(r.queue_ms));
    absl::StrAppendFormat(&out, "  %-10s avg %.2f  %s\n", "server", r.server_run_ms.average,
                          PercentileLine(r.server_run_ms));
    out += "\nOutside the job (ms, from server timestamps: whole ms, same host only):\n";
    absl::StrAppendFormat(&out, "  %-10s avg %.2f  %s\n", "request", r.request_ms.average,
                          PercentileLine(r.request_ms));
    absl::StrAppendFormat(&out, "  %-10s avg %.2f  %s\n", "response", r.response_ms.average,
                          PercentileLine(r.response_ms));
  }
  return out;
}

std::string FormatBenchJson(const BenchReport& r) {
  std::vector<std::string> codes, errors, stages;
  for (const auto& [code, n] : r.status_codes)
    codes.push_back(absl::StrFormat("\"%s\": %d", code, n));
  for (const auto& [m, n] : r.errors)
    errors.push_back(absl::StrFormat("\"%s\": %d", JsonEscape(m), n));
  for (const auto& [name, s] : r.stage_wall_ms) {
    stages.push_back(absl::StrFormat("\"%s\": %s", JsonEscape(name), SummaryJson(s)));
  }
  return absl::StrFormat(
      "{\"count\": %d, \"concurrency\": %d, \"connections\": %d, \"total_ms\": %.3f, "
      "\"requests_per_second\": %.3f, \"latency_ms\": %s, \"status_codes\": {%s}, "
      "\"errors\": {%s}, \"stages_ms\": {%s}, \"queue_ms\": %s, \"server_run_ms\": %s, "
      "\"request_ms\": %s, \"response_ms\": %s}\n",
      r.latency_ms.count, r.concurrency, r.connections, r.total_ms, r.requests_per_second,
      SummaryJson(r.latency_ms), absl::StrJoin(codes, ", "), absl::StrJoin(errors, ", "),
      absl::StrJoin(stages, ", "), SummaryJson(r.queue_ms), SummaryJson(r.server_run_ms),
      SummaryJson(r.request_ms), SummaryJson(r.response_ms));
}

}  // namespace tryon::client
