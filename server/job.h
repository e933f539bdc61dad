#pragma once
// Job: one submitted request and everything that happens to it. It owns the append-only event
// history that Run and Watch streams replay, the cancel token the worker polls, and the final
// status. Thread-safe: the worker appends, any number of streams read.

#include <chrono>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
#include <vector>

#include <grpcpp/support/status.h>

#include "core/util/cancel_token.h"
#include "tryon/v1/tryon.pb.h"

namespace tryon::server {

// Woken whenever a job gains events or finishes. Called without the job's lock held.
class JobListener {
 public:
  virtual ~JobListener() = default;
  virtual void OnJobUpdated() = 0;
};

class Job {
 public:
  using Clock = std::chrono::steady_clock;

  // `tenant`: who submitted it (TenantAuth; "" without authentication): only that tenant sees it.
  Job(std::string id, std::string type, v1::JobRequest request, Clock::time_point deadline,
      std::string tenant = "");

  const std::string& id() const { return id_; }
  const std::string& type() const { return type_; }
  const std::string& tenant() const { return tenant_; }
  const v1::JobRequest& request() const { return request_; }
  util::CancelToken& cancel_token() { return cancel_; }
  Clock::time_point submitted_at() const { return submitted_at_; }

  // Asset bytes the request names by SHA-256, resolved at admission so eviction from the asset
  // store cannot pull them away from a queued job.
  using AssetMap = std::unordered_map<std::string, std::shared_ptr<const std::string>>;
  void PinAssets(AssetMap assets) { assets_ = std::move(assets); }
  const AssetMap& assets() const { return assets_; }

  // Appends an event (job id and timestamp filled in) and wakes the listeners.
  void Publish(v1::JobEvent event);

  // QUEUED -> RUNNING. False when the job already finished (cancelled while queued).
  bool MarkRunning();

  // Ends the job once: OK -> SUCCEEDED, CANCELLED -> CANCELLED, anything else FAILED. A non-OK
  // status also appends an error event. Later calls are ignored (returns false).
  bool Finish(const grpc::Status& status, v1::JobResult result = {});

  // Requests cancellation. A queued job finishes at once; a running one at its next check.
  void Cancel();

  // Appends events [from, end) to `out`, shared with the job's history (the result event holds
  // the encoded meshes: streams write it without copying). Returns true once the job is finished
  // and `from` is past the last event, with the final status in `status`.
  using EventPtr = std::shared_ptr<const v1::JobEvent>;
  bool EventsSince(size_t from, std::vector<EventPtr>* out, grpc::Status* status) const;

  v1::JobStatus Snapshot(bool include_meshes) const;
  v1::JobState state() const;
  bool finished() const;
  Clock::time_point finished_at() const;

  void AddListener(const std::shared_ptr<JobListener>& listener);
  void RemoveListener(const JobListener* listener);

 private:
  void NotifyListeners();

  const std::string id_;
  const std::string type_;
  const std::string tenant_;
  const v1::JobRequest request_;
  const Clock::time_point submitted_at_;
  util::CancelToken cancel_;
  AssetMap assets_;

  mutable std::mutex mu_;
  v1::JobState state_ = v1::JOB_STATE_QUEUED;
  std::vector<EventPtr> events_;
  std::vector<v1::StageTiming> stages_;
  EventPtr result_event_;  // the final event of a successful job; Snapshot reads its result
  grpc::Status final_status_;
  Clock::time_point finished_at_{};

  // Separate from mu_ so listeners may read events while being notified, and so that removing
  // a listener waits for a notification in flight (the listener can then be destroyed safely).
  mutable std::recursive_mutex listeners_mu_;
  std::vector<std::shared_ptr<JobListener>> listeners_;
};

}  // namespace tryon::server
