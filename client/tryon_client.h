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
};

std::shared_ptr<grpc::Channel> MakeChannel(const ConnectionOptions& options, int index = 0);

class TryonClient {
 public:
  using EventFn = std::function<void(const v1::JobEvent&)>;

  TryonClient(std::shared_ptr<grpc::Channel> channel, std::chrono::milliseconds timeout)
      : stub_(v1::Tryon::NewStub(channel)), channel_(std::move(channel)), timeout_(timeout) {}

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

  grpc::Channel& channel() { return *channel_; }

 private:
  void SetDeadline(grpc::ClientContext& context) const;

  std::unique_ptr<v1::Tryon::Stub> stub_;
  std::shared_ptr<grpc::Channel> channel_;
  std::chrono::milliseconds timeout_;
};

}  // namespace tryon::client
