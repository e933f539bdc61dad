#include "server/worker_pool.h"

#include <algorithm>

#include "absl/strings/str_cat.h"

namespace tryon::server {

WorkerPool::WorkerPool(int workers, int queue_capacity, RunFn run, TenantLimits tenant_limits)
    : capacity_(queue_capacity), tenant_limits_(tenant_limits), run_(std::move(run)) {
  threads_.reserve(workers);
  for (int i = 0; i < workers; ++i) threads_.emplace_back([this] { Loop(); });
}

WorkerPool::~WorkerPool() { Join(); }

grpc::Status WorkerPool::TrySubmit(std::shared_ptr<Job> job,
                                   const std::function<void(int)>& on_admitted) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (!accepting_) {
      return grpc::Status(grpc::StatusCode::UNAVAILABLE,
                          "server is shutting down and accepts no new jobs; retry on another "
                          "replica");
    }
    if (static_cast<int>(queue_.size()) >= capacity_) {
      return grpc::Status(
          grpc::StatusCode::RESOURCE_EXHAUSTED,
          absl::StrCat("job queue is full (", capacity_, " jobs waiting); back off and retry"));
    }
    if (tenant_limits_.max_queued > 0) {
      const auto queued = std::count_if(queue_.begin(), queue_.end(), [&](const auto& other) {
        return other->tenant() == job->tenant() && !other->finished();
      });
      if (queued >= tenant_limits_.max_queued) {
        return grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                            absl::StrCat("this tenant has ", queued,
                                         " jobs waiting, its limit (--tenant-max-queued); back "
                                         "off and retry"));
      }
    }
    on_admitted(static_cast<int>(queue_.size()));
    queue_.push_back(std::move(job));
  }
  cv_.notify_one();
  return grpc::Status::OK;
}

void WorkerPool::StopAccepting() {
  std::lock_guard<std::mutex> lock(mu_);
  accepting_ = false;
}

void WorkerPool::CancelAll() {
  std::vector<std::shared_ptr<Job>> jobs;
  {
    std::lock_guard<std::mutex> lock(mu_);
    jobs.assign(queue_.begin(), queue_.end());
    jobs.insert(jobs.end(), running_.begin(), running_.end());
  }
  for (const auto& job : jobs) job->Cancel();
}

bool WorkerPool::WaitIdle(std::chrono::steady_clock::time_point deadline) {
  std::unique_lock<std::mutex> lock(mu_);
  return idle_cv_.wait_until(lock, deadline, [this] {
    // Jobs cancelled while queued are finished already; they only wait to be dropped.
    const bool queue_done =
        std::all_of(queue_.begin(), queue_.end(), [](const auto& job) { return job->finished(); });
    return queue_done && running_.empty();
  });
}

void WorkerPool::Join() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (stopping_ && threads_.empty()) return;
    stopping_ = true;
    accepting_ = false;
  }
  cv_.notify_all();
  for (std::thread& t : threads_) {
    if (t.joinable()) t.join();
  }
  threads_.clear();
}

int WorkerPool::queue_depth() const {
  std::lock_guard<std::mutex> lock(mu_);
  return static_cast<int>(queue_.size());
}

std::deque<std::shared_ptr<Job>>::iterator WorkerPool::NextRunnableLocked() {
  if (tenant_limits_.max_running <= 0) return queue_.begin();
  return std::find_if(queue_.begin(), queue_.end(), [&](const std::shared_ptr<Job>& job) {
    // A job cancelled while queued finishes at once: let it through to be dropped.
    if (job->finished()) return true;
    const auto running = std::count_if(running_.begin(), running_.end(), [&](const auto& other) {
      return other->tenant() == job->tenant();
    });
    return running < tenant_limits_.max_running;
  });
}

void WorkerPool::Loop() {
  for (;;) {
    std::shared_ptr<Job> job;
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [this] {
        return (stopping_ && queue_.empty()) || NextRunnableLocked() != queue_.end();
      });
      const auto next = NextRunnableLocked();
      if (next == queue_.end()) return;  // stopping and nothing left
      job = std::move(*next);
      queue_.erase(next);
      running_.push_back(job);
      ++busy_;
    }
    if (job->MarkRunning()) run_(job);
    {
      std::lock_guard<std::mutex> lock(mu_);
      std::erase(running_, job);
      --busy_;
    }
    idle_cv_.notify_all();
    // A tenant below its running limit again may unblock a job another worker skipped.
    if (tenant_limits_.max_running > 0) cv_.notify_all();
  }
}

}  // namespace tryon::server
