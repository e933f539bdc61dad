#include "client/commands.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <functional>
#include <iostream>
#include <mutex>
#include <random>
#include <thread>

#include <google/protobuf/util/json_util.h>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "client/bench.h"
#include "client/correspondence_view.h"
#include "client/demo_meshes.h"
#include "client/job_args.h"
#include "client/mesh_files.h"
#include "client/server_process.h"
#include "client/tryon_client.h"
#include "core/body/makehuman_template.h"
#include "core/body/template_file.h"
#include "core/mesh/draco_codec.h"
#include "core/mesh/gltf_codec.h"
#include "core/util/flag_parser.h"
#include "grpc/health/v1/health.grpc.pb.h"

namespace tryon::client {

namespace {

// The one list of connection flags: ConnectionFlagLength, ExtractConnection and
// ConnectionFlagUsage read it, and through them main.cc for flags before the command. A null
// value_name is a switch.
struct ConnectionFlag {
  const char* name;
  const char* value_name;
};
constexpr ConnectionFlag kConnectionFlags[] = {
    {"--server", "HOST:PORT"}, {"--timeout", "SECONDS"}, {"--tls", nullptr},
    {"--ca", "FILE"},          {"--cert", "FILE"},       {"--key", "FILE"},
    {"--server-name", "NAME"}, {"--token-file", "FILE"},
};

const ConnectionFlag* FindConnectionFlag(const std::string& arg) {
  const std::string name = arg.substr(0, arg.find('='));
  for (const ConnectionFlag& flag : kConnectionFlags) {
    if (name == flag.name) return &flag;
  }
  return nullptr;
}

}  // namespace

int ConnectionFlagLength(const Args& args, size_t i) {
  if (i >= args.size()) return 0;
  const std::string& a = args[i];
  const ConnectionFlag* flag = FindConnectionFlag(a);
  if (flag == nullptr) return 0;
  if (flag->value_name == nullptr || a.find('=') != std::string::npos) return 1;
  return i + 1 < args.size() ? 2 : -1;
}

std::string ConnectionFlagUsage(const std::string& arg) {
  const ConnectionFlag* flag = FindConnectionFlag(arg);
  if (flag == nullptr) return "";
  return flag->value_name == nullptr ? flag->name : absl::StrCat(flag->name, " ", flag->value_name);
}

namespace {

constexpr int kOk = 0, kFailed = 1, kUsage = 2;

// The TLS settings of this command's connection, for Fail's hint (one command per process).
TlsOptions g_command_tls;

int Fail(const absl::Status& status) {
  std::cerr << "tryon: " << absl::StatusCodeToString(status.code()) << ": " << status.message()
            << "\n";
  return kFailed;
}

int Fail(const grpc::Status& status);

// The server names meshes by role ("target"); say which of the user's files that was.
int FailJob(const grpc::Status& status, const JobArgs& job) {
  std::string message = status.error_message();
  for (const auto& [role, path] : job.inputs) {
    if (message.find("mesh '" + role + "'") != std::string::npos ||
        message.find("transfer." + role) != std::string::npos) {
      absl::StrAppend(&message, " [", role, " = ", path, "]");
      break;
    }
  }
  return Fail(grpc::Status(status.error_code(), message));
}

int Fail(const grpc::Status& status) {
  std::cerr << "tryon: "
            << absl::StatusCodeToString(static_cast<absl::StatusCode>(status.error_code())) << ": "
            << status.error_message() << "\n";
  // A TLS mismatch: a server answered, but not in the language the client spoke.
  if (const std::string hint = TransportHint(status, g_command_tls); !hint.empty()) {
    std::cerr << "tryon: " << hint << "\n";
    return kFailed;
  }
  // No server answered at all: say how to get one.
  if (status.error_code() == grpc::StatusCode::UNAVAILABLE &&
      status.error_message().find("failed to connect") != std::string::npos) {
    std::cerr << "tryon: is a tryon-server listening there? Start one with `tryon-server --listen "
                 "127.0.0.1:50051` (tryon-server --help), point --server (or TRYON_SERVER) at "
                 "yours, or try `tryon demo`, which starts its own.\n";
  }
  return kFailed;
}

int Usage(const absl::Status& status, const std::string& hint) {
  std::cerr << "tryon: " << status.message() << "\n" << hint << "\n";
  return kUsage;
}

// Takes the connection flags out of `args` wherever they stand, so job flags and connection
// flags can be mixed freely; then reads the TLS files. INVALID_ARGUMENT is bad usage, any other
// error a file that could not be used.
absl::Status ExtractConnection(Args& args, ConnectionOptions* options) {
  if (const char* env = std::getenv("TRYON_SERVER"); env != nullptr && *env != '\0') {
    options->server = env;
  }
  ApplyTlsEnvironment(&options->tls);
  if (const char* env = std::getenv("TRYON_TOKEN"); env != nullptr && *env != '\0') {
    options->token = env;
  }
  std::string token_file;
  Args rest;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    const int length = ConnectionFlagLength(args, i);
    if (length < 0) {
      return absl::InvalidArgumentError(
          absl::StrCat(a, " needs ", FindConnectionFlag(a)->value_name));
    }
    if (length == 0) {
      rest.push_back(a);
      continue;
    }
    const std::string name = a.substr(0, a.find('='));
    const bool inline_value = a.find('=') != std::string::npos;
    const std::string value = length == 2    ? args[++i]
                              : inline_value ? a.substr(a.find('=') + 1)
                                             : "";
    if (name == "--server") {
      options->server = value;
    } else if (name == "--timeout") {
      double seconds = 0;
      if (!absl::SimpleAtod(value, &seconds) || seconds <= 0) {
        return absl::InvalidArgumentError(
            absl::StrCat("--timeout '", value, "' is not > 0 seconds"));
      }
      options->timeout = std::chrono::milliseconds(static_cast<int64_t>(seconds * 1000));
    } else if (name == "--tls") {
      if (inline_value && !absl::SimpleAtob(value, &options->tls.enabled)) {
        return absl::InvalidArgumentError(absl::StrCat("--tls='", value, "' is not true or false"));
      }
      if (!inline_value) options->tls.enabled = true;
    } else if (name == "--ca") {
      options->tls.ca_file = value;
    } else if (name == "--cert") {
      options->tls.cert_file = value;
    } else if (name == "--key") {
      options->tls.key_file = value;
    } else if (name == "--server-name") {
      options->tls.server_name = value;
    } else if (name == "--token-file") {
      token_file = value;
    }
  }
  args = std::move(rest);
  if (!token_file.empty()) {
    // The file's first line, trimmed (a trailing newline is how editors and `echo` leave it).
    auto bytes = ReadFileBytes(token_file);
    if (!bytes.ok()) {
      return absl::NotFoundError(absl::StrCat("--token-file '", token_file, "': cannot read it"));
    }
    const std::string token(absl::StripAsciiWhitespace(bytes->substr(0, bytes->find('\n'))));
    if (token.empty()) {
      return absl::FailedPreconditionError(
          absl::StrCat("--token-file '", token_file, "' holds no token"));
    }
    options->token = token;
  }
  absl::Status loaded = LoadTlsFiles(&options->tls);
  g_command_tls = options->tls;
  return loaded;
}

// ExtractConnection's error: bad usage (exit 2), or a TLS file that could not be used (exit 1).
int ConnectionFailure(const absl::Status& status, const std::string& usage) {
  return absl::IsInvalidArgument(status) ? Usage(status, usage) : Fail(status);
}

// Integers as integers (byte counts), everything else with 4 significant digits.
std::string FormatNumber(double v) {
  if (std::isfinite(v) && std::abs(v) < 1e15 && v == std::floor(v)) {
    return absl::StrCat(static_cast<int64_t>(v));
  }
  return absl::StrFormat("%.4g", v);
}

std::string StatsText(const google::protobuf::Map<std::string, double>& stats) {
  std::map<std::string, double> sorted(stats.begin(), stats.end());
  std::string out;
  for (const auto& [k, v] : sorted) absl::StrAppend(&out, "  ", k, "=", FormatNumber(v));
  return out;
}

// One line per measurement: value, where it came from, its uncertainty, what the body measures
// and, for a girth, at which height. The measurements the body carries (measured on it) come
// first; the survey's other predictions follow, for information.
void PrintMeasurements(const google::protobuf::RepeatedPtrField<v1::MeasurementValue>& rows) {
  int carried = 0;
  for (const v1::MeasurementValue& m : rows) carried += m.has_measured();
  auto header = [](const char* title) {
    std::cout << absl::StrFormat("  %-34s %10s  %-9s %8s %10s %10s\n", title, "value", "source",
                                 "+-sd", "measured", "at (mm)");
  };
  auto print = [](const v1::MeasurementValue& m) {
    std::cout << absl::StrFormat(
        "  %-34s %10.1f  %-9s %8s %10s %10s\n", m.name(), m.value(), m.source(),
        m.source() == "predicted" ? absl::StrFormat("%.1f", m.stddev()) : "",
        m.has_measured() ? absl::StrFormat("%.1f", m.measured()) : "",
        m.has_measured_at_height() ? absl::StrFormat("%.1f", m.measured_at_height()) : "");
  };
  if (carried > 0) {
    header(absl::StrFormat("measured on the body (%d)", carried).c_str());
    for (const v1::MeasurementValue& m : rows) {
      if (m.has_measured()) print(m);
    }
  }
  if (carried < rows.size()) {
    header(carried > 0 ? "predicted only (the body does not carry them)" : "measurement");
    for (const v1::MeasurementValue& m : rows) {
      if (!m.has_measured()) print(m);
    }
  }
}

// A result's warnings, one a line on stderr, so a script piping stdout still sees them.
void PrintWarnings(const v1::JobResult& result) {
  for (const std::string& warning : result.warnings()) {
    std::cerr << "  warning: " << warning << "\n";
  }
}

void PrintEvent(const v1::JobEvent& event) {
  if (event.has_accepted()) {
    std::cout << "job " << event.job_id() << " accepted (queue position "
              << event.accepted().queue_position() << ")\n";
  } else if (event.has_stage_started()) {
    // The finished line carries the timing; a started line only matters for long stages.
  } else if (event.has_stage_finished()) {
    const v1::StageTiming& t = event.stage_finished();
    std::cout << absl::StrFormat("  stage %-10s %9.2f ms  (cpu %.2f ms)%s\n", t.name(), t.wall_ms(),
                                 t.cpu_ms(), StatsText(t.stats()));
  } else if (event.has_progress()) {
    std::cout << absl::StrFormat("  progress %3.0f%% %s\n", 100 * event.progress().fraction(),
                                 event.progress().message());
  } else if (event.has_result()) {
    const v1::JobResult& r = event.result();
    if (r.measurements_size() > 0) PrintMeasurements(r.measurements());
    std::cout << "  result: " << r.meshes_size() << " mesh(es);" << StatsText(r.quality()) << "\n"
              << absl::StrFormat("  total: queue %.2f ms, run %.2f ms\n", r.queue_ms(), r.run_ms());
    PrintWarnings(r);
  } else if (event.has_error()) {
    std::cout << "  error " << event.error().code_name() << ": " << event.error().message() << "\n";
  }
  std::cout.flush();
}

// A result sent as raw positions (OutputOptions.raw_positions) rebuilt on `base`, the target.
absl::StatusOr<mesh::TriMesh> FromRawPositions(const v1::MeshOutput& out,
                                               const mesh::TriMesh& base) {
  const std::string& bytes = out.positions_f32();
  const size_t n = static_cast<size_t>(base.num_vertices());
  if (bytes.size() != n * 3 * sizeof(float)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "result '", out.name(), "': ", bytes.size(), " bytes of raw positions, expected ",
        n * 3 * sizeof(float), " for the target's ", n, " vertices"));
  }
  mesh::TriMesh m = base;
  m.name = out.name();
  m.normals.resize(0, 3);  // the server drops them too: stale after the deformation
  for (size_t i = 0; i < n * 3; ++i) {
    float value;
    std::memcpy(&value, bytes.data() + i * sizeof(float), sizeof(float));
    m.positions(static_cast<Eigen::Index>(i / 3), static_cast<Eigen::Index>(i % 3)) = value;
  }
  return m;
}

