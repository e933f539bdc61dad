#pragma once
// ServerConfig: every knob of tryon-server, from flags with environment-variable fallbacks.

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"

namespace tryon::server {

// TLS on the gRPC port; all empty = plaintext.
struct TlsFiles {
  std::string cert;        // TRYON_TLS_CERT: PEM chain, the server's own certificate first
  std::string key;         // TRYON_TLS_KEY: its PEM private key
  std::string client_ca;   // TRYON_TLS_CLIENT_CA: PEM CA bundle; set = client certificates required
  int reload_seconds = 5;  // TRYON_TLS_RELOAD_SECONDS: how often gRPC re-reads the three files

  bool enabled() const { return !cert.empty() || !key.empty() || !client_ca.empty(); }
  bool mutual() const { return !client_ca.empty(); }
};

struct ServerConfig {
  std::string listen = "0.0.0.0:50051";         // TRYON_LISTEN
  std::string metrics_listen = "0.0.0.0:9464";  // TRYON_METRICS_LISTEN ("" or "off" = none)
  int workers = 0;                              // TRYON_WORKERS (0 = hardware threads)
  int queue_size = 64;                          // TRYON_QUEUE_SIZE
  int64_t max_message_mb = 256;                 // TRYON_MAX_MESSAGE_MB
  int64_t asset_cache_mb = 1024;                // TRYON_ASSET_CACHE_MB
  int64_t solver_cache_mb = 2048;               // TRYON_SOLVER_CACHE_MB
  int64_t max_vertices = 2'000'000;             // TRYON_MAX_VERTICES
  int job_retention = 256;                      // TRYON_JOB_RETENTION (finished jobs kept)
  int job_retention_seconds = 600;              // TRYON_JOB_RETENTION_SECONDS
  int shutdown_grace_seconds = 30;              // TRYON_SHUTDOWN_GRACE_SECONDS
  std::string log_level = "info";               // TRYON_LOG_LEVEL
  int64_t warm_heap_mb = 256;                   // TRYON_WARM_HEAP_MB (0 = glibc malloc defaults)
  std::string ansur_dir;      // TRYON_ANSUR_DIR ("" = no Predict, no prediction in adapt_body)
  std::string templates_dir;  // TRYON_TEMPLATES ("" = no adapt_body)
  TlsFiles tls;
  std::string auth_tokens;     // TRYON_AUTH_TOKENS: 'TENANT SHA256' lines ("" = no authentication)
  int tenant_max_queued = 0;   // TRYON_TENANT_MAX_QUEUED: a tenant's waiting jobs (0 = no limit)
  int tenant_max_running = 0;  // TRYON_TENANT_MAX_RUNNING: a tenant's running jobs (0 = no limit)

  // One line per setting, for the start-up log.
  std::vector<std::string> Describe() const;
};

// Parses argv (flags as --name=value or --name value). Returns INVALID_ARGUMENT with a message
// for unknown flags or bad values; a NOT_FOUND status whose message is the help text for --help.
absl::StatusOr<ServerConfig> ParseServerFlags(int argc, char** argv);

std::string ServerUsage();

}  // namespace tryon::server
