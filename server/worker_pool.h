#pragma once
// WorkerPool: a bounded FIFO of jobs served by a fixed number of threads. Admission control lives
// here: a full queue refuses at once (RESOURCE_EXHAUSTED) instead of letting latency grow without
// bound, and a draining pool refuses with UNAVAILABLE. Per-tenant limits share it fairly: a
// tenant with max_queued jobs waiting is refused (RESOURCE_EXHAUSTED, to that tenant only), and
// a worker skips the jobs of a tenant that has max_running running for the next one of another.

#include <atomic>
#include <condition_variable>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include <grpcpp/support/status.h>

#include "server/job.h"

namespace tryon::server {

// Per tenant (Job::tenant); 0 = no limit.
struct TenantLimits {
  int max_queued = 0;
  int max_running = 0;
};

class WorkerPool {
 public:
  using RunFn = std::function<void(const std::shared_ptr<Job>&)>;

  WorkerPool(int workers, int queue_capacity, RunFn run, TenantLimits tenant_limits = {});
  ~WorkerPool();

  // Queues `job`. `on_admitted(position)` runs before any worker can see the job (position =
  // queued jobs ahead of it), so the job's first event is always its acceptance.
  grpc::Status TrySubmit(std::shared_ptr<Job> job, const std::function<void(int)>& on_admitted);

  // Stops admitting; queued and running jobs go on.
  void StopAccepting();
  // Cancels every queued job (they finish CANCELLED at once) and every running one.
  void CancelAll();
  // Waits until the queue is empty and no worker is busy, or until `deadline`. True when idle.
  bool WaitIdle(std::chrono::steady_clock::time_point deadline);
  // Stops the threads (after they finish their current job).
  void Join();

  int queue_depth() const;
  int busy() const { return busy_.load(); }
  int workers() const { return static_cast<int>(threads_.size()); }
  int capacity() const { return capacity_; }

 private:
  void Loop();
  // The first queued job whose tenant is below max_running, or queue_.end(). Holds mu_.
  std::deque<std::shared_ptr<Job>>::iterator NextRunnableLocked();

  const int capacity_;
  const TenantLimits tenant_limits_;
  const RunFn run_;
  mutable std::mutex mu_;
  std::condition_variable cv_;       // work arrived or stopping
  std::condition_variable idle_cv_;  // a job ended
  std::deque<std::shared_ptr<Job>> queue_;
  std::vector<std::shared_ptr<Job>> running_;
  bool accepting_ = true;
  bool stopping_ = false;
  std::atomic<int> busy_{0};
  std::vector<std::thread> threads_;
};

}  // namespace tryon::server
