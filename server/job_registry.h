#pragma once
// JobRegistry: job id -> Job, for Watch, Get and Cancel. Finished jobs are kept for a while
// (bounded in count and age) so a client can fetch a result after its stream ended. An
// interface, so a shared store (Redis, PostgreSQL) can stand in when replicas scale out.

#include <chrono>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>

#include "server/job.h"

namespace tryon::server {

class JobRegistry {
 public:
  virtual ~JobRegistry() = default;
  virtual void Add(std::shared_ptr<Job> job) = 0;
  virtual std::shared_ptr<Job> Find(const std::string& id) const = 0;
  virtual size_t size() const = 0;

  // Idempotent submits (JobRequest.request_id), atomically: the job that claimed `request_id`
  // before if there is one, else `job` claims it (returns null). A claim lives as long as its
  // job is retained.
  virtual std::shared_ptr<Job> ClaimRequestId(const std::string& request_id,
                                              std::shared_ptr<Job> job) = 0;
  // Drops the claim of `request_id` if `job` holds it (its admission failed).
  virtual void ReleaseRequestId(const std::string& request_id, const Job* job) = 0;
};

class InMemoryJobRegistry : public JobRegistry {
 public:
  InMemoryJobRegistry(size_t max_finished, std::chrono::seconds max_age)
      : max_finished_(max_finished), max_age_(max_age) {}

  void Add(std::shared_ptr<Job> job) override;
  std::shared_ptr<Job> Find(const std::string& id) const override;
  size_t size() const override;
  std::shared_ptr<Job> ClaimRequestId(const std::string& request_id,
                                      std::shared_ptr<Job> job) override;
  void ReleaseRequestId(const std::string& request_id, const Job* job) override;

 private:
  void EvictLocked();

  const size_t max_finished_;
  const std::chrono::seconds max_age_;
  mutable std::mutex mu_;
  std::unordered_map<std::string, std::shared_ptr<Job>> jobs_;
  std::deque<std::string> order_;                                 // submission order, for eviction
  std::unordered_map<std::string, std::shared_ptr<Job>> claims_;  // request_id -> its job
};

}  // namespace tryon::server