absl::Status WriteResults(const v1::JobResult& result, const std::string& output,
                          const mesh::TriMesh* raw_base = nullptr) {
  if (output.empty()) return absl::OkStatus();
  for (int i = 0; i < result.meshes_size(); ++i) {
    const v1::MeshOutput& out = result.meshes(i);
    absl::StatusOr<mesh::TriMesh> mesh;
    if (!out.positions_f32().empty()) {
      if (raw_base == nullptr) {
        return absl::FailedPreconditionError(
            "the result carries raw positions only (output.raw_positions): they are written by "
            "`tryon run transfer --raw-result -o OUT`, which has the target to rebuild them on");
      }
      mesh = FromRawPositions(out, *raw_base);
    } else if (!out.glb().empty()) {
      const std::string path = result.meshes_size() == 1 ? output : IndexedPath(output, i);
      if (absl::EndsWithIgnoreCase(path, ".glb")) {
        // The server's file as it is: its extras carry the job's figures.
        if (absl::Status s = WriteFileBytes(path, out.glb()); !s.ok()) return s;
        std::cout << "wrote " << path << " (" << out.num_vertices() << " vertices, "
                  << out.num_faces() << " faces, glTF binary)\n";
        continue;
      }
      mesh = mesh::DecodeGlb(out.glb(), out.name());
    } else if (out.draco().empty()) {
      return absl::FailedPreconditionError("the result carries no mesh bytes");
    } else {
      mesh = mesh::DecodeDraco(out.draco(), out.name());
    }
    if (!mesh.ok()) return mesh.status();
    const std::string path = result.meshes_size() == 1 ? output : IndexedPath(output, i);
    if (absl::Status s = SaveMesh(*mesh, path); !s.ok()) return s;
    std::cout << "wrote " << path << " (" << mesh->num_vertices() << " vertices, "
              << mesh->num_faces() << " faces)\n";
  }
  return absl::OkStatus();
}

