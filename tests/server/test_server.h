#pragma once
// A TryonServer on 127.0.0.1:0 for one test, with a client and helpers to build requests.

#include <memory>
#include <string>
#include <vector>

#include "client/tryon_client.h"
#include "core/mesh/draco_codec.h"
#include "core/mesh/tri_mesh.h"
#include "server/tryon_server.h"

#ifndef TRYON_TIMING_SCALE
#define TRYON_TIMING_SCALE 1
#endif

namespace tryon::testing {

// Latency bounds in tests are multiplied by this (20 under ThreadSanitizer, else 1).
inline constexpr double kTimingScale = TRYON_TIMING_SCALE;

// Metrics are off unless a test asks: stopping the HTTP exposer costs ~2 s per server.
inline server::ServerConfig TestConfig(int workers = 2, int queue_size = 16,
                                       bool serve_metrics = false) {
  server::ServerConfig config;
  config.listen = "127.0.0.1:0";
  config.metrics_listen = serve_metrics ? "127.0.0.1:0" : "off";
  config.workers = workers;
  config.queue_size = queue_size;
  config.log_level = "warn";
  return config;
}

class TestServer {
 public:
  explicit TestServer(server::ServerConfig config = TestConfig())
      : server_(std::make_unique<server::TryonServer>(std::move(config))) {
    start_status_ = server_->Start();
  }
  ~TestServer() { server_->Drain(std::chrono::milliseconds(0)); }

  const absl::Status& start_status() const { return start_status_; }
  server::TryonServer& server() { return *server_; }
  std::string address() const { return "127.0.0.1:" + std::to_string(server_->grpc_port()); }

  client::TryonClient Client(std::chrono::milliseconds timeout = std::chrono::seconds(60)) {
    return Client(client::ConnectionOptions{}, timeout);
  }
  // With the caller's options (TLS, a channel index for a connection of its own); the address is
  // this server's.
  client::TryonClient Client(client::ConnectionOptions options, std::chrono::milliseconds timeout,
                             int channel_index = 0) {
    options.server = address();
    options.timeout = timeout;
    return client::TryonClient(options, channel_index);
  }

 private:
  std::unique_ptr<server::TryonServer> server_;
  absl::Status start_status_;
};

inline v1::MeshInput Inline(const mesh::TriMesh& m) {
  v1::MeshInput in;
  in.set_draco(*mesh::EncodeDraco(m));
  in.set_expected_vertices(m.num_vertices());
  return in;
}

inline v1::JobRequest TransferRequest(const mesh::TriMesh& source_ref,
                                      const mesh::TriMesh& source_def,
                                      const mesh::TriMesh& target) {
  v1::JobRequest request;
  *request.mutable_transfer()->mutable_source_reference() = Inline(source_ref);
  *request.mutable_transfer()->add_source_deformed() = Inline(source_def);
  *request.mutable_transfer()->mutable_target() = Inline(target);
  return request;
}

// The first finished-stage report named `name` among a job's events, or null.
inline const v1::StageTiming* FinishedStage(const std::vector<v1::JobEvent>& events,
                                            const std::string& name) {
  for (const v1::JobEvent& e : events) {
    if (e.has_stage_finished() && e.stage_finished().name() == name) return &e.stage_finished();
  }
  return nullptr;
}

// The names of the stages a job's events report finished, in order.
inline std::vector<std::string> FinishedStages(const std::vector<v1::JobEvent>& events) {
  std::vector<std::string> stages;
  for (const auto& e : events)
    if (e.has_stage_finished()) stages.push_back(e.stage_finished().name());
  return stages;
}

}  // namespace tryon::testing
