#include "server/tryon_service.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <random>

#include <google/protobuf/util/message_differencer.h>
#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "core/body/body_adaptation.h"
#include "server/sha256.h"
#include "server/status_convert.h"

namespace tryon::server {
namespace {

constexpr int kMaxPoses = 256;
constexpr int kMaxMarkers = 1000000;  // marker pairs per transfer job

grpc::Status Invalid(std::string message) {
  return grpc::Status(grpc::StatusCode::INVALID_ARGUMENT, std::move(message));
}

bool IsSha256Hex(const std::string& s) {
  return s.size() == 64 && std::all_of(s.begin(), s.end(), [](char c) {
           return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f');
         });
}

// One tenant's view of the asset store: what its `asset:` references can name.
struct TenantAssets {
  AssetStore& store;
  const std::string& tenant;
  std::shared_ptr<const std::string> Get(const std::string& sha) const {
    return store.Get(tenant, sha);
  }
};

// Checks one MeshInput and pins the asset it names.
grpc::Status CheckMesh(const v1::MeshInput& mesh, const std::string& field,
                       const TenantAssets& assets, Job::AssetMap* pinned) {
  switch (mesh.source_case()) {
    case v1::MeshInput::SOURCE_NOT_SET:
      return Invalid(absl::StrCat(field, " is missing: send its Draco bytes or an asset_sha256"));
    case v1::MeshInput::kDraco:
      if (mesh.draco().empty()) return Invalid(absl::StrCat(field, ".draco is empty"));
      break;
    case v1::MeshInput::kAssetSha256: {
      const std::string& sha = mesh.asset_sha256();
      if (!IsSha256Hex(sha)) {
        return Invalid(absl::StrCat(field, ".asset_sha256 '", sha,
                                    "' is not 64 lowercase hex digits (the id PutAsset returned)"));
      }
      if (pinned->count(sha) == 0) {
        std::shared_ptr<const std::string> bytes = assets.Get(sha);
        if (bytes == nullptr) {
          return grpc::Status(grpc::StatusCode::NOT_FOUND,
                              absl::StrCat(field, ": asset ", sha,
                                           " is unknown (never uploaded, or evicted): upload it "
                                           "again with PutAsset"));
        }
        (*pinned)[sha] = std::move(bytes);
      }
      break;
    }
  }
  if (mesh.expected_vertices() < 0 || mesh.expected_faces() < 0) {
    return Invalid(absl::StrCat(field, ": expected_vertices and expected_faces must be >= 0"));
  }
  return grpc::Status::OK;
}

grpc::Status CheckTransfer(const v1::TransferJob& job, const TenantAssets& assets,
                           Job::AssetMap* pinned) {
  if (auto s = CheckMesh(job.source_reference(), "transfer.source_reference", assets, pinned);
      !s.ok()) {
    return s;
  }
  if (job.source_deformed_size() == 0) {
    return Invalid("transfer.source_deformed is empty: send at least one posed source mesh");
  }
  if (job.source_deformed_size() > kMaxPoses) {
    return Invalid(absl::StrCat("transfer.source_deformed has ", job.source_deformed_size(),
                                " poses; at most ", kMaxPoses, " per job"));
  }
  for (int i = 0; i < job.source_deformed_size(); ++i) {
    if (auto s = CheckMesh(job.source_deformed(i),
                           absl::StrCat("transfer.source_deformed[", i, "]"), assets, pinned);
        !s.ok()) {
      return s;
    }
  }
  if (auto s = CheckMesh(job.target(), "transfer.target", assets, pinned); !s.ok()) return s;
  if (job.has_source_pattern()) {
    if (auto s = CheckMesh(job.source_pattern(), "transfer.source_pattern", assets, pinned);
        !s.ok()) {
      return s;
    }
  }
  if (job.has_target_pattern()) {
    if (auto s = CheckMesh(job.target_pattern(), "transfer.target_pattern", assets, pinned);
        !s.ok()) {
      return s;
    }
  }
  if (!v1::TransferMode_IsValid(job.mode())) {
    return Invalid(absl::StrCat("transfer.mode ", job.mode(), " is not a known TransferMode"));
  }
  if (job.markers_size() > kMaxMarkers) {
    return Invalid(
        absl::StrCat("transfer.markers has ", job.markers_size(), " pairs; at most ", kMaxMarkers));
  }
  for (int i = 0; i < job.markers_size(); ++i) {
    if (job.markers(i).source() < 0 || job.markers(i).target() < 0) {
      return Invalid(absl::StrCat("transfer.markers[", i, "] has a negative vertex index (",
                                  job.markers(i).source(), ", ", job.markers(i).target(), ")"));
    }
  }
  if (job.mode() == v1::TRANSFER_MODE_MARKERS && job.markers_size() == 0) {
    return Invalid("transfer.mode is MARKERS but transfer.markers is empty");
  }
  if (!v1::Smoothing_IsValid(job.options().smoothing())) {
    return Invalid(absl::StrCat("transfer.options.smoothing ", job.options().smoothing(),
                                " is not a known Smoothing value"));
  }
  const int iterations = job.options().smoothing_iterations();
  if (iterations < 0 || iterations > 1000) {
    return Invalid(absl::StrCat("transfer.options.smoothing_iterations must be in [0, 1000], got ",
                                iterations));
  }
  return grpc::Status::OK;
}

grpc::Status CheckFit(const v1::FitJob& job, const TenantAssets& assets, Job::AssetMap* pinned) {
  if (auto s = CheckMesh(job.reference_body(), "fit.reference_body", assets, pinned); !s.ok()) {
    return s;
  }
  if (auto s = CheckMesh(job.garment(), "fit.garment", assets, pinned); !s.ok()) return s;
  if (auto s = CheckMesh(job.target_body(), "fit.target_body", assets, pinned); !s.ok()) return s;
  if (!v1::FitMatching_IsValid(job.options().matching())) {
    return Invalid(
        absl::StrCat("fit.options.matching ", job.options().matching(), " is not a FitMatching"));
  }
  const int steps = job.options().relaxation_steps();
  if (steps < -1 || steps > 1000) {
    return Invalid(absl::StrCat(
        "fit.options.relaxation_steps must be -1 (none), 0 (default) or up to 1000, got ", steps));
  }
  const int rounds = job.options().repair_rounds();
  if (rounds < -1 || rounds > 20) {
    return Invalid(absl::StrCat(
        "fit.options.repair_rounds must be -1 (none), 0 (default) or up to 20, got ", rounds));
  }
  const double clearance = job.options().clearance_mm();
  if (!(clearance >= 0 && clearance <= 50)) {
    return Invalid(absl::StrCat("fit.options.clearance_mm must be in [0, 50] (0 = default 2), got ",
                                clearance));
  }
  return grpc::Status::OK;
}

// Silhouette levels: widths of a person in mm (30..1200: centimetres or metres are refused),
// heights on a person (0..3000 mm), levels by height increasing, names known and unique. The
// body-specific range (knee to cervicale) and ratios are the core's to check.
grpc::Status CheckSilhouette(const v1::AdaptBodyJob& job) {
  constexpr double kMinWidth = 30.0, kMaxWidth = 1200.0, kMaxHeight = 3000.0;
  const std::vector<std::string>& names = body::BodyAdapter::SilhouetteLevelNames();
  double last_height = 0.0;
  std::vector<std::string> seen;
  for (int i = 0; i < job.silhouette_size(); ++i) {
    const v1::SilhouetteLevel& level = job.silhouette(i);
    const std::string field = absl::StrCat("adapt_body.silhouette[", i, "]");
    if (!level.name().empty()) {
      if (std::find(names.begin(), names.end(), level.name()) == names.end()) {
        return Invalid(absl::StrCat(field, ".name '", level.name(), "' is not a named level (",
                                    absl::StrJoin(names, ", "), "); or give height_mm"));
      }
      if (std::find(seen.begin(), seen.end(), level.name()) != seen.end()) {
        return Invalid(absl::StrCat(field, ".name '", level.name(), "' is given twice"));
      }
      seen.push_back(level.name());
    } else {
      if (!std::isfinite(level.height_mm()) || level.height_mm() <= 0.0 ||
          level.height_mm() > kMaxHeight) {
        return Invalid(absl::StrCat(field, ".height_mm must be in (0, ", kMaxHeight,
                                    "] mm above the floor, got ", level.height_mm()));
      }
      if (level.height_mm() <= last_height) {
        return Invalid(absl::StrCat(field, ".height_mm = ", level.height_mm(),
                                    " mm: levels must be given by increasing height (the one "
                                    "before is at ",
                                    last_height, " mm)"));
      }
      last_height = level.height_mm();
    }
    for (const auto& [value, what] :
         {std::pair{level.front_mm(), "front_mm"}, std::pair{level.side_mm(), "side_mm"}}) {
      if (!std::isfinite(value) || value < kMinWidth || value > kMaxWidth) {
        return Invalid(absl::StrCat(field, ".", what, " must be a width in mm within [", kMinWidth,
                                    ", ", kMaxWidth, "], got ", value));
      }
    }
  }
  return grpc::Status::OK;
}

grpc::Status CheckAdaptBody(const v1::AdaptBodyJob& job) {
  if (job.gender().empty()) return Invalid("adapt_body.gender is missing: female or male");
  for (const auto& [name, value] : job.measurements()) {
    if (!std::isfinite(value)) {
      return Invalid(absl::StrCat("adapt_body.measurements['", name, "'] is not a finite number"));
    }
  }
  if (job.pose().has_bvh()) {
    if (job.pose().bvh().bvh().empty()) return Invalid("adapt_body.pose.bvh.bvh is empty");
    if (job.pose().bvh().frame() < 0) return Invalid("adapt_body.pose.bvh.frame must be >= 0");
  }
  if (auto s = CheckSilhouette(job); !s.ok()) return s;
  for (const auto& [bone, q] : job.pose().rotations().rotations()) {
    const double norm2 = q.w() * q.w() + q.x() * q.x() + q.y() * q.y() + q.z() * q.z();
    if (!std::isfinite(norm2) || norm2 < 1e-12) {
      return Invalid(absl::StrCat("adapt_body.pose.rotations['", bone,
                                  "'] is not a usable quaternion (zero or not finite)"));
    }
  }
  return grpc::Status::OK;
}

Job::Clock::time_point Deadline(grpc::CallbackServerContext* context, int64_t timeout_ms) {
  Job::Clock::time_point deadline = Job::Clock::time_point::max();
  const auto grpc_deadline = context->deadline();
  if (grpc_deadline < std::chrono::system_clock::time_point::max() - std::chrono::hours(24)) {
    deadline = Job::Clock::now() + std::chrono::duration_cast<Job::Clock::duration>(
                                       grpc_deadline - std::chrono::system_clock::now());
  }
  if (timeout_ms > 0) {
    deadline = std::min(deadline, Job::Clock::now() + std::chrono::milliseconds(timeout_ms));
  }
  return deadline;
}

// Streams a job's events to one client. Both Run (the client's cancel cancels the job) and
// Watch (it only stops watching) use it. The job wakes it through a Link that OnDone detaches,
// so the job never calls into a destroyed reactor; the Link hands the wake-up to the notifier's
// thread, so the job's worker never calls into gRPC.
class EventStreamReactor : public grpc::ServerWriteReactor<v1::JobEvent> {
 public:
  EventStreamReactor(std::shared_ptr<Job> job, bool owns_job, StreamNotifier& notifier)
      : job_(std::move(job)), owns_job_(owns_job), link_(std::make_shared<Link>(this, notifier)) {
    job_->AddListener(link_);
  }