// Parses "[--server X] [--timeout S] JOB [job flags]" into a connection and a job.
int ParseJobCommand(Args args, const char* hint, ConnectionOptions* connection, JobArgs* job) {
  if (absl::Status s = ExtractConnection(args, connection); !s.ok())
    return ConnectionFailure(s, hint);
  auto parsed = ParseJobArgs(args);
  if (absl::IsNotFound(parsed.status()) &&
      (args.empty() || args.back() == "--help" || args.front() == "--help" ||
       std::find(args.begin(), args.end(), "--help") != args.end())) {
    std::cout << parsed.status().message();
    return kOk;
  }
  if (!parsed.ok()) {
    if (absl::IsInvalidArgument(parsed.status()) &&
        parsed.status().message().find("mesh '") == std::string::npos) {
      return Usage(parsed.status(), hint);
    }
    return Fail(parsed.status());
  }
  *job = *std::move(parsed);
  // The result's file is checked before the job is sent, not after it ran.
  if (!job->output.empty()) {
    if (absl::Status s = CheckOutputPath(job->output); !s.ok()) return Usage(s, hint);
  }
  if (!job->correspondence_view.empty()) {
    if (absl::Status s = CheckOutputPath(job->correspondence_view); !s.ok()) return Usage(s, hint);
  }
  return -1;  // go on
}

}  // namespace

// A fresh idempotency key per invocation (JobRequest.request_id): 128 random bits in hex.
std::string NewRequestId() {
  std::random_device device;
  std::mt19937_64 random(static_cast<uint64_t>(device()) << 32 | device());
  return absl::StrFormat("%016x%016x", random(), random());
}

