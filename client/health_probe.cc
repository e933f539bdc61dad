// health_probe: asks a gRPC server's standard health service (grpc.health.v1.Health/Check) whether
// it is serving. Its flags and exit codes follow grpc_health_probe, which Debian does not package,
// so container HEALTHCHECKs, Kubernetes exec probes and scripts written for that tool work as is:
//
//   0  the service is SERVING          2  could not connect within --connect-timeout
//   1  bad command-line arguments      3  the Check RPC failed (incl. its deadline, NOT_FOUND)
//                                      4  the service answered, but not SERVING
//
// Example: health_probe --addr 127.0.0.1:50051 --service tryon.v1.Tryon
//          health_probe --addr tryon:50051 --tls --ca ca.crt [--cert c.crt --key c.key]

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

#include <grpcpp/grpcpp.h>

#include "client/transport_security.h"
#include "grpc/health/v1/health.grpc.pb.h"

namespace {

enum ExitCode : int {
  kServing = 0,
  kBadArgs = 1,
  kConnectFailure = 2,
  kRpcFailure = 3,
  kNotServing = 4,
};

constexpr std::string_view kUsage =
    R"(Usage: health_probe [flags]

Checks grpc.health.v1.Health/Check on a gRPC server, like grpc_health_probe.

Flags (also accepted as -flag, and as --flag=value):
  --addr HOST:PORT        server address (default 127.0.0.1:50051; ":PORT" means 127.0.0.1:PORT)
  --service NAME          service to check; "" (the default) is the whole server,
                          e.g. tryon.v1.Tryon for the try-on API
  --connect-timeout MS    how long to wait for the connection (default 1000)
  --rpc-timeout MS        deadline of the Check call (default 1000)
  --tls                   connect with TLS (env TRYON_TLS=1); implied by the flags below
  --ca FILE               PEM CA that signed the server's certificate (env TRYON_CA;
                          default the system roots)
  --cert FILE --key FILE  client certificate and key, for mutual TLS (TRYON_CERT, TRYON_KEY)
  --server-name NAME      name the server's certificate carries, when it is not the address
                          (env TRYON_SERVER_NAME)
                          grpc_health_probe's -tls-ca-cert, -tls-client-cert,
                          -tls-client-key and -tls-server-name are accepted too
  -v, --verbose           print what is done and how long it took to stderr
  -h, --help              print this help and exit 0

Timeouts are milliseconds; a suffix "ms" or "s" is also accepted (e.g. 2s).

Exit codes: 0 serving, 1 bad arguments, 2 connection failure, 3 RPC failure,
            4 not serving (the reported status is printed).
)";

struct Options {
  std::string addr = "127.0.0.1:50051";
  std::string service;
  int64_t connect_timeout_ms = 1000;
  int64_t rpc_timeout_ms = 1000;
  bool verbose = false;
  bool help = false;
  tryon::client::TlsOptions tls;
};

// Parses "250", "250ms" or "2s" into milliseconds; rejects zero, negatives and junk.
bool ParseTimeoutMs(std::string_view text, int64_t* out) {
  int64_t scale = 1;
  if (text.size() > 2 && text.substr(text.size() - 2) == "ms") {
    text.remove_suffix(2);
  } else if (text.size() > 1 && text.back() == 's') {
    text.remove_suffix(1);
    scale = 1000;
  }
  if (text.empty() || text.size() > 9) return false;  // at most ~11 days: plenty for a probe
  int64_t value = 0;
  for (char c : text) {
    if (c < '0' || c > '9') return false;
    value = value * 10 + (c - '0');
  }
  if (value <= 0) return false;
  *out = value * scale;
  return true;
}

