#pragma once
// What a job tells the outside world while it runs: stage boundaries with timings and stats,
// and progress inside long stages. The server turns these into JobEvents; tests collect them.

#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace tryon::jobs {

struct StageReport {
  std::string name;
  double wall_ms = 0;
  double cpu_ms = 0;  // CPU time of the calling thread
  std::vector<std::pair<std::string, double>> stats;
};

class JobObserver {
 public:
  virtual ~JobObserver() = default;
  virtual void OnStageStarted(std::string_view /*name*/) {}
  virtual void OnStageFinished(const StageReport& /*report*/) {}
  virtual void OnProgress(double /*fraction*/, std::string_view /*message*/) {}
};

// An observer that only keeps the reports (tests, CLI tools).
class RecordingObserver : public JobObserver {
 public:
  void OnStageFinished(const StageReport& report) override { reports.push_back(report); }
  std::vector<StageReport> reports;
};

}  // namespace tryon::jobs