// Calls `call` and retries it while it fails UNAVAILABLE and `retry` allows (the request carries
// a request_id, so a retry of a job that did reach the server attaches to it instead of running
// it twice): 3 retries after 0.25, 0.5 and 1 s.
grpc::Status WithRetries(const std::function<grpc::Status()>& call,
                         const std::function<bool()>& retry) {
  grpc::Status status = call();
  int wait_ms = 250;
  for (int attempt = 1;
       attempt <= 3 && status.error_code() == grpc::StatusCode::UNAVAILABLE && retry();
       ++attempt, wait_ms *= 2) {
    std::cerr << "tryon: the server is unavailable (" << status.error_message() << "); retrying in "
              << wait_ms << " ms (" << attempt << " of 3)\n";
    std::this_thread::sleep_for(std::chrono::milliseconds(wait_ms));
    status = call();
  }
  return status;
}

// SIGINT during `run`: a thread notices the flag the handler sets, cancels the job by its id
// and ends the current call.
std::atomic<bool> g_interrupted{false};

class InterruptWatch {
 public:
  explicit InterruptWatch(TryonClient& client) : client_(client) {
    g_interrupted = false;
    previous_ = std::signal(SIGINT, [](int) { g_interrupted = true; });
    thread_ = std::thread([this] { Watch(); });
  }
  ~InterruptWatch() {
    done_ = true;
    thread_.join();
    std::signal(SIGINT, previous_);
  }
  void Attach(grpc::ClientContext* context) {
    std::lock_guard<std::mutex> lock(mu_);
    context_ = context;
  }
  void SetJobId(const std::string& id) {
    std::lock_guard<std::mutex> lock(mu_);
    if (job_id_.empty()) job_id_ = id;
  }
  bool interrupted() const { return g_interrupted; }

 private:
  void Watch() {
    while (!done_ && !g_interrupted) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (!g_interrupted) return;
    std::string id;
    {
      std::lock_guard<std::mutex> lock(mu_);
      id = job_id_;
    }
    if (!id.empty()) {
      v1::CancelResponse response;
      (void)client_.Cancel(id, &response);
    }
    std::lock_guard<std::mutex> lock(mu_);
    if (context_ != nullptr) context_->TryCancel();
  }

  TryonClient& client_;
  std::mutex mu_;
  grpc::ClientContext* context_ = nullptr;
  std::string job_id_;
  std::atomic<bool> done_{false};
  void (*previous_)(int) = SIG_DFL;
  std::thread thread_;
};

int RunCommand(const Args& args) {
  ConnectionOptions connection;
  JobArgs job;
  if (int rc = ParseJobCommand(args, "usage: tryon run JOB [flags]  (tryon run JOB --help)",
                               &connection, &job);
      rc >= 0) {
    return rc;
  }
  TryonClient client(connection);
  if (job.request.request_id().empty()) job.request.set_request_id(NewRequestId());
  v1::JobResult result;
  bool finished = false;
  // Ctrl-C: with a request_id the server keeps a job whose stream drops (so that a retry can
  // attach to it), so the job is cancelled explicitly, from a thread (RPCs are not
  // async-signal-safe), before the stream is ended.
  InterruptWatch interrupt(client);
  grpc::Status status = WithRetries(
      [&] {
        grpc::ClientContext context;
        interrupt.Attach(&context);
        grpc::Status s = client.Run(
            job.request,
            [&](const v1::JobEvent& event) {
              interrupt.SetJobId(event.job_id());
              PrintEvent(event);
              if (event.has_result()) result = event.result();
              finished = finished || event.has_result() || event.has_error();
            },
            &context);
        interrupt.Attach(nullptr);
        return s;
      },
      [&] { return !finished && !interrupt.interrupted(); });
  if (interrupt.interrupted()) {
    std::cerr << "tryon: interrupted; the job was cancelled\n";
    return 130;
  }
  if (!status.ok()) return FailJob(status, job);
  if (absl::Status s = WriteResults(result, job.output, job.raw_base.get()); !s.ok()) {
    return Fail(s);
  }
  if (!job.correspondence_view.empty()) {
    if (absl::Status s = WriteCorrespondenceView(result.correspondence(), job.view_target.get(),
                                                 job.correspondence_view);
        !s.ok()) {
      return Fail(s);
    }
    std::cout << "  correspondence view: " << job.correspondence_view
              << (job.view_target == nullptr ? " (the deformed source only: the target is an asset)"
                                             : "")
              << "\n";
  }
  return kOk;
}

int SubmitCommand(const Args& args) {
  ConnectionOptions connection;
  JobArgs job;
  if (int rc = ParseJobCommand(args, "usage: tryon submit JOB [flags]", &connection, &job);
      rc >= 0) {
    return rc;
  }
  TryonClient client(connection);
  if (job.request.request_id().empty()) job.request.set_request_id(NewRequestId());
  v1::SubmitResponse response;
  grpc::Status status =
      WithRetries([&] { return client.Submit(job.request, &response); }, [] { return true; });
  if (!status.ok()) return FailJob(status, job);
  std::cout << response.job_id() << "\n";
  if (response.existing()) {
    std::cerr << "already submitted (a retry reached it); follow with: tryon watch "
              << response.job_id() << "\n";
  } else {
    std::cerr << "queued at position " << response.queue_position() << "; follow with: tryon watch "
              << response.job_id() << "\n";
  }
  return kOk;
}

