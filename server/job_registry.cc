#include "server/job_registry.h"

namespace tryon::server {

void InMemoryJobRegistry::Add(std::shared_ptr<Job> job) {
  std::lock_guard<std::mutex> lock(mu_);
  order_.push_back(job->id());
  jobs_[job->id()] = std::move(job);
  EvictLocked();
}

std::shared_ptr<Job> InMemoryJobRegistry::Find(const std::string& id) const {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = jobs_.find(id);
  return it == jobs_.end() ? nullptr : it->second;
}

size_t InMemoryJobRegistry::size() const {
  std::lock_guard<std::mutex> lock(mu_);
  return jobs_.size();
}

std::shared_ptr<Job> InMemoryJobRegistry::ClaimRequestId(const std::string& request_id,
                                                         std::shared_ptr<Job> job) {
  std::lock_guard<std::mutex> lock(mu_);
  auto [it, inserted] = claims_.try_emplace(request_id, std::move(job));
  return inserted ? nullptr : it->second;
}

void InMemoryJobRegistry::ReleaseRequestId(const std::string& request_id, const Job* job) {
  std::lock_guard<std::mutex> lock(mu_);
  auto it = claims_.find(request_id);
  if (it != claims_.end() && it->second.get() == job) claims_.erase(it);
}

void InMemoryJobRegistry::EvictLocked() {
  // Walk from the oldest: drop finished jobs that are too old or beyond the count bound.
  // Unfinished jobs are never dropped (their streams and workers still need them).
  size_t finished = 0;
  for (const auto& [id, job] : jobs_) finished += job->finished() ? 1 : 0;
  const auto now = Job::Clock::now();
  for (auto it = order_.begin(); it != order_.end();) {
    auto job_it = jobs_.find(*it);
    if (job_it == jobs_.end()) {
      it = order_.erase(it);
      continue;
    }
    const Job& job = *job_it->second;
    if (job.finished() && (finished > max_finished_ || now - job.finished_at() > max_age_)) {
      // Its request_id goes with it: a later request with that id makes a new job.
      if (const std::string& request_id = job.request().request_id(); !request_id.empty()) {
        auto claim = claims_.find(request_id);
        if (claim != claims_.end() && claim->second.get() == &job) claims_.erase(claim);
      }
      jobs_.erase(job_it);
      it = order_.erase(it);
      --finished;
    } else {
      ++it;
    }
  }
}

}  // namespace tryon::server
