#include "client/server_process.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <regex>

#include "absl/strings/str_cat.h"

namespace tryon::client {

std::string SelfDirectory() {
  std::error_code ec;
  const auto self = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? "." : self.parent_path().string();
}

absl::StatusOr<std::unique_ptr<ServerProcess>> ServerProcess::Start(const std::string& binary,
                                                                    const std::string& log_path,
                                                                    int workers) {
  if (access(binary.c_str(), X_OK) != 0) {
    return absl::NotFoundError(
        absl::StrCat("cannot run '", binary, "': build it (cmake --build build) or pass --server"));
  }
  int pipe_fds[2];
  if (pipe(pipe_fds) != 0) return absl::InternalError("pipe() failed");
  const std::string workers_flag = absl::StrCat("--workers=", workers);
  const pid_t pid = fork();
  if (pid < 0) return absl::InternalError("fork() failed");
  if (pid == 0) {
    // If the demo dies, the server it started goes with it.
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    dup2(pipe_fds[1], STDOUT_FILENO);
    dup2(pipe_fds[1], STDERR_FILENO);
    close(pipe_fds[0]);
    close(pipe_fds[1]);
    execl(binary.c_str(), binary.c_str(), "--listen=127.0.0.1:0", "--metrics-listen=127.0.0.1:0",
          workers_flag.c_str(), "--shutdown-grace-seconds=5", static_cast<char*>(nullptr));
    _exit(127);
  }
  close(pipe_fds[1]);
  std::unique_ptr<ServerProcess> process(new ServerProcess());
  process->pid_ = pid;
  process->out_fd_ = pipe_fds[0];

  // Read log lines until the one that names the port (10 s at most).
  const std::regex listening(R"(listening on [^ ]*:(\d+))");
  std::string buffer;
  std::ofstream log(log_path, std::ios::trunc);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (process->port_ == 0) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) break;
    pollfd pfd{process->out_fd_, POLLIN, 0};
    if (poll(&pfd, 1, static_cast<int>(left.count())) <= 0) continue;
    char chunk[4096];
    const ssize_t n = read(process->out_fd_, chunk, sizeof(chunk));
    if (n <= 0) break;  // the server exited
    buffer.append(chunk, static_cast<size_t>(n));
    log.write(chunk, n);
    std::smatch match;
    if (std::regex_search(buffer, match, listening)) process->port_ = std::stoi(match[1]);
  }
  log.close();
  if (process->port_ == 0) {
    process->Stop();
    return absl::UnavailableError(
        absl::StrCat("tryon-server did not start; its output:\n", buffer));
  }
  // Keep draining its output into the log so it never blocks on a full pipe.
  process->copier_ = std::thread([fd = process->out_fd_, log_path] {
    std::ofstream out(log_path, std::ios::app);
    char chunk[4096];
    ssize_t n;
    while ((n = read(fd, chunk, sizeof(chunk))) > 0) out.write(chunk, n).flush();
  });
  return process;
}

int ServerProcess::Stop() {
  if (pid_ > 0) {
    kill(pid_, SIGTERM);
    int status = 0;
    waitpid(pid_, &status, 0);
    exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
    pid_ = -1;
  }
  if (copier_.joinable()) copier_.join();  // ends at EOF, once the child is gone
  if (out_fd_ >= 0) {
    close(out_fd_);
    out_fd_ = -1;
  }
  return exit_code_;
}

ServerProcess::~ServerProcess() { Stop(); }

}  // namespace tryon::client