namespace {

// Shared by watch/get/cancel: "[--server X] JOB_ID [-o OUT] [--format F]".
struct IdArgs {
  ConnectionOptions connection;
  std::string job_id, output, format = "text";
};

int ParseIdCommand(Args args, const std::string& usage, bool with_output, IdArgs* out) {
  if (absl::Status s = ExtractConnection(args, &out->connection); !s.ok())
    return ConnectionFailure(s, usage);
  util::FlagParser p(usage);
  if (with_output) {
    p.AddString("output", &out->output, "write the result meshes here (.obj/.drc)");
    p.Alias("o", "output");
    p.AddString("format", &out->format, "text or json");
  }
  std::vector<std::string> positional;
  if (absl::Status s = p.Parse(args, &positional); !s.ok()) return Usage(s, p.Help());
  if (p.help_requested()) {
    std::cout << p.Help();
    return kOk;
  }
  if (positional.size() != 1) return Usage(absl::InvalidArgumentError("give one JOB_ID"), p.Help());
  if (!out->output.empty()) {
    if (absl::Status s = CheckOutputPath(out->output); !s.ok()) return Usage(s, p.Help());
  }
  out->job_id = positional[0];
  return -1;
}

}  // namespace

int WatchCommand(const Args& args) {
  IdArgs a;
  if (int rc = ParseIdCommand(args, "usage: tryon watch JOB_ID [-o OUT]", true, &a); rc >= 0) {
    return rc;
  }
  TryonClient client(a.connection);
  v1::JobResult result;
  grpc::Status status = client.Watch(a.job_id, [&](const v1::JobEvent& event) {
    PrintEvent(event);
    if (event.has_result()) result = event.result();
  });
  if (!status.ok()) return Fail(status);
  if (absl::Status s = WriteResults(result, a.output); !s.ok()) return Fail(s);
  return kOk;
}

int GetCommand(const Args& args) {
  IdArgs a;
  if (int rc = ParseIdCommand(args, "usage: tryon get JOB_ID [-o OUT] [--format json]", true, &a);
      rc >= 0) {
    return rc;
  }
  TryonClient client(a.connection);
  v1::JobStatus job;
  grpc::Status status = client.Get(a.job_id, /*omit_meshes=*/a.output.empty(), &job);
  if (!status.ok()) return Fail(status);
  if (a.format == "json") {
    std::string json;
    google::protobuf::util::JsonPrintOptions options;
    options.always_print_primitive_fields = true;
    v1::JobStatus printable = job;
    for (auto& m : *printable.mutable_result()->mutable_meshes()) {
      m.clear_draco();
      m.clear_positions_f32();
    }
    (void)google::protobuf::util::MessageToJsonString(printable, &json, options);
    std::cout << json << "\n";
  } else {
    std::cout << "job " << job.job_id() << " (" << job.job_type()
              << "): " << v1::JobState_Name(job.state()) << "\n";
    for (const v1::StageTiming& t : job.stages()) {
      std::cout << absl::StrFormat("  stage %-10s %9.2f ms%s\n", t.name(), t.wall_ms(),
                                   StatsText(t.stats()));
    }
    if (job.has_error()) {
      std::cout << "  error " << job.error().code_name() << ": " << job.error().message() << "\n";
    }
    if (job.has_result()) {
      std::cout << "  result: " << job.result().meshes_size() << " mesh(es);"
                << StatsText(job.result().quality()) << "\n";
      PrintWarnings(job.result());
    }
  }
  if (absl::Status s = WriteResults(job.result(), a.output); !s.ok()) return Fail(s);
  return kOk;
}

int CancelCommand(const Args& args) {
  IdArgs a;
  if (int rc = ParseIdCommand(args, "usage: tryon cancel JOB_ID", false, &a); rc >= 0) return rc;
  TryonClient client(a.connection);
  v1::CancelResponse response;
  grpc::Status status = client.Cancel(a.job_id, &response);
  if (!status.ok()) return Fail(status);
  std::cout << "job " << a.job_id << ": " << v1::JobState_Name(response.state()) << "\n";
  return kOk;
}

int PutCommand(const Args& args) {
  IdArgs a;
  if (int rc = ParseIdCommand(args, "usage: tryon put FILE.(obj|drc)  -> prints asset:SHA256",
                              false, &a);
      rc >= 0) {
    return rc;
  }
  const std::string& path = a.job_id;
  auto mesh = LoadMesh(path);  // OBJ is encoded; a .drc is re-encoded so the order is ours
  if (!mesh.ok()) return Fail(mesh.status());
  auto bytes = mesh::EncodeDraco(*mesh);
  if (!bytes.ok()) return Fail(bytes.status());
  TryonClient client(a.connection);
  v1::AssetRef ref;
  grpc::Status status = client.PutAsset(*bytes, &ref);
  if (!status.ok()) return Fail(status);
  std::cout << "asset:" << ref.sha256() << "\n";
  std::cerr << "uploaded " << ref.size_bytes() << " bytes (" << mesh->num_vertices()
            << " vertices)\n";
  return kOk;
}

