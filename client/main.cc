// tryon: the command-line client of the tryon service.

#include <cstring>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include "client/commands.h"

namespace {

constexpr char kHelp[] =
    "tryon: command-line client of the tryon garment try-on service (gRPC API tryon.v1).\n"
    "\n"
    "Usage: tryon COMMAND [flags]      (tryon COMMAND --help for its flags)\n"
    "\n"
    "Jobs:\n"
    "  run JOB [flags]       submit a job, print its stages as they stream in, write the results\n"
    "  submit JOB [flags]    submit a job and print its id at once\n"
    "  watch JOB_ID          follow a job's events\n"
    "  get JOB_ID            a job's state, timings and result (-o writes the result meshes)\n"
    "  cancel JOB_ID         cancel a queued or running job\n"
    "  put FILE              upload a mesh once; jobs then name it as asset:SHA256\n"
    "  predict [flags]       body measurements from a few known ones (ANSUR II), at once\n"
    "Operations:\n"
    "  health                the server's grpc.health.v1 status\n"
    "  bench [flags] JOB ... load test (ghz-style: -c -n -z --rps --connections --format json)\n"
    "Files:\n"
    "  convert IN OUT        OBJ <-> Draco <-> glTF binary (.obj, .drc, .glb)\n"
    "  template import-makehuman DIR -o FILE.drc   a body template for tryon-server --templates\n"
    "  demo                  start a local server, run a real transfer on sample meshes it makes,\n"
    "                        write the results, stop the server\n"
    "\n"
    "JOB is transfer, adapt-body or fit, e.g.\n"
    "  tryon run transfer --source-ref S.obj --source-deformed S_posed.obj --target T.obj -o "
    "out.obj\n"
    "\n"
    "Every command takes the connection flags --server HOST:PORT (env TRYON_SERVER, default\n"
    "127.0.0.1:50051) and --timeout SECONDS (the call's deadline), and for TLS --tls (env\n"
    "TRYON_TLS=1), --ca FILE (TRYON_CA: the CA that signed the server's certificate; default the\n"
    "system roots), --cert FILE --key FILE (TRYON_CERT, TRYON_KEY: a client certificate for\n"
    "mutual TLS) and --server-name NAME (TRYON_SERVER_NAME: the name the server's certificate\n"
    "carries, when it is not the address); --ca, --cert and --server-name imply --tls. A server\n"
    "started with --auth-tokens wants a token: --token-file FILE (its first line) or env\n"
    "TRYON_TOKEN, sent as 'authorization: Bearer TOKEN' on every call. They go after the\n"
    "command or before it, as in\n"
    "  tryon --server tryon.internal:50051 --tls --ca ca.crt --timeout 30 run transfer ...\n"
    "Exit codes: 0 ok, 1 the server or a file refused (\"tryon: CODE: message\" on stderr),\n"
    "2 bad usage.\n";

}  // namespace

int main(int argc, char** argv) {
  using namespace tryon::client;
  const std::map<std::string, int (*)(const Args&)> commands = {
      {"run", RunCommand},       {"submit", SubmitCommand},   {"watch", WatchCommand},
      {"get", GetCommand},       {"cancel", CancelCommand},   {"put", PutCommand},
      {"health", HealthCommand}, {"convert", ConvertCommand}, {"bench", BenchCommand},
      {"demo", DemoCommand},     {"predict", PredictCommand}, {"template", TemplateCommand},
  };
  // The connection flags may also stand before the command, as git's and kubectl's global flags
  // do (`tryon --server H:P run transfer ...`); they are handed to the command after its own.
  const Args all(argv, argv + argc);
  int command = 1;
  while (true) {
    const int length = ConnectionFlagLength(all, command);
    if (length < 0) {
      std::cerr << "tryon: " << all[command] << " needs a value ("
                << ConnectionFlagUsage(all[command]) << ")\n\n"
                << kHelp;
      return 2;
    }
    if (length == 0) break;
    command += length;
  }
  const Args global(all.begin() + 1, all.begin() + command);
  if (argc <= command || std::strcmp(argv[command], "--help") == 0 ||
      std::strcmp(argv[command], "-h") == 0 || std::strcmp(argv[command], "help") == 0) {
    std::cout << kHelp;
    return argc <= command ? 2 : 0;
  }
  if (std::strcmp(argv[command], "--version") == 0 || std::strcmp(argv[command], "version") == 0) {
    std::cout << "tryon 0.1.0 (API tryon.v1)\n";
    return 0;
  }
  auto it = commands.find(argv[command]);
  if (it == commands.end()) {
    std::cerr << "tryon: unknown command '" << argv[command] << "'\n\n" << kHelp;
    return 2;
  }
  Args args(argv + command + 1, argv + argc);
  // Commands that reach no server (convert, template) have no use for the connection flags.
  const bool connects = it->first != "convert" && it->first != "template";
  if (connects) args.insert(args.end(), global.begin(), global.end());
  return it->second(args);
}
