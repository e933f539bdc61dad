#include "core/jobs/stage_runner.h"

#include <time.h>

namespace tryon::jobs {
namespace {

double NowNs(clockid_t clock) {
  timespec ts{};
  clock_gettime(clock, &ts);
  return static_cast<double>(ts.tv_sec) * 1e9 + static_cast<double>(ts.tv_nsec);
}

}  // namespace

StageRunner::Clock StageRunner::Clock::Start() {
  return Clock{NowNs(CLOCK_MONOTONIC), NowNs(CLOCK_THREAD_CPUTIME_ID)};
}

double StageRunner::Clock::WallMs() const { return (NowNs(CLOCK_MONOTONIC) - wall_start_ns) / 1e6; }

double StageRunner::Clock::CpuMs() const {
  return (NowNs(CLOCK_THREAD_CPUTIME_ID) - cpu_start_ns) / 1e6;
}

}  // namespace tryon::jobs