int HealthCommand(const Args& args_in) {
  Args args = args_in;
  ConnectionOptions connection;
  connection.timeout = std::chrono::seconds(5);
  const std::string usage = "usage: tryon health [--service NAME]";
  if (absl::Status s = ExtractConnection(args, &connection); !s.ok())
    return ConnectionFailure(s, usage);
  std::string service;
  util::FlagParser p(usage);
  p.AddString("service", &service, "service name (\"\" = the whole server)");
  if (absl::Status s = p.Parse(args); !s.ok()) return Usage(s, p.Help());
  if (p.help_requested()) {
    std::cout << p.Help();
    return kOk;
  }
  auto stub = grpc::health::v1::Health::NewStub(MakeChannel(connection));
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + connection.timeout);
  grpc::health::v1::HealthCheckRequest request;
  request.set_service(service);
  grpc::health::v1::HealthCheckResponse response;
  grpc::Status status = stub->Check(&context, request, &response);
  if (!status.ok()) return Fail(status);
  std::cout << grpc::health::v1::HealthCheckResponse::ServingStatus_Name(response.status()) << "\n";
  return response.status() == grpc::health::v1::HealthCheckResponse::SERVING ? kOk : kFailed;
}

int ConvertCommand(const Args& args) {
  int bits = 0, speed = 5;
  bool edgebreaker = false;
  util::FlagParser p(
      "usage: tryon convert IN OUT   (.obj, .drc or .glb each way; .obj and .drc keep the vertex\n"
      "order; a .glb is in metres, one primitive per label, each glTF vertex naming its vertex in\n"
      "_VERTEX_ID, and is read back welded by position)\n");
  p.AddInt("quantization-bits", &bits, "position quantization for .drc output (0 = lossless)");
  p.AddInt("speed", &speed, "Draco speed 0 (smallest) .. 10 (fastest)");
  p.AddBool("edgebreaker", &edgebreaker, "Edgebreaker coding (smaller; order kept by vertex ids)");
  std::vector<std::string> positional;
  if (absl::Status s = p.Parse(args, &positional); !s.ok()) return Usage(s, p.Help());
  if (p.help_requested()) {
    std::cout << p.Help();
    return kOk;
  }
  if (positional.size() != 2) return Usage(absl::InvalidArgumentError("give IN and OUT"), p.Help());
  auto mesh = LoadMesh(positional[0]);
  if (!mesh.ok()) return Fail(mesh.status());
  mesh::DracoEncodeOptions options;
  options.position_quantization_bits = bits;
  options.speed = speed;
  options.sequential = !edgebreaker;
  if (absl::Status s = SaveMesh(*mesh, positional[1], options); !s.ok()) return Fail(s);
  std::cout << "wrote " << positional[1] << " (" << mesh->num_vertices() << " vertices, "
            << mesh->num_faces() << " faces)\n";
  return kOk;
}

int PredictCommand(const Args& args_in) {
  Args args = args_in;
  ConnectionOptions connection;
  connection.timeout = std::chrono::seconds(10);
  const std::string usage =
      "usage: tryon predict --gender female|male --measure NAME=MM [--measure ...] "
      "[--method gaussian|svd] [--format text|json]\n"
      "Predicts every ANSUR II measurement from the ones given (names are ANSUR II columns, mm;\n"
      "weightkg in kg), each with its source (given or predicted) and uncertainty (conditional\n"
      "standard deviation). Answered at once by the server, without the job queue.\n"
      "  e.g. tryon predict --gender female --measure stature=1650 --measure weightkg=62";
  if (absl::Status s = ExtractConnection(args, &connection); !s.ok())
    return ConnectionFailure(s, usage);
  std::string gender, method, format = "text";
  std::vector<std::string> measures;
  util::FlagParser p(usage);
  p.AddString("gender", &gender, "female or male");
  p.AddRepeated("measure", &measures, "NAME=VALUE, an ANSUR II column name");
  p.AddString("method", &method, "gaussian (default) or svd (the paper's method)");
  p.AddString("format", &format, "text or json");
  if (absl::Status s = p.Parse(args); !s.ok()) return Usage(s, p.Help());
  if (p.help_requested()) {
    std::cout << p.Help();
    return kOk;
  }
  if (format != "text" && format != "json") {
    return Usage(absl::InvalidArgumentError("--format is text or json"), p.Help());
  }
  v1::PredictRequest request;
  request.set_gender(gender);
  request.set_method(method);
  if (absl::Status s = ParseMeasures(measures, request.mutable_measurements()); !s.ok()) {
    return Usage(s, p.Help());
  }
  TryonClient client(connection);
  v1::PredictResponse response;
  grpc::Status status = client.Predict(request, &response);
  if (!status.ok()) return Fail(status);
  if (format == "json") {
    std::string json;
    google::protobuf::util::JsonPrintOptions options;
    options.always_print_primitive_fields = true;
    (void)google::protobuf::util::MessageToJsonString(response, &json, options);
    std::cout << json << "\n";
  } else {
    std::cout << "method: " << response.method() << "\n";
    PrintMeasurements(response.measurements());
  }
  return kOk;
}