  void OnWriteDone(bool ok) override {
    {
      std::lock_guard<std::mutex> lock(mu_);
      writing_ = false;
      if (!ok) client_gone_ = true;
    }
    Pump();
  }

  void OnCancel() override {
    if (owns_job_) job_->Cancel();
    {
      std::lock_guard<std::mutex> lock(mu_);
      client_gone_ = true;
    }
    Pump();
  }

  void OnDone() override {
    link_->Detach();
    job_->RemoveListener(link_.get());
    delete this;
  }

 private:
  class Link : public JobListener, public std::enable_shared_from_this<Link> {
   public:
    Link(EventStreamReactor* reactor, StreamNotifier& notifier)
        : reactor_(reactor), notifier_(notifier) {}
    // On the job's thread: one wake-up in flight at a time; it reads every event published
    // until it runs, and one published after it started posts the next.
    void OnJobUpdated() override {
      if (pump_posted_.exchange(true)) return;
      notifier_.Post([self = shared_from_this()] {
        self->pump_posted_ = false;
        self->Pump();
      });
    }
    void Detach() {
      std::lock_guard<std::recursive_mutex> lock(mu_);
      reactor_ = nullptr;
    }

   private:
    void Pump() {
      std::lock_guard<std::recursive_mutex> lock(mu_);
      if (reactor_ != nullptr) reactor_->Pump();
    }