// Returns an empty string on success, otherwise the message explaining what is wrong.
std::string ParseArgs(int argc, char** argv, Options* opts) {
  for (int i = 1; i < argc; ++i) {
    std::string_view arg = argv[i];
    if (arg.size() < 2 || arg[0] != '-') {
      return "unexpected argument \"" + std::string(arg) + "\"";
    }
    // Accept both --flag and -flag (grpc_health_probe uses Go's single-dash flags).
    std::string_view name = arg.substr(arg[1] == '-' ? 2 : 1);
    std::string_view value;
    bool has_value = false;
    if (size_t eq = name.find('='); eq != std::string_view::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
      has_value = true;
    }

    if (name == "h" || name == "help" || name == "v" || name == "verbose" || name == "tls") {
      if (has_value) return "flag --" + std::string(name) + " takes no value";
      if (name == "tls") {
        opts->tls.enabled = true;
      } else if (name[0] == 'h') {
        opts->help = true;
      } else {
        opts->verbose = true;
      }
      continue;
    }
    // grpc_health_probe's names for the TLS files, so its scripts work here too.
    if (name == "tls-ca-cert") name = "ca";
    if (name == "tls-client-cert") name = "cert";
    if (name == "tls-client-key") name = "key";
    if (name == "tls-server-name") name = "server-name";
    const bool tls_file = name == "ca" || name == "cert" || name == "key" || name == "server-name";
    if (name != "addr" && name != "service" && name != "connect-timeout" && name != "rpc-timeout" &&
        !tls_file) {
      return "unknown flag \"" + std::string(arg) + "\"";
    }
    if (!has_value) {
      if (i + 1 >= argc) return "flag --" + std::string(name) + " needs a value";
      value = argv[++i];
    }

    if (name == "addr") {
      if (value.empty()) return "--addr must not be empty";
      opts->addr = value[0] == ':' ? "127.0.0.1" + std::string(value) : std::string(value);
    } else if (name == "service") {
      opts->service = std::string(value);
    } else if (name == "ca") {
      opts->tls.ca_file = std::string(value);
    } else if (name == "cert") {
      opts->tls.cert_file = std::string(value);
    } else if (name == "key") {
      opts->tls.key_file = std::string(value);
    } else if (name == "server-name") {
      opts->tls.server_name = std::string(value);
    } else {
      int64_t* target =
          name == "connect-timeout" ? &opts->connect_timeout_ms : &opts->rpc_timeout_ms;
      if (!ParseTimeoutMs(value, target)) {
        return "--" + std::string(name) + " wants a positive number of milliseconds, got \"" +
               std::string(value) + "\"";
      }
    }
  }
  return "";
}

const char* StatusCodeName(grpc::StatusCode code) {
  switch (code) {
    case grpc::StatusCode::OK:
      return "OK";
    case grpc::StatusCode::CANCELLED:
      return "CANCELLED";
    case grpc::StatusCode::UNKNOWN:
      return "UNKNOWN";
    case grpc::StatusCode::INVALID_ARGUMENT:
      return "INVALID_ARGUMENT";
    case grpc::StatusCode::DEADLINE_EXCEEDED:
      return "DEADLINE_EXCEEDED";
    case grpc::StatusCode::NOT_FOUND:
      return "NOT_FOUND";
    case grpc::StatusCode::ALREADY_EXISTS:
      return "ALREADY_EXISTS";
    case grpc::StatusCode::PERMISSION_DENIED:
      return "PERMISSION_DENIED";
    case grpc::StatusCode::RESOURCE_EXHAUSTED:
      return "RESOURCE_EXHAUSTED";
    case grpc::StatusCode::FAILED_PRECONDITION:
      return "FAILED_PRECONDITION";
    case grpc::StatusCode::ABORTED:
      return "ABORTED";
    case grpc::StatusCode::OUT_OF_RANGE:
      return "OUT_OF_RANGE";
    case grpc::StatusCode::UNIMPLEMENTED:
      return "UNIMPLEMENTED";
    case grpc::StatusCode::INTERNAL:
      return "INTERNAL";
    case grpc::StatusCode::UNAVAILABLE:
      return "UNAVAILABLE";
    case grpc::StatusCode::DATA_LOSS:
      return "DATA_LOSS";
    case grpc::StatusCode::UNAUTHENTICATED:
      return "UNAUTHENTICATED";
    default:
      return "UNRECOGNIZED";
  }
}

const char* ChannelStateName(grpc_connectivity_state state) {
  switch (state) {
    case GRPC_CHANNEL_IDLE:
      return "IDLE";
    case GRPC_CHANNEL_CONNECTING:
      return "CONNECTING";
    case GRPC_CHANNEL_READY:
      return "READY";
    case GRPC_CHANNEL_TRANSIENT_FAILURE:
      return "TRANSIENT_FAILURE";
    case GRPC_CHANNEL_SHUTDOWN:
      return "SHUTDOWN";
  }
  return "UNRECOGNIZED";
}

int64_t MillisSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() -
                                                               start)
      .count();
}

