#pragma once
// The `tryon` CLI's subcommands. Each takes its arguments (after the subcommand name) and returns
// the process exit code: 0 success, 1 the server or a file said no (message on stderr as
// "tryon: CODE: message"), 2 bad usage.

#include <string>
#include <vector>

namespace tryon::client {

using Args = std::vector<std::string>;

// The connection flags every command takes, wherever they stand (--server, --timeout, --tls,
// --ca, --cert, --key, --server-name): how many of args[i..] the flag at args[i] takes
// ("--flag VALUE" 2, "--flag=VALUE" or the switch --tls 1), 0 for any other argument, -1 when
// the flag's value is missing.
int ConnectionFlagLength(const Args& args, size_t i);

// "--ca FILE" for the connection flag `arg` (also given as --ca=...), "" for any other argument.
std::string ConnectionFlagUsage(const std::string& arg);

int RunCommand(const Args& args);
int SubmitCommand(const Args& args);
int WatchCommand(const Args& args);
int GetCommand(const Args& args);
int CancelCommand(const Args& args);
int PutCommand(const Args& args);
int HealthCommand(const Args& args);
int ConvertCommand(const Args& args);
int BenchCommand(const Args& args);
int PredictCommand(const Args& args);
int TemplateCommand(const Args& args);
int DemoCommand(const Args& args);

}  // namespace tryon::client