    std::recursive_mutex mu_;
    EventStreamReactor* reactor_;
    StreamNotifier& notifier_;
    std::atomic<bool> pump_posted_{false};
  };

  // Writes the next event, or finishes once the job has ended and every event went out. At
  // most one write is in flight. Touches no member after Finish/StartWrite (they may complete
  // inline and destroy this reactor).
  void Pump() {
    std::unique_lock<std::mutex> lock(mu_);
    if (writing_ || finishing_) return;
    if (client_gone_) {
      finishing_ = true;
      lock.unlock();
      Finish(grpc::Status(grpc::StatusCode::CANCELLED, "client cancelled"));
      return;
    }
    grpc::Status final_status;
    bool done = false;
    if (pending_.empty()) {
      std::vector<Job::EventPtr> fresh;
      done = job_->EventsSince(next_, &fresh, &final_status);
      next_ += fresh.size();
      for (Job::EventPtr& e : fresh) pending_.push_back(std::move(e));
    }
    if (pending_.empty()) {
      if (!done) return;
      finishing_ = true;
      lock.unlock();
      Finish(final_status);
      return;
    }
    current_ = std::move(pending_.front());
    pending_.pop_front();
    writing_ = true;
    const v1::JobEvent* event = current_.get();  // shared with the job's history, not copied
    lock.unlock();
    StartWrite(event);
  }

