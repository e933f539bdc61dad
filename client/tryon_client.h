#pragma once
// TryonClient: a thin, blocking wrapper over the tryon.v1 stub that every CLI command uses.
// Every call carries a deadline; errors come back as grpc::Status untouched.

#include <chrono>
#include <functional>
#include <memory>
#include <string>

#include <grpcpp/grpcpp.h>

#include "client/transport_security.h"
#include "tryon/v1/tryon.grpc.pb.h"

namespace tryon::client {

struct ConnectionOptions {
  std::string server = "127.0.0.1:50051";
  std::chrono::milliseconds timeout{600'000};  // deadline of each call
  int max_message_mb = 256;
  TlsOptions tls;  // files already loaded (LoadTlsFiles)
  // Bearer token for a server started with --auth-tokens (--token-file, TRYON_TOKEN); "" = none.
  std::string token;
};

std::shared_ptr<grpc::Channel> MakeChannel(const ConnectionOptions& options, int index = 0);

class TryonClient {
 public:
  using EventFn = std::function<void(const v1::JobEvent&)>;

  // `token`: sent as 'authorization: Bearer TOKEN' on every call when not empty.
  TryonClient(std::shared_ptr<grpc::Channel> channel, std::chrono::milliseconds timeout,
              std::string token = "")
      : stub_(v1::Tryon::NewStub(channel)),
        channel_(std::move(channel)),
        timeout_(timeout),
        token_(std::move(token)) {}
  explicit TryonClient(const ConnectionOptions& options, int channel_index = 0)
      : TryonClient(MakeChannel(options, channel_index), options.timeout, options.token) {}

  // Runs a job and calls on_event for every event; returns the stream's final status.
  // `context` (optional) lets another thread cancel the call.
  grpc::Status Run(const v1::JobRequest& request, const EventFn& on_event,
                   grpc::ClientContext* context = nullptr);
  grpc::Status Submit(const v1::JobRequest& request, v1::SubmitResponse* response);
  grpc::Status Watch(const std::string& job_id, const EventFn& on_event);
  grpc::Status Get(const std::string& job_id, bool omit_meshes, v1::JobStatus* status);
  grpc::Status Cancel(const std::string& job_id, v1::CancelResponse* response);
  // Uploads bytes in 64 KiB chunks; returns the asset id.
  grpc::Status PutAsset(const std::string& bytes, v1::AssetRef* ref);

  grpc::Status Predict(const v1::PredictRequest& request, v1::PredictResponse* response);

  grpc::Channel& channel() { return *channel_; }

 private:
  // A call's deadline and token.
  void Prepare(grpc::ClientContext& context) const;

  std::unique_ptr<v1::Tryon::Stub> stub_;
  std::shared_ptr<grpc::Channel> channel_;
  std::chrono::milliseconds timeout_;
  std::string token_;
};

}  // namespace tryon::client
