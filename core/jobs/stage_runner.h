#pragma once
// StageRunner runs a job's stages in order: it checks the cancel token before each one, times it
// (wall and thread CPU), and reports start and finish to the observer. A stage is a callable
// taking a StageStats& to fill and returning absl::Status.

#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "core/jobs/stage_report.h"
#include "core/util/cancel_token.h"

namespace tryon::jobs {

// The token lives on the ground floor (core/util) so every algorithm can poll it; jobs code
// names it as its own.
using util::CancelToken;
using util::NeverCancelled;

class StageStats {
 public:
  void Set(std::string key, double value) { stats_.emplace_back(std::move(key), value); }
  std::vector<std::pair<std::string, double>> Take() { return std::move(stats_); }

 private:
  std::vector<std::pair<std::string, double>> stats_;
};

class StageRunner {
 public:
  StageRunner(JobObserver& observer, const CancelToken& cancel)
      : observer_(observer), cancel_(cancel) {}

  template <typename StageFn>
  absl::Status Run(const std::string& name, StageFn&& stage) {
    if (absl::Status s = cancel_.Check(); !s.ok()) return s;
    observer_.OnStageStarted(name);
    const Clock clock = Clock::Start();
    StageStats stats;
    absl::Status status = stage(stats);
    if (!status.ok()) return status;
    StageReport report{name, clock.WallMs(), clock.CpuMs(), stats.Take()};
    observer_.OnStageFinished(report);
    reports_.push_back(std::move(report));
    return absl::OkStatus();
  }

  const CancelToken& cancel() const { return cancel_; }
  JobObserver& observer() { return observer_; }
  const std::vector<StageReport>& reports() const { return reports_; }

 private:
  struct Clock {
    static Clock Start();
    double WallMs() const;
    double CpuMs() const;
    double wall_start_ns;
    double cpu_start_ns;
  };

  JobObserver& observer_;
  const CancelToken& cancel_;
  std::vector<StageReport> reports_;
};

}  // namespace tryon::jobs