  const std::shared_ptr<Job> job_;
  const bool owns_job_;
  const std::shared_ptr<Link> link_;
  std::mutex mu_;
  std::deque<Job::EventPtr> pending_;
  Job::EventPtr current_;  // the event in flight, kept alive until its write is done
  size_t next_ = 0;
  bool writing_ = false;
  bool finishing_ = false;
  bool client_gone_ = false;
};

class FailedStreamReactor : public grpc::ServerWriteReactor<v1::JobEvent> {
 public:
  explicit FailedStreamReactor(const grpc::Status& status) { Finish(status); }
  void OnDone() override { delete this; }
};

// An upload refused before its first chunk (UNAUTHENTICATED).
class FailedReadReactor : public grpc::ServerReadReactor<v1::AssetChunk> {
 public:
  explicit FailedReadReactor(const grpc::Status& status) { Finish(status); }
  void OnDone() override { delete this; }
};

class PutAssetReactor : public grpc::ServerReadReactor<v1::AssetChunk> {
 public:
  PutAssetReactor(const ServiceLimits& limits, AssetStore& assets, std::string tenant,
                  Metrics& metrics, v1::AssetRef* response)
      : limits_(limits),
        assets_(assets),
        tenant_(std::move(tenant)),
        metrics_(metrics),
        response_(response) {
    StartRead(&chunk_);
  }

