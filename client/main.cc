// tryon: the command-line client of the tryon service.

#include <cstring>
#include <iostream>
#include <map>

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
    "  convert IN OUT        OBJ <-> Draco (.obj, .drc), keeping vertex order\n"
    "  template import-makehuman DIR -o FILE.drc   a body template for tryon-server --templates\n"
    "  demo                  start a local server, run a real transfer on sample meshes it makes,\n"
    "                        write the results, stop the server\n"
    "\n"
    "JOB is transfer, adapt-body or fit, e.g.\n"
    "  tryon run transfer --source-ref S.obj --source-deformed S_posed.obj --target T.obj -o "
    "out.obj\n"
    "\n"
    "Every command takes --server HOST:PORT (env TRYON_SERVER, default 127.0.0.1:50051) and\n"
    "--timeout SECONDS (the call's deadline). Exit codes: 0 ok, 1 the server or a file refused\n"
    "(\"tryon: CODE: message\" on stderr), 2 bad usage.\n";

}  // namespace

int main(int argc, char** argv) {
  using namespace tryon::client;
  const std::map<std::string, int (*)(const Args&)> commands = {
      {"run", RunCommand},       {"submit", SubmitCommand},   {"watch", WatchCommand},
      {"get", GetCommand},       {"cancel", CancelCommand},   {"put", PutCommand},
      {"health", HealthCommand}, {"convert", ConvertCommand}, {"bench", BenchCommand},
      {"demo", DemoCommand},     {"predict", PredictCommand}, {"template", TemplateCommand},
  };
  if (argc < 2 || std::strcmp(argv[1], "--help") == 0 || std::strcmp(argv[1], "-h") == 0 ||
      std::strcmp(argv[1], "help") == 0) {
    std::cout << kHelp;
    return argc < 2 ? 2 : 0;
  }
  if (std::strcmp(argv[1], "--version") == 0 || std::strcmp(argv[1], "version") == 0) {
    std::cout << "tryon 0.1.0 (API tryon.v1)\n";
    return 0;
  }
  auto it = commands.find(argv[1]);
  if (it == commands.end()) {
    std::cerr << "tryon: unknown command '" << argv[1] << "'\n\n" << kHelp;
    return 2;
  }
  return it->second(Args(argv + 2, argv + argc));
}
