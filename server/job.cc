#include "server/job.h"

#include <algorithm>

#include "server/status_convert.h"

namespace tryon::server {
namespace {

int64_t NowUnixMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace

Job::Job(std::string id, std::string type, v1::JobRequest request, Clock::time_point deadline,
         std::string tenant)
    : id_(std::move(id)),
      type_(std::move(type)),
      tenant_(std::move(tenant)),
      request_(std::move(request)),
      submitted_at_(Clock::now()),
      cancel_(deadline) {}

void Job::Publish(v1::JobEvent event) {
  event.set_job_id(id_);
  event.set_time_unix_ms(NowUnixMs());
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (state_ != v1::JOB_STATE_QUEUED && state_ != v1::JOB_STATE_RUNNING) return;
    if (event.has_stage_finished()) stages_.push_back(event.stage_finished());
    events_.push_back(std::make_shared<const v1::JobEvent>(std::move(event)));
  }
  NotifyListeners();
}

bool Job::MarkRunning() {
  std::lock_guard<std::mutex> lock(mu_);
  if (state_ != v1::JOB_STATE_QUEUED) return false;
  state_ = v1::JOB_STATE_RUNNING;
  return true;
}

bool Job::Finish(const grpc::Status& status, v1::JobResult result) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (state_ != v1::JOB_STATE_QUEUED && state_ != v1::JOB_STATE_RUNNING) return false;
    auto event = std::make_shared<v1::JobEvent>();
    event->set_job_id(id_);
    event->set_time_unix_ms(NowUnixMs());
    if (status.ok()) {
      state_ = v1::JOB_STATE_SUCCEEDED;
      *result.mutable_stages() = {stages_.begin(), stages_.end()};
      *event->mutable_result() = std::move(result);  // moved, not copied: it holds the meshes
      result_event_ = event;
    } else {
      state_ = status.error_code() == grpc::StatusCode::CANCELLED ? v1::JOB_STATE_CANCELLED
                                                                  : v1::JOB_STATE_FAILED;
      *event->mutable_error() = ToJobError(status);
    }
    events_.push_back(std::move(event));
    final_status_ = status;
    finished_at_ = Clock::now();
  }
  NotifyListeners();
  return true;
}

void Job::Cancel() {
  cancel_.Cancel();
  bool queued;
  {
    std::lock_guard<std::mutex> lock(mu_);
    queued = state_ == v1::JOB_STATE_QUEUED;
  }
  if (queued) Finish(grpc::Status(grpc::StatusCode::CANCELLED, "job was cancelled while queued"));
}

bool Job::EventsSince(size_t from, std::vector<EventPtr>* out, grpc::Status* status) const {
  std::lock_guard<std::mutex> lock(mu_);
  for (size_t i = from; i < events_.size(); ++i) out->push_back(events_[i]);
  const bool done = state_ != v1::JOB_STATE_QUEUED && state_ != v1::JOB_STATE_RUNNING;
  if (done) *status = final_status_;
  return done;
}

v1::JobStatus Job::Snapshot(bool include_meshes) const {
  std::lock_guard<std::mutex> lock(mu_);
  v1::JobStatus status;
  status.set_job_id(id_);
  status.set_state(state_);
  status.set_job_type(type_);
  *status.mutable_stages() = {stages_.begin(), stages_.end()};
  if (state_ == v1::JOB_STATE_SUCCEEDED && result_event_ != nullptr) {
    *status.mutable_result() = result_event_->result();
    if (!include_meshes) {
      for (v1::MeshOutput& mesh : *status.mutable_result()->mutable_meshes()) {
        mesh.clear_draco();
        mesh.clear_positions_f32();
      }
    }
  }
  if (state_ == v1::JOB_STATE_FAILED || state_ == v1::JOB_STATE_CANCELLED) {
    *status.mutable_error() = ToJobError(final_status_);
  }
  return status;
}

v1::JobState Job::state() const {
  std::lock_guard<std::mutex> lock(mu_);
  return state_;
}

bool Job::finished() const {
  const v1::JobState s = state();
  return s != v1::JOB_STATE_QUEUED && s != v1::JOB_STATE_RUNNING;
}

Job::Clock::time_point Job::finished_at() const {
  std::lock_guard<std::mutex> lock(mu_);
  return finished_at_;
}

void Job::AddListener(const std::shared_ptr<JobListener>& listener) {
  {
    std::lock_guard<std::recursive_mutex> lock(listeners_mu_);
    listeners_.push_back(listener);
  }
  listener->OnJobUpdated();  // catch up on what happened before it listened
}

void Job::RemoveListener(const JobListener* listener) {
  std::lock_guard<std::recursive_mutex> lock(listeners_mu_);
  std::erase_if(listeners_, [&](const auto& l) { return l.get() == listener; });
}

void Job::NotifyListeners() {
  std::lock_guard<std::recursive_mutex> lock(listeners_mu_);
  // Copy: a listener may remove itself while being notified.
  const std::vector<std::shared_ptr<JobListener>> listeners = listeners_;
  for (const auto& listener : listeners) listener->OnJobUpdated();
}

}  // namespace tryon::server