  void OnReadDone(bool ok) override {
    if (!ok) return Complete();
    const int64_t size = static_cast<int64_t>(chunk_.data().size());
    if (size > limits_.max_chunk_bytes) {
      return Fail(Invalid(absl::StrCat("PutAsset chunk of ", size, " bytes is over the ",
                                       limits_.max_chunk_bytes, "-byte chunk limit")));
    }
    if (static_cast<int64_t>(bytes_.size()) + size > limits_.max_asset_bytes) {
      return Fail(grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                               absl::StrCat("asset is over the ", limits_.max_asset_bytes,
                                            "-byte limit (--max-message-mb)")));
    }
    bytes_ += chunk_.data();
    sha_.Update(chunk_.data());
    StartRead(&chunk_);
  }

  void OnCancel() override { Fail(grpc::Status(grpc::StatusCode::CANCELLED, "client cancelled")); }
  void OnDone() override { delete this; }

 private:
  void Complete() {
    if (bytes_.empty()) return Fail(Invalid("PutAsset received no bytes"));
    const std::string sha = sha_.FinalHex();
    response_->set_sha256(sha);
    response_->set_size_bytes(static_cast<int64_t>(bytes_.size()));
    spdlog::info("asset {} stored ({} bytes){}", sha, bytes_.size(),
                 tenant_.empty() ? "" : absl::StrCat(" for tenant ", tenant_));
    assets_.Put(tenant_, sha, std::make_shared<const std::string>(std::move(bytes_)));
    Fail(grpc::Status::OK);
  }

  void Fail(const grpc::Status& status) {
    std::lock_guard<std::mutex> lock(mu_);
    if (finished_) return;
    finished_ = true;
    if (!status.ok()) metrics_.RpcRejected("PutAsset", StatusCodeName(status.error_code()));
    Finish(status);
  }

  const ServiceLimits limits_;
  AssetStore& assets_;
  const std::string tenant_;
  Metrics& metrics_;
  v1::AssetRef* response_;
  v1::AssetChunk chunk_;
  std::string bytes_;
  Sha256 sha_;
  std::mutex mu_;
  bool finished_ = false;
};

}  // namespace

std::string TryonService::NewJobId() {
  static thread_local std::mt19937_64 rng(std::random_device{}());
  return absl::StrFormat("j%06d-%08x", next_job_.fetch_add(1) % 1000000,
                         static_cast<uint32_t>(rng()));
}

absl::StatusOr<std::string> TryonService::Authenticate(grpc::CallbackServerContext* context,
                                                       const char* rpc) {
  absl::StatusOr<std::string> tenant = auth_.Authenticate(*context);
  if (!tenant.ok()) {
    metrics_.RpcRejected(rpc, "UNAUTHENTICATED");
    spdlog::warn("{} from {} refused UNAUTHENTICATED: {}", rpc, context->peer(),
                 std::string(tenant.status().message()));
  }
  return tenant;
}

