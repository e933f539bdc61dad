#pragma once
// ServerProcess: starts a tryon-server child on loopback port 0, learns its port from the first
// log line, and stops it (SIGTERM, then wait) when done. Used by `tryon demo`: it stops what it
// starts, by the PID it started.

#include <sys/types.h>

#include <string>
#include <thread>

#include "absl/status/statusor.h"

namespace tryon::client {

class ServerProcess {
 public:
  // `binary`: path of tryon-server. Its log goes to `log_path`.
  static absl::StatusOr<std::unique_ptr<ServerProcess>> Start(const std::string& binary,
                                                              const std::string& log_path,
                                                              int workers);
  ~ServerProcess();  // Stop()

  std::string address() const { return "127.0.0.1:" + std::to_string(port_); }
  pid_t pid() const { return pid_; }
  // SIGTERM and wait; returns the exit code (or -signal).
  int Stop();

 private:
  ServerProcess() = default;
  pid_t pid_ = -1;
  int port_ = 0;
  int out_fd_ = -1;
  std::thread copier_;
  int exit_code_ = 0;
};

// The directory of the running executable (to find tryon-server next to tryon).
std::string SelfDirectory();

}  // namespace tryon::client
