#pragma once
// TryonService: the tryon.v1.Tryon RPCs on gRPC's callback API. Handlers only validate the
// request's shape, resolve asset ids, admit the job to the pool and move events to the wire;
// reactors never block and never do geometry.

#include <atomic>
#include <memory>

#include "server/asset_store.h"
#include "server/body_models.h"
#include "server/job_registry.h"
#include "server/metrics.h"
#include "server/stream_notifier.h"
#include "server/tenant_auth.h"
#include "server/worker_pool.h"
#include "tryon/v1/tryon.grpc.pb.h"

namespace tryon::server {

struct ServiceLimits {
  int64_t max_asset_bytes = 256ll << 20;
  int64_t max_chunk_bytes = 64 << 10;
};

class TryonService final : public v1::Tryon::CallbackService {
 public:
  TryonService(ServiceLimits limits, WorkerPool& pool, JobRegistry& registry, AssetStore& assets,
               Metrics& metrics, BodyModels& body_models, TenantAuth& auth)
      : limits_(limits),
        pool_(pool),
        registry_(registry),
        assets_(assets),
        metrics_(metrics),
        body_models_(body_models),
        auth_(auth) {}

  grpc::ServerWriteReactor<v1::JobEvent>* Run(grpc::CallbackServerContext* context,
                                              const v1::JobRequest* request) override;
  grpc::ServerUnaryReactor* Submit(grpc::CallbackServerContext* context,
                                   const v1::JobRequest* request,
                                   v1::SubmitResponse* response) override;
  grpc::ServerWriteReactor<v1::JobEvent>* Watch(grpc::CallbackServerContext* context,
                                                const v1::WatchRequest* request) override;
  grpc::ServerUnaryReactor* Get(grpc::CallbackServerContext* context, const v1::GetRequest* request,
                                v1::JobStatus* response) override;
  grpc::ServerUnaryReactor* Cancel(grpc::CallbackServerContext* context,
                                   const v1::CancelRequest* request,
                                   v1::CancelResponse* response) override;
  grpc::ServerReadReactor<v1::AssetChunk>* PutAsset(grpc::CallbackServerContext* context,
                                                    v1::AssetRef* response) override;
  grpc::ServerUnaryReactor* Predict(grpc::CallbackServerContext* context,
                                    const v1::PredictRequest* request,
                                    v1::PredictResponse* response) override;

 private:
  // Validates and queues a job. On success *job is registered and its accepted event published;
  // or, for a retry of a known request_id with the same request, *job is the job it made before
  // and *existing is true (ALREADY_EXISTS for the same request_id with another request).
  grpc::Status Admit(grpc::CallbackServerContext* context, const std::string& tenant,
                     const v1::JobRequest& request, std::shared_ptr<Job>* job, int* position,
                     bool* existing);
  std::string NewJobId();
  // The registered job of `tenant`, or NOT_FOUND naming the id (also for another tenant's job,
  // with the same words: no existence leak).
  grpc::Status FindJob(const std::string& id, const std::string& tenant,
                       std::shared_ptr<Job>* job) const;
  // The caller's tenant, or UNAUTHENTICATED (counted as a rejected `rpc`).
  absl::StatusOr<std::string> Authenticate(grpc::CallbackServerContext* context, const char* rpc);

  const ServiceLimits limits_;
  WorkerPool& pool_;
  JobRegistry& registry_;
  AssetStore& assets_;
  Metrics& metrics_;
  BodyModels& body_models_;
  TenantAuth& auth_;
  std::atomic<uint64_t> next_job_{1};
  StreamNotifier notifier_;  // wakes Run/Watch streams for the workers
};

}  // namespace tryon::server