grpc::Status TryonService::Admit(grpc::CallbackServerContext* context, const std::string& tenant,
                                 const v1::JobRequest& request, std::shared_ptr<Job>* job_out,
                                 int* position_out, bool* existing_out) {
  *existing_out = false;
  const TenantAssets assets{assets_, tenant};
  std::string type;
  Job::AssetMap pinned;
  switch (request.job_case()) {
    case v1::JobRequest::kTransfer:
      type = "transfer";
      if (auto s = CheckTransfer(request.transfer(), assets, &pinned); !s.ok()) return s;
      break;
    case v1::JobRequest::kAdaptBody:
      type = "adapt_body";
      if (auto s = CheckAdaptBody(request.adapt_body()); !s.ok()) return s;
      if (auto s = ToGrpcStatus(body_models_.CheckTemplate(request.adapt_body().template_name()));
          !s.ok()) {
        return s;
      }
      break;
    case v1::JobRequest::kFit:
      type = "fit";
      if (auto s = CheckFit(request.fit(), assets, &pinned); !s.ok()) return s;
      break;
    case v1::JobRequest::JOB_NOT_SET:
      return Invalid("JobRequest names no job: set one of transfer, adapt_body, fit");
  }
  const int bits = request.output().position_quantization_bits();
  if (bits != 0 && (bits < 8 || bits > 30)) {
    return Invalid(
        absl::StrCat("output.position_quantization_bits must be 0 (lossless) or 8..30, "
                     "got ",
                     bits));
  }
  if (request.output().format() != v1::MESH_FORMAT_DRACO &&
      request.output().format() != v1::MESH_FORMAT_GLB) {
    return Invalid(absl::StrCat("output.format ", request.output().format(),
                                " is not a format: MESH_FORMAT_DRACO (0) or MESH_FORMAT_GLB (1)"));
  }
  if (request.output().glb_uncompressed() && request.output().format() != v1::MESH_FORMAT_GLB) {
    return Invalid("output.glb_uncompressed is for output.format MESH_FORMAT_GLB");
  }
  if (request.output().glb_with_body() && (request.output().format() != v1::MESH_FORMAT_GLB ||
                                           request.job_case() != v1::JobRequest::kFit)) {
    return Invalid("output.glb_with_body is for fit jobs with output.format MESH_FORMAT_GLB");
  }
  if (request.output().raw_positions()) {
    if (request.output().format() == v1::MESH_FORMAT_GLB) {
      return Invalid("output.raw_positions sends positions alone: it cannot be a .glb");
    }
    if (request.job_case() != v1::JobRequest::kTransfer) {
      return Invalid(absl::StrCat("output.raw_positions is for transfer jobs only (their results ",
                                  "have the target's topology), not ", type));
    }
    if (bits != 0) {
      return Invalid(
          "output.raw_positions sends lossless float32: leave "
          "output.position_quantization_bits 0");
    }
  }
  if (request.timeout_ms() < 0) return Invalid("timeout_ms must be >= 0");
  if (request.client_tag().size() > 128) return Invalid("client_tag is over 128 bytes");
  if (request.request_id().size() > 128) return Invalid("request_id is over 128 bytes");
  // A request_id is the tenant's own: two tenants may use the same one (a newline is in no
  // tenant name).
  const std::string request_id =
      request.request_id().empty() ? "" : absl::StrCat(tenant, "\n", request.request_id());

  const Job::Clock::time_point deadline = Deadline(context, request.timeout_ms());
  // gRPC allocates the request it hands over as const (mutable underneath) and owns it until the
  // RPC ends; the job may outlive the RPC, so it takes the request's contents by swap: no copy of
  // the megabytes of mesh bytes. Nothing reads `request` after this.
  v1::JobRequest owned;
  owned.Swap(const_cast<v1::JobRequest*>(&request));
  auto job = std::make_shared<Job>(NewJobId(), type, std::move(owned), deadline, tenant);
  if (!request_id.empty()) {
    if (std::shared_ptr<Job> earlier = registry_.ClaimRequestId(request_id, job)) {
      // A retry. `request` was swapped into `job`, which is dropped here unqueued; the earlier
      // job keeps its own request, so the two are compared only now, on a retry (no hash of
      // every request's megabytes on the common path).
      if (!google::protobuf::util::MessageDifferencer::Equals(earlier->request(), job->request())) {
        return grpc::Status(
            grpc::StatusCode::ALREADY_EXISTS,
            absl::StrCat("request_id '", job->request().request_id(), "' was used by job ",
                         earlier->id(), " for another request; send a new request_id"));
      }
      spdlog::info("job {}: a retry of request_id {} from {}", earlier->id(),
                   job->request().request_id(), context->peer());
      *existing_out = true;
      *position_out = 0;
      *job_out = std::move(earlier);
      return grpc::Status::OK;
    }
  }
  job->PinAssets(std::move(pinned));
  grpc::Status admitted = pool_.TrySubmit(job, [&](int position) {
    *position_out = position;
    v1::JobEvent accepted;
    accepted.mutable_accepted()->set_queue_position(position);
    job->Publish(std::move(accepted));
  });
  if (!admitted.ok()) {
    if (!request_id.empty()) registry_.ReleaseRequestId(request_id, job.get());
    return admitted;
  }
  registry_.Add(job);
  spdlog::info(
      "job {} accepted: {} from {}{} at queue position {}{}", job->id(), type, context->peer(),
      tenant.empty() ? "" : absl::StrCat(" (tenant ", tenant, ")"), *position_out,
      job->request().client_tag().empty() ? ""
                                          : absl::StrCat(" tag=", job->request().client_tag()));
  *job_out = std::move(job);
  return grpc::Status::OK;
}

