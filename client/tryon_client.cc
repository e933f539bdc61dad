#include "client/tryon_client.h"

#include <algorithm>

namespace tryon::client {

std::shared_ptr<grpc::Channel> MakeChannel(const ConnectionOptions& options, int index) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(options.max_message_mb << 20);
  args.SetMaxSendMessageSize(options.max_message_mb << 20);
  // A distinct argument per index gives each channel its own TCP connection (bench --connections).
  args.SetInt("tryon.channel_index", index);
  ApplyTlsChannelArguments(options.tls, &args);
  return grpc::CreateCustomChannel(options.server, MakeChannelCredentials(options.tls), args);
}

void TryonClient::Prepare(grpc::ClientContext& context) const {
  context.set_deadline(std::chrono::system_clock::now() + timeout_);
  if (!token_.empty()) context.AddMetadata("authorization", "Bearer " + token_);
}

grpc::Status TryonClient::Run(const v1::JobRequest& request, const EventFn& on_event,
                              grpc::ClientContext* context) {
  grpc::ClientContext own_context;
  grpc::ClientContext& ctx = context != nullptr ? *context : own_context;
  Prepare(ctx);
  auto reader = stub_->Run(&ctx, request);
  v1::JobEvent event;
  while (reader->Read(&event)) on_event(event);
  return reader->Finish();
}

grpc::Status TryonClient::Submit(const v1::JobRequest& request, v1::SubmitResponse* response) {
  grpc::ClientContext context;
  Prepare(context);
  return stub_->Submit(&context, request, response);
}

grpc::Status TryonClient::Watch(const std::string& job_id, const EventFn& on_event) {
  grpc::ClientContext context;
  Prepare(context);
  v1::WatchRequest request;
  request.set_job_id(job_id);
  auto reader = stub_->Watch(&context, request);
  v1::JobEvent event;
  while (reader->Read(&event)) on_event(event);
  return reader->Finish();
}

grpc::Status TryonClient::Get(const std::string& job_id, bool omit_meshes, v1::JobStatus* status) {
  grpc::ClientContext context;
  Prepare(context);
  v1::GetRequest request;
  request.set_job_id(job_id);
  request.set_omit_meshes(omit_meshes);
  return stub_->Get(&context, request, status);
}

grpc::Status TryonClient::Cancel(const std::string& job_id, v1::CancelResponse* response) {
  grpc::ClientContext context;
  Prepare(context);
  v1::CancelRequest request;
  request.set_job_id(job_id);
  return stub_->Cancel(&context, request, response);
}

grpc::Status TryonClient::Predict(const v1::PredictRequest& request,
                                  v1::PredictResponse* response) {
  grpc::ClientContext context;
  Prepare(context);
  return stub_->Predict(&context, request, response);
}

grpc::Status TryonClient::PutAsset(const std::string& bytes, v1::AssetRef* ref) {
  constexpr size_t kChunk = 64 << 10;
  grpc::ClientContext context;
  Prepare(context);
  auto writer = stub_->PutAsset(&context, ref);
  v1::AssetChunk chunk;
  for (size_t offset = 0; offset < bytes.size(); offset += kChunk) {
    chunk.set_data(bytes.substr(offset, std::min(kChunk, bytes.size() - offset)));
    if (!writer->Write(chunk)) break;  // the server ended the call; Finish says why
  }
  writer->WritesDone();
  return writer->Finish();
}

}  // namespace tryon::client
