#include "server/server_config.h"

#include <algorithm>

#include "absl/strings/str_cat.h"
#include "core/util/flag_parser.h"
#include "server/tls_credentials.h"

namespace tryon::server {
namespace {

constexpr char kUsage[] =
    "tryon-server: the tryon garment try-on gRPC service (API tryon.v1.Tryon).\n"
    "\n"
    "Usage: tryon-server [flags]\n"
    "\n"
    "Serves gRPC on --listen (with grpc.health.v1 and server reflection) and Prometheus metrics\n"
    "at http://METRICS/metrics. Port 0 picks a free port; the first log line names the ports.\n"
    "SIGTERM or SIGINT drains: health turns NOT_SERVING, new jobs get UNAVAILABLE, running jobs\n"
    "get --shutdown-grace-seconds to finish before they are cancelled; then exit 0.\n"
    "TLS: --tls-cert and --tls-key (and --tls-client-ca for mutual TLS); the files are re-read\n"
    "every --tls-reload-seconds, so rotated certificates apply to new connections without a\n"
    "restart. The metrics endpoint stays plaintext HTTP.\n"
    "Tenants: --auth-tokens FILE (one 'TENANT SHA256_OF_TOKEN' a line, re-read when it changes)\n"
    "makes every tryon.v1.Tryon call need 'authorization: Bearer TOKEN' metadata (else\n"
    "UNAUTHENTICATED); each tenant sees only its own jobs and assets (another's answer "
    "NOT_FOUND),\n"
    "and --tenant-max-queued / --tenant-max-running bound each tenant's share of the queue and\n"
    "the workers. Health and reflection stay open for probes.\n";

void Register(util::FlagParser& p, ServerConfig& c) {
  p.AddString("listen", &c.listen, "gRPC address HOST:PORT", "TRYON_LISTEN");
  p.AddString("metrics-listen", &c.metrics_listen,
              "Prometheus address HOST:PORT (\"off\" disables)", "TRYON_METRICS_LISTEN");
  p.AddInt("workers", &c.workers, "worker threads (0 = hardware threads)", "TRYON_WORKERS");
  p.AddInt("queue-size", &c.queue_size, "jobs that may wait for a worker", "TRYON_QUEUE_SIZE");
  p.AddInt64("max-message-mb", &c.max_message_mb, "largest gRPC message accepted, MiB",
             "TRYON_MAX_MESSAGE_MB");
  p.AddInt64("asset-cache-mb", &c.asset_cache_mb, "bytes kept for uploaded assets, MiB",
             "TRYON_ASSET_CACHE_MB");
  p.AddInt64("solver-cache-mb", &c.solver_cache_mb,
             "bytes kept for prefactored systems, MiB (each of two caches: target factors, and "
             "correspondences between different meshes)",
             "TRYON_SOLVER_CACHE_MB");
  p.AddInt64("max-vertices", &c.max_vertices, "largest mesh accepted, vertices",
             "TRYON_MAX_VERTICES");
  p.AddInt("job-retention", &c.job_retention, "finished jobs kept for Get/Watch",
           "TRYON_JOB_RETENTION");
  p.AddInt("job-retention-seconds", &c.job_retention_seconds, "how long a finished job is kept",
           "TRYON_JOB_RETENTION_SECONDS");
  p.AddInt("shutdown-grace-seconds", &c.shutdown_grace_seconds, "time running jobs get on SIGTERM",
           "TRYON_SHUTDOWN_GRACE_SECONDS");
  p.AddInt64("warm-heap-mb", &c.warm_heap_mb,
             "heap touched at start and kept by malloc (one arena, no trimming), MiB: the first "
             "jobs run on warm memory; 0 = glibc's defaults",
             "TRYON_WARM_HEAP_MB");
  p.AddString("log-level", &c.log_level, "trace, debug, info, warn, error", "TRYON_LOG_LEVEL");
  p.AddString("ansur-dir", &c.ansur_dir,
              "directory of ANSUR_II_{FEMALE,MALE}_train.csv: enables Predict and the prediction "
              "of missing measurements in adapt_body",
              "TRYON_ANSUR_DIR");
  p.AddString("templates", &c.templates_dir,
              "directory of body templates (.drc from `tryon template import-makehuman`) for "
              "adapt_body",
              "TRYON_TEMPLATES");
  p.AddString("tls-cert", &c.tls.cert,
              "PEM certificate chain: serve gRPC over TLS (with --tls-key; default plaintext)",
              "TRYON_TLS_CERT");
  p.AddString("tls-key", &c.tls.key, "PEM private key of --tls-cert", "TRYON_TLS_KEY");
  p.AddString("tls-client-ca", &c.tls.client_ca,
              "PEM CA bundle: mutual TLS, clients must present a certificate it signed",
              "TRYON_TLS_CLIENT_CA");
  p.AddString("auth-tokens", &c.auth_tokens,
              "token file, one 'TENANT SHA256_HEX_OF_TOKEN' a line: calls need a bearer token "
              "and each tenant sees only its own jobs and assets (default: no authentication)",
              "TRYON_AUTH_TOKENS");
  p.AddInt("tenant-max-queued", &c.tenant_max_queued,
           "jobs one tenant may have waiting for a worker (0 = only --queue-size bounds it)",
           "TRYON_TENANT_MAX_QUEUED");
  p.AddInt("tenant-max-running", &c.tenant_max_running,
           "jobs of one tenant the workers run at once (0 = no limit)", "TRYON_TENANT_MAX_RUNNING");
  p.AddInt("tls-reload-seconds", &c.tls.reload_seconds,
           "how often the TLS files are re-read (rotation without a restart; SIGHUP re-checks "
           "them at once)",
           "TRYON_TLS_RELOAD_SECONDS");
}

}  // namespace

std::vector<std::string> ServerConfig::Describe() const {
  return {
      absl::StrCat("listen=", listen),
      absl::StrCat("metrics_listen=", metrics_listen),
      absl::StrCat("workers=", workers),
      absl::StrCat("queue_size=", queue_size),
      absl::StrCat("max_message_mb=", max_message_mb),
      absl::StrCat("asset_cache_mb=", asset_cache_mb),
      absl::StrCat("solver_cache_mb=", solver_cache_mb),
      absl::StrCat("max_vertices=", max_vertices),
      absl::StrCat("job_retention=", job_retention),
      absl::StrCat("job_retention_seconds=", job_retention_seconds),
      absl::StrCat("shutdown_grace_seconds=", shutdown_grace_seconds),
      absl::StrCat("log_level=", log_level),
      absl::StrCat("warm_heap_mb=", warm_heap_mb),
      absl::StrCat("ansur_dir=", ansur_dir.empty() ? "(none)" : ansur_dir),
      absl::StrCat("templates=", templates_dir.empty() ? "(none)" : templates_dir),
      absl::StrCat("tls_cert=", tls.cert.empty() ? "(none: plaintext)" : tls.cert),
      absl::StrCat("tls_key=", tls.key.empty() ? "(none)" : tls.key),
      absl::StrCat("tls_client_ca=", tls.client_ca.empty() ? "(none)" : tls.client_ca),
      absl::StrCat("tls_reload_seconds=", tls.reload_seconds),
      absl::StrCat("auth_tokens=", auth_tokens.empty() ? "(none: no authentication)" : auth_tokens),
      absl::StrCat("tenant_max_queued=", tenant_max_queued),
      absl::StrCat("tenant_max_running=", tenant_max_running),
  };
}

absl::StatusOr<ServerConfig> ParseServerFlags(int argc, char** argv) {
  ServerConfig config;
  util::FlagParser parser(kUsage);
  Register(parser, config);
  std::vector<std::string> args(argv + 1, argv + argc);
  if (absl::Status s = parser.Parse(args); !s.ok()) return s;
  if (parser.help_requested()) return absl::NotFoundError(parser.Help());
  auto positive = [](int64_t v) { return v > 0; };
  if (config.workers < 0) return absl::InvalidArgumentError("--workers must be >= 0");
  if (!positive(config.queue_size)) return absl::InvalidArgumentError("--queue-size must be > 0");
  if (!positive(config.max_message_mb) || config.max_message_mb > 2047) {
    return absl::InvalidArgumentError("--max-message-mb must be in 1..2047");
  }
  if (!positive(config.max_vertices)) {
    return absl::InvalidArgumentError("--max-vertices must be > 0");
  }
  if (config.warm_heap_mb < 0 || config.warm_heap_mb > 65536) {
    return absl::InvalidArgumentError("--warm-heap-mb must be in 0..65536");
  }
  if (config.tenant_max_queued < 0 || config.tenant_max_running < 0) {
    return absl::InvalidArgumentError("--tenant-max-queued and --tenant-max-running must be >= 0");
  }
  if (config.shutdown_grace_seconds < 0) {
    return absl::InvalidArgumentError("--shutdown-grace-seconds must be >= 0");
  }
  static const char* kLevels[] = {"trace", "debug", "info", "warn", "error", "critical", "off"};
  if (std::find(std::begin(kLevels), std::end(kLevels), config.log_level) == std::end(kLevels)) {
    return absl::InvalidArgumentError(absl::StrCat("--log-level '", config.log_level,
                                                   "' is not one of trace, debug, info, "
                                                   "warn, error, critical, off"));
  }
  // The TLS files are checked here too, so a bad one stops the server before anything starts.
  if (absl::Status s = ValidateTlsFiles(config.tls); !s.ok()) return s;
  return config;
}

std::string ServerUsage() {
  ServerConfig config;
  util::FlagParser parser(kUsage);
  Register(parser, config);
  return parser.Help();
}

}  // namespace tryon::server