grpc::ServerWriteReactor<v1::JobEvent>* TryonService::Run(grpc::CallbackServerContext* context,
                                                          const v1::JobRequest* request) {
  absl::StatusOr<std::string> tenant = Authenticate(context, "Run");
  if (!tenant.ok()) return new FailedStreamReactor(ToGrpcStatus(tenant.status()));
  std::shared_ptr<Job> job;
  int position = 0;
  bool existing = false;
  grpc::Status status = Admit(context, *tenant, *request, &job, &position, &existing);
  if (!status.ok()) {
    metrics_.RpcRejected("Run", StatusCodeName(status.error_code()));
    spdlog::warn("Run refused {}: {}", StatusCodeName(status.error_code()), status.error_message());
    return new FailedStreamReactor(status);
  }
  // With a request_id the stream does not own the job: a retry may come back for it.
  const bool owns_job = job->request().request_id().empty();
  return new EventStreamReactor(std::move(job), owns_job, notifier_);
}

grpc::ServerUnaryReactor* TryonService::Submit(grpc::CallbackServerContext* context,
                                               const v1::JobRequest* request,
                                               v1::SubmitResponse* response) {
  auto* reactor = context->DefaultReactor();
  absl::StatusOr<std::string> tenant = Authenticate(context, "Submit");
  if (!tenant.ok()) {
    reactor->Finish(ToGrpcStatus(tenant.status()));
    return reactor;
  }
  std::shared_ptr<Job> job;
  int position = 0;
  bool existing = false;
  grpc::Status status = Admit(context, *tenant, *request, &job, &position, &existing);
  if (status.ok()) {
    response->set_job_id(job->id());
    response->set_queue_position(position);
    response->set_existing(existing);
  } else {
    metrics_.RpcRejected("Submit", StatusCodeName(status.error_code()));
    spdlog::warn("Submit refused {}: {}", StatusCodeName(status.error_code()),
                 status.error_message());
  }
  reactor->Finish(status);
  return reactor;
}

grpc::Status TryonService::FindJob(const std::string& id, const std::string& tenant,
                                   std::shared_ptr<Job>* job) const {
  *job = registry_.Find(id);
  if (*job != nullptr && (*job)->tenant() == tenant) return grpc::Status::OK;
  job->reset();
  return grpc::Status(grpc::StatusCode::NOT_FOUND,
                      absl::StrCat("job '", id, "' is unknown (or expired)"));
}

grpc::ServerWriteReactor<v1::JobEvent>* TryonService::Watch(grpc::CallbackServerContext* context,
                                                            const v1::WatchRequest* request) {
  absl::StatusOr<std::string> tenant = Authenticate(context, "Watch");
  if (!tenant.ok()) return new FailedStreamReactor(ToGrpcStatus(tenant.status()));
  std::shared_ptr<Job> job;
  if (grpc::Status found = FindJob(request->job_id(), *tenant, &job); !found.ok()) {
    return new FailedStreamReactor(found);
  }
  return new EventStreamReactor(std::move(job), /*owns_job=*/false, notifier_);
}

