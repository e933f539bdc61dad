#pragma once
// CancelToken: a cheap, thread-safe flag that long-running core code polls between stages and
// inside every iterative loop, so a cancelled or expired job gives its worker back quickly. On the
// ground floor (core/util) so that every algorithm folder may include it without an include
// running up the layers to core/jobs.

#include <atomic>
#include <chrono>
#include <memory>
#include <string>

#include "absl/status/status.h"

namespace tryon::util {

class CancelToken {
 public:
  using Clock = std::chrono::steady_clock;

  CancelToken() = default;
  explicit CancelToken(Clock::time_point deadline) : deadline_(deadline) {}

  // Requests cancellation; the first reason wins (client cancel, Cancel RPC, shutdown).
  void Cancel() { cancelled_.store(true, std::memory_order_relaxed); }

  bool cancelled() const { return cancelled_.load(std::memory_order_relaxed); }
  bool expired() const { return Clock::now() >= deadline_; }

  // OK while the job may go on; CANCELLED or DEADLINE_EXCEEDED once it must stop.
  absl::Status Check() const {
    if (cancelled()) return absl::CancelledError("job was cancelled");
    if (expired()) return absl::DeadlineExceededError("job deadline exceeded");
    return absl::OkStatus();
  }

 private:
  std::atomic<bool> cancelled_{false};
  Clock::time_point deadline_ = Clock::time_point::max();
};

// A token nobody cancels, for callers (tests, benchmarks, CLI tools) that run core code directly.
inline const CancelToken& NeverCancelled() {
  static const CancelToken token;
  return token;
}

}  // namespace tryon::util