int TemplateCommand(const Args& args) {
  const std::string usage =
      "usage: tryon template import-makehuman MAKEHUMAN_DIR -o FILE.drc\n"
      "Writes tryon's template file (body mesh in mm, skeleton, skin weights) from MakeHuman's\n"
      "base.obj, default.mhskel and default_weights.mhw. Put it in the directory you pass to\n"
      "tryon-server --templates; jobs name it by its file name.";
  std::string output;
  util::FlagParser p(usage);
  p.AddString("output", &output, "template file to write (.drc)");
  p.Alias("o", "output");
  std::vector<std::string> positional;
  if (absl::Status s = p.Parse(args, &positional); !s.ok()) return Usage(s, p.Help());
  if (p.help_requested()) {
    std::cout << p.Help();
    return kOk;
  }
  if (positional.size() != 2 || positional[0] != "import-makehuman" || output.empty()) {
    return Usage(absl::InvalidArgumentError("give import-makehuman MAKEHUMAN_DIR -o FILE.drc"),
                 p.Help());
  }
  auto body = body::LoadMakeHumanTemplate(positional[1]);
  if (!body.ok()) return Fail(body.status());
  if (absl::Status s = body::WriteTemplateFile(*body, output); !s.ok()) return Fail(s);
  std::cout << "wrote " << output << " (" << body->mesh.num_vertices() << " vertices, "
            << body->skeleton.num_bones() << " bones)\n";
  return kOk;
}

int BenchCommand(const Args& args_in) {
  Args args = args_in;
  const std::string usage =
      "usage: tryon bench [-c N] [-n N] [-z SECONDS] [--rps R] [--connections N] [--format "
      "summary|json] JOB [job flags]\n"
      "  e.g. tryon bench -c 4 -n 200 transfer --source-ref A.obj --source-deformed B.obj "
      "--target C.obj\n"
      "Inputs are encoded once; each request is a full Run stream.";
  BenchOptions options;
  if (absl::Status s = ExtractConnection(args, &options.connection); !s.ok()) {
    return ConnectionFailure(s, usage);
  }
  // Bench flags stand before the job type; everything from the job type on belongs to the job.
  size_t job_at = 0;
  while (job_at < args.size() && !args[job_at].empty() && args[job_at][0] == '-') {
    const std::string& a = args[job_at];
    const bool has_inline_value = a.find('=') != std::string::npos;
    const bool is_switch = a == "--help" || a == "-h" || a == "--connect-first";
    job_at += (has_inline_value || is_switch) ? 1 : 2;
  }
  job_at = std::min(job_at, args.size());
  std::string format = "summary";
  util::FlagParser p(usage);
  p.AddInt("c", &options.concurrency, "requests in flight");
  p.AddInt("n", &options.total, "requests in all");
  p.AddDouble("z", &options.duration_s, "duration in seconds (stops issuing after it)");
  p.AddDouble("rps", &options.rps, "requests per second over all workers (0 = no limit)");
  p.AddInt("connections", &options.connections, "TCP connections");
  p.AddBool("connect-first", &options.connect_first,
            "open the connections before the clock starts (a long-lived client's view; by "
            "default the first request also pays the TCP and HTTP/2 set-up)");
  p.AddString("format", &format, "summary or json");
  if (absl::Status s = p.Parse(Args(args.begin(), args.begin() + job_at)); !s.ok()) {
    return Usage(s, p.Help());
  }
  if (p.help_requested() || job_at == args.size()) {
    std::cout << p.Help() << "\n" << JobArgsHelp();
    return p.help_requested() ? kOk : kUsage;
  }
  if (format != "summary" && format != "json") {
    return Usage(absl::InvalidArgumentError("--format is summary or json"), p.Help());
  }
  // -z alone means "for this long": the count bound is lifted unless -n was given too.
  const bool n_given = std::any_of(args.begin(), args.begin() + job_at, [](const std::string& a) {
    return a == "-n" || a.rfind("-n=", 0) == 0 || a == "--n" || a.rfind("--n=", 0) == 0;
  });
  if (options.duration_s > 0 && !n_given) options.total = 0;
  auto job = ParseJobArgs(Args(args.begin() + job_at, args.end()));
  if (!job.ok()) return Fail(job.status());
  auto report = RunBench(options, job->request);
  if (!report.ok()) return Usage(report.status(), p.Help());
  std::cout << (format == "json" ? FormatBenchJson(*report) : FormatBenchSummary(*report));
  const bool all_ok = report->status_codes.size() == 1 && report->status_codes.count("OK") == 1;
  return all_ok ? kOk : kFailed;
}