grpc::ServerUnaryReactor* TryonService::Get(grpc::CallbackServerContext* context,
                                            const v1::GetRequest* request,
                                            v1::JobStatus* response) {
  auto* reactor = context->DefaultReactor();
  absl::StatusOr<std::string> tenant = Authenticate(context, "Get");
  if (!tenant.ok()) {
    reactor->Finish(ToGrpcStatus(tenant.status()));
    return reactor;
  }
  std::shared_ptr<Job> job;
  if (grpc::Status found = FindJob(request->job_id(), *tenant, &job); !found.ok()) {
    reactor->Finish(found);
    return reactor;
  }
  *response = job->Snapshot(!request->omit_meshes());
  reactor->Finish(grpc::Status::OK);
  return reactor;
}

grpc::ServerUnaryReactor* TryonService::Cancel(grpc::CallbackServerContext* context,
                                               const v1::CancelRequest* request,
                                               v1::CancelResponse* response) {
  auto* reactor = context->DefaultReactor();
  absl::StatusOr<std::string> tenant = Authenticate(context, "Cancel");
  if (!tenant.ok()) {
    reactor->Finish(ToGrpcStatus(tenant.status()));
    return reactor;
  }
  std::shared_ptr<Job> job;
  if (grpc::Status found = FindJob(request->job_id(), *tenant, &job); !found.ok()) {
    reactor->Finish(found);
    return reactor;
  }
  spdlog::info("job {} cancel requested by {}", job->id(), context->peer());
  job->Cancel();
  response->set_state(job->state());
  reactor->Finish(grpc::Status::OK);
  return reactor;
}

grpc::ServerReadReactor<v1::AssetChunk>* TryonService::PutAsset(
    grpc::CallbackServerContext* context, v1::AssetRef* response) {
  absl::StatusOr<std::string> tenant = Authenticate(context, "PutAsset");
  if (!tenant.ok()) return new FailedReadReactor(ToGrpcStatus(tenant.status()));
  return new PutAssetReactor(limits_, assets_, *std::move(tenant), metrics_, response);
}

}  // namespace tryon::server

namespace tryon::server {

grpc::ServerUnaryReactor* TryonService::Predict(grpc::CallbackServerContext* context,
                                                const v1::PredictRequest* request,
                                                v1::PredictResponse* response) {
  // Microseconds of linear algebra: answered on the RPC thread, no queue.
  auto* reactor = context->DefaultReactor();
  absl::StatusOr<std::string> tenant = Authenticate(context, "Predict");
  if (!tenant.ok()) {
    reactor->Finish(ToGrpcStatus(tenant.status()));
    return reactor;
  }
  auto finish = [&](const grpc::Status& status) {
    if (!status.ok()) metrics_.RpcRejected("Predict", StatusCodeName(status.error_code()));
    reactor->Finish(status);
    return reactor;
  };
  if (!body_models_.has_survey()) {
    return finish(grpc::Status(grpc::StatusCode::FAILED_PRECONDITION,
                               "the server has no anthropometric survey: start it with "
                               "--ansur-dir DIR (the ANSUR_II_*_train.csv files)"));
  }
  auto predictor = body_models_.Predictor(request->method());
  if (!predictor.ok()) return finish(ToGrpcStatus(predictor.status()));
  body::MeasurementMap known(request->measurements().begin(), request->measurements().end());
  auto prediction = (*predictor)->Predict(known, request->gender());
  if (!prediction.ok()) return finish(ToGrpcStatus(prediction.status()));
  response->set_method(prediction->method);
  for (const body::PredictedMeasurement& m : prediction->measurements) {
    v1::MeasurementValue* out = response->add_measurements();
    out->set_name(m.name);
    out->set_value(m.value);
    out->set_source(body::SourceName(m.source));
    out->set_stddev(m.stddev);
  }
  return finish(grpc::Status::OK);
}

}  // namespace tryon::server