int Probe(const Options& opts) {
  using grpc::health::v1::HealthCheckRequest;
  using grpc::health::v1::HealthCheckResponse;

  grpc::ChannelArguments args;
  args.SetUserAgentPrefix("tryon-health-probe");
  // A server that is still starting refuses the first attempt; retry quickly within the connect
  // timeout instead of waiting out gRPC's default one-second reconnect backoff.
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 100);
  args.SetInt(GRPC_ARG_MIN_RECONNECT_BACKOFF_MS, 100);
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 250);
  tryon::client::ApplyTlsChannelArguments(opts.tls, &args);
  auto channel =
      grpc::CreateCustomChannel(opts.addr, tryon::client::MakeChannelCredentials(opts.tls), args);

  const auto connect_start = std::chrono::steady_clock::now();
  if (opts.verbose) std::fprintf(stderr, "connecting to %s\n", opts.addr.c_str());
  const bool connected = channel->WaitForConnected(
      std::chrono::system_clock::now() + std::chrono::milliseconds(opts.connect_timeout_ms));
  if (!connected) {
    std::fprintf(stderr, "error: failed to connect to %s within %lld ms (channel state %s)\n",
                 opts.addr.c_str(), static_cast<long long>(opts.connect_timeout_ms),
                 ChannelStateName(channel->GetState(/*try_to_connect=*/false)));
    // A fail-fast call on the failed channel returns the last connection error: it tells a
    // refused connection from a TLS mismatch.
    auto stub = grpc::health::v1::Health::NewStub(channel);
    grpc::ClientContext context;
    context.set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(200));
    grpc::health::v1::HealthCheckResponse response;
    const grpc::Status status = stub->Check(&context, {}, &response);
    if (!status.ok()) {
      std::fprintf(stderr, "last error: %s\n", status.error_message().c_str());
      if (const std::string hint = tryon::client::TransportHint(status, opts.tls); !hint.empty()) {
        std::fprintf(stderr, "hint: %s\n", hint.c_str());
      }
    }
    return kConnectFailure;
  }
  if (opts.verbose) {
    std::fprintf(stderr, "connected in %lld ms\n",
                 static_cast<long long>(MillisSince(connect_start)));
  }

  auto stub = grpc::health::v1::Health::NewStub(channel);
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() +
                       std::chrono::milliseconds(opts.rpc_timeout_ms));
  HealthCheckRequest request;
  request.set_service(opts.service);
  HealthCheckResponse response;
  const auto rpc_start = std::chrono::steady_clock::now();
  const grpc::Status status = stub->Check(&context, request, &response);
  if (opts.verbose) {
    std::fprintf(stderr, "Check(service=\"%s\") took %lld ms\n", opts.service.c_str(),
                 static_cast<long long>(MillisSince(rpc_start)));
  }

  if (!status.ok()) {
    switch (status.error_code()) {
      case grpc::StatusCode::UNIMPLEMENTED:
        std::fprintf(stderr,
                     "error: %s does not implement the gRPC health protocol "
                     "(grpc.health.v1.Health): %s\n",
                     opts.addr.c_str(), status.error_message().c_str());
        break;
      case grpc::StatusCode::DEADLINE_EXCEEDED:
        std::fprintf(stderr, "timeout: health rpc did not complete within %lld ms\n",
                     static_cast<long long>(opts.rpc_timeout_ms));
        break;
      case grpc::StatusCode::NOT_FOUND:
        std::fprintf(stderr, "error: the health service does not know service \"%s\"\n",
                     opts.service.c_str());
        break;
      default:
        std::fprintf(stderr, "error: health rpc failed: %s: %s\n",
                     StatusCodeName(status.error_code()), status.error_message().c_str());
        break;
    }
    return kRpcFailure;
  }

  const std::string& name = HealthCheckResponse::ServingStatus_Name(response.status());
  const std::string shown =
      name.empty() ? "UNRECOGNIZED(" + std::to_string(static_cast<int>(response.status())) + ")"
                   : name;
  std::printf("status: %s\n", shown.c_str());
  return response.status() == HealthCheckResponse::SERVING ? kServing : kNotServing;
}

}  // namespace

int main(int argc, char** argv) {
  Options opts;
  tryon::client::ApplyTlsEnvironment(&opts.tls);  // flags, parsed next, win
  if (std::string error = ParseArgs(argc, argv, &opts); !error.empty()) {
    std::fprintf(stderr, "health_probe: %s (see health_probe --help)\n", error.c_str());
    return kBadArgs;
  }
  if (opts.help) {
    std::fwrite(kUsage.data(), 1, kUsage.size(), stdout);
    return kServing;
  }
  if (absl::Status s = tryon::client::LoadTlsFiles(&opts.tls); !s.ok()) {
    std::fprintf(stderr, "health_probe: %s\n", std::string(s.message()).c_str());
    return kBadArgs;
  }
  return Probe(opts);
}