int DemoCommand(const Args& args_in) {
  Args args = args_in;
  ConnectionOptions connection;
  connection.server.clear();
  const std::string usage =
      "usage: tryon demo [--out DIR] [--server HOST:PORT]\n"
      "Makes a sleeve-like tube, bends it at the elbow with wrinkles (the source), and a larger\n"
      "size of it (the target); runs a real transfer job and writes the meshes as OBJ into DIR.\n"
      "Without --server it starts tryon-server (next to this binary) on a free loopback port\n"
      "and stops it afterwards.";
  if (absl::Status s = ExtractConnection(args, &connection); !s.ok())
    return ConnectionFailure(s, usage);
  const bool own_server = connection.server.empty() || std::getenv("TRYON_SERVER") != nullptr
                              ? connection.server.empty()
                              : false;
  std::string out_dir = "demo-out";
  int workers = 2, around = 48, along = 96;
  util::FlagParser p(usage);
  p.AddString("out", &out_dir, "directory for the meshes");
  p.AddInt("workers", &workers, "workers of the server the demo starts");
  p.AddInt("around", &around, "tube segments round (2 x around x along triangles)");
  p.AddInt("along", &along, "tube segments along");
  if (absl::Status s = p.Parse(args); !s.ok()) return Usage(s, p.Help());
  if (p.help_requested()) {
    std::cout << p.Help();
    return kOk;
  }
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) return Fail(absl::PermissionDeniedError(absl::StrCat("cannot create ", out_dir)));
  if (around < 3 || along < 1 || static_cast<int64_t>(around) * along > 2'000'000) {
    return Usage(absl::InvalidArgumentError("--around >= 3, --along >= 1, at most 4M triangles"),
                 p.Help());
  }

  std::cout << "demo: making sample meshes (a 600 mm sleeve bent 70 degrees with folds; a size "
               "larger target)\n";
  const DemoMeshes meshes = MakeDemoMeshes(around, along);
  for (const mesh::TriMesh* m :
       {&meshes.source_reference, &meshes.source_deformed, &meshes.target, &meshes.other_target}) {
    const std::string path = (std::filesystem::path(out_dir) / (m->name + ".obj")).string();
    if (absl::Status s = SaveMesh(*m, path); !s.ok()) return Fail(s);
  }

  std::unique_ptr<ServerProcess> server;
  if (own_server) {
    const std::string binary = SelfDirectory() + "/tryon-server";
    const std::string log = (std::filesystem::path(out_dir) / "server.log").string();
    auto started = ServerProcess::Start(binary, log, workers);
    if (!started.ok()) return Fail(started.status());
    server = *std::move(started);
    connection.server = server->address();
    std::cout << "demo: started tryon-server pid " << server->pid() << " on " << connection.server
              << " (log: " << log << ")\n";
  }

  JobArgs job;
  v1::TransferJob* transfer = job.request.mutable_transfer();
  auto encode = [](const mesh::TriMesh& m, v1::MeshInput* in) -> absl::Status {
    auto bytes = mesh::EncodeDraco(m);
    if (!bytes.ok()) return bytes.status();
    in->set_draco(*std::move(bytes));
    in->set_expected_vertices(m.num_vertices());
    return absl::OkStatus();
  };
  for (auto [m, in] : {std::pair{&meshes.source_reference, transfer->mutable_source_reference()},
                       std::pair{&meshes.source_deformed, transfer->add_source_deformed()},
                       std::pair{&meshes.target, transfer->mutable_target()}}) {
    if (absl::Status s = encode(*m, in); !s.ok()) return Fail(s);
  }
  job.request.set_client_tag("demo");
  const std::string result_path = (std::filesystem::path(out_dir) / "result.obj").string();

  TryonClient client(connection);
  v1::JobResult result;
  std::cout << "demo: running transfer on " << connection.server << "\n";
  grpc::Status status = client.Run(job.request, [&](const v1::JobEvent& event) {
    PrintEvent(event);
    if (event.has_result()) result = event.result();
  });
  int rc = kOk;
  if (!status.ok()) {
    rc = Fail(status);
  } else if (absl::Status s = WriteResults(result, result_path); !s.ok()) {
    rc = Fail(s);
  } else {
    auto solved = mesh::DecodeDraco(result.meshes(0).draco(), "result");
    if (solved.ok()) {
      // How close the result comes to the target bent by the same elbow bend (the folds come on
      // top, so a few mm are expected).
      const Eigen::VectorXd d = (solved->positions - meshes.target_bent.positions).rowwise().norm();
      std::cout << absl::StrFormat(
          "demo: result vs. the target bent the same way: mean %.1f mm, max %.1f mm (the "
          "transferred folds account for the difference)\n",
          d.mean(), d.maxCoeff());
    }
    std::cout << "demo: wrote " << out_dir
              << "/{source_reference,source_deformed,target,result}.obj\n";
  }
  if (rc == kOk) {
    // The same pose onto the larger size meshed differently: the pattern mode (front and back
    // panels from the UV charts, non-rigid ICP, many-to-many transfer).
    if (absl::Status s = encode(meshes.other_target, transfer->mutable_target()); !s.ok()) {
      rc = Fail(s);
    }
    const std::string other_path =
        (std::filesystem::path(out_dir) / "result_other_topology.obj").string();
    std::cout << "demo: running transfer onto a target of another topology ("
              << meshes.other_target.num_vertices() << " vs "
              << meshes.source_reference.num_vertices() << " vertices: pattern mode)\n";
    v1::JobResult other;
    status = client.Run(job.request, [&](const v1::JobEvent& event) {
      PrintEvent(event);
      if (event.has_result()) other = event.result();
    });
    if (rc != kOk) {
    } else if (!status.ok()) {
      rc = Fail(status);
    } else if (absl::Status s = WriteResults(other, other_path); !s.ok()) {
      rc = Fail(s);
    } else if (auto solved = mesh::DecodeDraco(other.meshes(0).draco(), "result"); solved.ok()) {
      const Eigen::VectorXd d =
          (solved->positions - meshes.other_target_bent.positions).rowwise().norm();
      std::cout << absl::StrFormat(
          "demo: other-topology result vs. that target bent the same way: mean %.1f mm, max %.1f "
          "mm\ndemo: wrote %s\n",
          d.mean(), d.maxCoeff(), other_path);
    }
  }
  if (server != nullptr) {
    const int code = server->Stop();
    std::cout << "demo: stopped tryon-server (exit code " << code << ")\n";
  }
  return rc;
}

}  // namespace tryon::client
