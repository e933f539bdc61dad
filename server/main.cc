// tryon-server: parses flags, starts the service, re-checks its TLS files on SIGHUP, drains on
// SIGTERM/SIGINT, exits 0.

#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <iostream>
#include <string_view>
#include <vector>

#include <spdlog/spdlog.h>

#include "server/tryon_server.h"
#include "server/warm_start.h"

namespace {

// Self-pipe: the handler (on whatever thread the kernel picks) only writes the signal number;
// the main thread reads it and drains outside signal context.
int g_signal_pipe[2] = {-1, -1};

void OnSignal(int signal) {
  const unsigned char byte = static_cast<unsigned char>(signal);
  (void)!write(g_signal_pipe[1], &byte, 1);
}

void InstallSignalHandlers() {
  if (pipe(g_signal_pipe) != 0) return;
  struct sigaction action {};
  action.sa_handler = OnSignal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESTART;
  sigaction(SIGTERM, &action, nullptr);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGHUP, &action, nullptr);
  signal(SIGPIPE, SIG_IGN);
}

int WaitForSignal() {
  unsigned char byte = 0;
  while (read(g_signal_pipe[0], &byte, 1) != 1) {
  }
  return byte;
}

}  // namespace

int main(int argc, char** argv) {
  InstallSignalHandlers();
  auto config = tryon::server::ParseServerFlags(argc, argv);
  if (!config.ok()) {
    if (absl::IsNotFound(config.status())) {  // --help
      std::cout << config.status().message();
      return 0;
    }
    std::cerr << "tryon-server: " << config.status().message() << "\n";
    return 2;
  }
  spdlog::set_pattern("%Y-%m-%dT%H:%M:%S.%e %^%l%$ %v");
  tryon::server::WarmStart(config->warm_heap_mb);  // before any thread exists

  tryon::server::TryonServer server(*config);
  if (absl::Status s = server.Start(); !s.ok()) {
    spdlog::critical("tryon-server: {}", std::string(s.message()));
    return 1;
  }
  const std::string host = config->listen.substr(0, config->listen.rfind(':'));
  // The first line always says where the server listens (port 0 picks one), whatever the level.
  spdlog::info("tryon-server listening on {}:{} (metrics port {})", host, server.grpc_port(),
               server.metrics_port());
  spdlog::set_level(spdlog::level::from_str(config->log_level));
  for (const std::string& line : config->Describe()) spdlog::info("config {}", line);
  spdlog::info("workers={} (effective)", server.pool().workers());
  auto log_lines = [](const std::vector<std::string>& lines) {
    for (const std::string& line : lines) {
      constexpr std::string_view kWarning = "WARNING ";
      if (line.rfind(kWarning, 0) == 0) {
        spdlog::warn("{}", line.substr(kWarning.size()));
      } else {
        spdlog::info("{}", line);
      }
    }
  };
  log_lines(server.TransportLog());

  int signal = WaitForSignal();
  while (signal == SIGHUP) {
    log_lines(server.CheckTlsFilesNow());
    signal = WaitForSignal();
  }
  spdlog::info("received {}, shutting down", signal == SIGTERM ? "SIGTERM" : "SIGINT");
  server.Drain(std::chrono::seconds(config->shutdown_grace_seconds));
  spdlog::info("tryon-server stopped");
  return 0;
}
