#pragma once
// FlagParser: the command-line flags of tryon-server and the tryon CLI. `--name value` and
// `--name=value`; each flag may fall back to an environment variable; `--help` anywhere asks for
// the help text. Errors name the flag and the value and say what was expected.

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "absl/status/status.h"

namespace tryon::util {

class FlagParser {
 public:
  explicit FlagParser(std::string usage) : usage_(std::move(usage)) {}

  void AddString(std::string name, std::string* value, std::string help, std::string env = "");
  void AddInt(std::string name, int* value, std::string help, std::string env = "");
  void AddInt64(std::string name, int64_t* value, std::string help, std::string env = "");
  void AddDouble(std::string name, double* value, std::string help, std::string env = "");
  // A switch: `--name` sets true; `--name=false` sets false.
  void AddBool(std::string name, bool* value, std::string help, std::string env = "");
  // May be given several times; each occurrence appends.
  void AddRepeated(std::string name, std::vector<std::string>* values, std::string help);
  // Short alias, e.g. Alias("o", "output") lets `-o FILE` stand for `--output FILE`.
  void Alias(std::string short_name, std::string long_name);

  // Applies environment fallbacks, then the arguments. Non-flag arguments go to `positional`
  // (nullptr: they are an error). `--` ends flag parsing.
  absl::Status Parse(const std::vector<std::string>& args,
                     std::vector<std::string>* positional = nullptr);

  bool help_requested() const { return help_requested_; }
  std::string Help() const;

 private:
  struct Flag {
    std::string name;
    std::string help;
    std::string env;
    std::string default_text;
    bool is_bool = false;
    bool is_repeated = false;
    std::function<absl::Status(const std::string&)> set;
  };
  Flag* Find(const std::string& name);
  void Add(Flag flag) { flags_.push_back(std::move(flag)); }

  std::string usage_;
  std::vector<Flag> flags_;
  std::vector<std::pair<std::string, std::string>> aliases_;
  bool help_requested_ = false;
};

}  // namespace tryon::util
