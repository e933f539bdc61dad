#pragma once
// TryonServer: wires config, caches, registry, worker pool, metrics and the gRPC service into a
// running server. main() and the end-to-end tests use it the same way: Start, then Drain.

#include <memory>
#include <string>
#include <vector>

#include <grpcpp/server.h>

#include "absl/status/status.h"
#include "core/jobs/transfer_job.h"
#include "server/asset_store.h"
#include "server/body_models.h"
#include "server/job_executor.h"
#include "server/job_registry.h"
#include "server/metrics.h"
#include "server/server_config.h"
#include "server/tenant_auth.h"
#include "server/tryon_service.h"
#include "server/worker_pool.h"

namespace tryon::server {

class TryonServer {
 public:
  explicit TryonServer(ServerConfig config);
  ~TryonServer();

  // Binds the gRPC and metrics ports (port 0 picks free ones) and starts the workers.
  absl::Status Start();

  // Graceful stop: health NOT_SERVING, refuse new jobs (UNAVAILABLE), give running and queued
  // jobs `grace` to finish, cancel what is left, then stop the gRPC server. Idempotent.
  void Drain(std::chrono::milliseconds grace);

  // What the gRPC port speaks, one log line each; a warning line (prefixed "WARNING ") when it is
  // plaintext on a non-loopback address.
  std::vector<std::string> TransportLog() const;
  // For SIGHUP: validates the TLS files now and says what the watcher will do with them. gRPC's
  // FileWatcherCertificateProvider has no public "reload now", so the swap itself happens on its
  // next read, at most tls.reload_seconds later.
  std::vector<std::string> CheckTlsFilesNow() const;

  int grpc_port() const { return grpc_port_; }
  int metrics_port() const { return metrics_port_; }
  const ServerConfig& config() const { return config_; }
  Metrics& metrics() { return metrics_; }
  WorkerPool& pool() { return *pool_; }

 private:
  ServerConfig config_;
  Metrics metrics_;
  InMemoryAssetStore assets_;
  DecodedMeshCache decoded_cache_;
  jobs::PreparedTargetCache solver_cache_;
  jobs::CorrespondenceCache correspondence_cache_;
  jobs::RelaxationCache relaxation_cache_;  // prepared cloth relaxations of fitted garments
  InMemoryJobRegistry registry_;
  BodyModels body_models_;  // loaded in Start
  std::unique_ptr<JobExecutor> executor_;
  std::unique_ptr<TenantAuth> auth_;  // --auth-tokens; a bad file is Start's error (auth_status_)
  absl::Status auth_status_;
  std::unique_ptr<WorkerPool> pool_;
  std::unique_ptr<TryonService> service_;
  std::unique_ptr<grpc::Server> server_;
  int grpc_port_ = 0;
  int metrics_port_ = -1;
  std::mutex drain_mu_;
  bool drained_ = false;
};

}  // namespace tryon::server
