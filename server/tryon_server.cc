#include "server/tryon_server.h"

#include <thread>

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>
#include <grpcpp/server_builder.h>
#include <spdlog/spdlog.h>

#include "absl/strings/str_cat.h"
#include "server/tls_credentials.h"

namespace tryon::server {
namespace {

constexpr char kServiceName[] = "tryon.v1.Tryon";

int ResolveWorkers(int requested) {
  if (requested > 0) return requested;
  return std::max(1u, std::thread::hardware_concurrency());
}

}  // namespace

TryonServer::TryonServer(ServerConfig config)
    : config_(std::move(config)),
      assets_(static_cast<size_t>(config_.asset_cache_mb) << 20),
      // Decoded assets share the asset budget's order of magnitude: a quarter of it.
      decoded_cache_(static_cast<size_t>(config_.asset_cache_mb) << 18),
      solver_cache_(static_cast<size_t>(config_.solver_cache_mb) << 20),
      correspondence_cache_(static_cast<size_t>(config_.solver_cache_mb) << 20),
      // A garment's prepared relaxation is ~15 MB at 11k vertices: an eighth of the solver
      // budget keeps a shop's catalogue.
      relaxation_cache_(static_cast<size_t>(config_.solver_cache_mb) << 17),
      registry_(static_cast<size_t>(std::max(0, config_.job_retention)),
                std::chrono::seconds(config_.job_retention_seconds)) {
  mesh::MeshLimits limits;
  limits.max_vertices = config_.max_vertices;
  limits.max_faces = 2 * config_.max_vertices;
  executor_ = std::make_unique<JobExecutor>(limits, metrics_, decoded_cache_, solver_cache_,
                                            correspondence_cache_, relaxation_cache_, body_models_);
  if (auto auth = TenantAuth::Create(config_.auth_tokens); auth.ok()) {
    auth_ = *std::move(auth);
  } else {
    auth_status_ = auth.status();
    auth_ = *TenantAuth::Create("");
  }
  pool_ = std::make_unique<WorkerPool>(
      ResolveWorkers(config_.workers), config_.queue_size,
      [this](const std::shared_ptr<Job>& job) { executor_->Execute(job); },
      TenantLimits{config_.tenant_max_queued, config_.tenant_max_running});
  ServiceLimits service_limits;
  service_limits.max_asset_bytes = config_.max_message_mb << 20;
  service_ = std::make_unique<TryonService>(service_limits, *pool_, registry_, assets_, metrics_,
                                            body_models_, *auth_);
  metrics_.SetStateProbes(StateProbes{
      [this] { return pool_->queue_depth(); },
      [this] { return pool_->busy(); },
      [this] { return pool_->workers(); },
      {{"assets", [this] { return assets_.stats(); }},
       {"decoded_meshes", [this] { return decoded_cache_.stats(); }},
       {"solvers", [this] { return solver_cache_.stats(); }},
       {"correspondences", [this] { return correspondence_cache_.stats(); }},
       {"relaxations", [this] { return relaxation_cache_.stats(); }}},
  });
}

TryonServer::~TryonServer() { Drain(std::chrono::milliseconds(0)); }

absl::Status TryonServer::Start() {
  if (absl::Status s = body_models_.Load(config_.ansur_dir, config_.templates_dir); !s.ok()) {
    return s;
  }
  if (absl::Status s = ValidateTlsFiles(config_.tls); !s.ok()) return s;
  if (!auth_status_.ok()) return auth_status_;
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  builder.AddListeningPort(config_.listen, MakeServerCredentials(config_.tls), &grpc_port_);
  builder.RegisterService(service_.get());
  const int max_bytes = static_cast<int>(config_.max_message_mb << 20);
  builder.SetMaxReceiveMessageSize(max_bytes);
  builder.SetMaxSendMessageSize(max_bytes);
  server_ = builder.BuildAndStart();
  if (server_ == nullptr || grpc_port_ == 0) {
    return absl::UnavailableError(
        absl::StrCat("cannot listen on ", config_.listen, " (address in use or invalid)"));
  }
  server_->GetHealthCheckService()->SetServingStatus(true);
  server_->GetHealthCheckService()->SetServingStatus(kServiceName, true);

  if (!config_.metrics_listen.empty() && config_.metrics_listen != "off") {
    std::string error;
    metrics_port_ = metrics_.Serve(config_.metrics_listen, &error);
    if (metrics_port_ < 0) {
      server_->Shutdown();
      return absl::UnavailableError(
          absl::StrCat("cannot serve metrics on ", config_.metrics_listen, ": ", error));
    }
  }
  return absl::OkStatus();
}

std::vector<std::string> TryonServer::TransportLog() const {
  if (!config_.tls.enabled()) {
    if (IsLoopbackListenAddress(config_.listen)) return {"gRPC is plaintext (loopback only)"};
    return {absl::StrCat("WARNING gRPC on ", config_.listen,
                         " is plaintext on a non-loopback address: anyone on the network can read "
                         "and send requests. Enable TLS with --tls-cert FILE --tls-key FILE "
                         "[--tls-client-ca FILE] (env TRYON_TLS_CERT, TRYON_TLS_KEY, "
                         "TRYON_TLS_CLIENT_CA), or keep the port behind a TLS proxy or mesh")};
  }
  std::vector<std::string> lines = {absl::StrCat(
      "gRPC is TLS", config_.tls.mutual() ? " with client certificates required (mutual TLS)" : "",
      "; the files are re-read every ", config_.tls.reload_seconds, " s")};
  if (auto cert = DescribeCertificateFile(config_.tls.cert); cert.ok()) {
    lines.push_back(absl::StrCat("TLS certificate ", config_.tls.cert, ": ", *cert));
  }
  return lines;
}

std::vector<std::string> TryonServer::CheckTlsFilesNow() const {
  if (!config_.tls.enabled()) return {"SIGHUP: plaintext server, no TLS files to re-read"};
  if (absl::Status s = ValidateTlsFiles(config_.tls); !s.ok()) {
    return {absl::StrCat("WARNING SIGHUP: the TLS files are not usable: ", s.message(),
                         ". From the watcher's next read (within ", config_.tls.reload_seconds,
                         " s) new connections fail until the files are fixed; open connections "
                         "stay up")};
  }
  std::vector<std::string> lines = {absl::StrCat(
      "SIGHUP: the TLS files are valid; gRPC's watcher serves them to new connections within ",
      config_.tls.reload_seconds, " s (open connections keep theirs)")};
  if (auto cert = DescribeCertificateFile(config_.tls.cert); cert.ok()) {
    lines.push_back(absl::StrCat("TLS certificate ", config_.tls.cert, ": ", *cert));
  }
  return lines;
}

void TryonServer::Drain(std::chrono::milliseconds grace) {
  std::lock_guard<std::mutex> lock(drain_mu_);
  if (drained_) return;
  drained_ = true;
  pool_->StopAccepting();
  if (server_ != nullptr) {
    server_->GetHealthCheckService()->SetServingStatus(false);
    const int busy = pool_->busy(), queued = pool_->queue_depth();
    spdlog::info("draining: health NOT_SERVING, {} running and {} queued jobs get {} ms", busy,
                 queued, grace.count());
  }
  const auto deadline = std::chrono::steady_clock::now() + grace;
  if (!pool_->WaitIdle(deadline)) {
    spdlog::warn("drain grace over: cancelling {} running and {} queued jobs", pool_->busy(),
                 pool_->queue_depth());
    pool_->CancelAll();
    // Cancellation is polled inside every loop: workers come back within ~100 ms.
    pool_->WaitIdle(std::chrono::steady_clock::now() + std::chrono::seconds(5));
  }
  // Both stops can take up to 2 s (gRPC waits for open connections up to its deadline, civetweb
  // for its listener's poll): run them side by side.
  std::thread metrics_stop([this] { metrics_.StopServing(); });
  if (server_ != nullptr) {
    // Streams of finished jobs complete on their own; give them a moment, then cut the rest.
    server_->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(2));
    server_->Wait();
  }
  pool_->Join();
  metrics_stop.join();
}

}  // namespace tryon::server
