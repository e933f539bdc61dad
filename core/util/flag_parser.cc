#include "core/util/flag_parser.h"

#include <cstdlib>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"

namespace tryon::util {
namespace {

absl::Status BadValue(const std::string& name, const std::string& value, const char* expected) {
  return absl::InvalidArgumentError(
      absl::StrCat("flag --", name, ": '", value, "' is not ", expected));
}

}  // namespace

void FlagParser::AddString(std::string name, std::string* value, std::string help,
                           std::string env) {
  Add({name, std::move(help), std::move(env), *value, false, false, [value](const std::string& v) {
         *value = v;
         return absl::OkStatus();
       }});
}

void FlagParser::AddInt(std::string name, int* value, std::string help, std::string env) {
  Add({name, std::move(help), std::move(env), std::to_string(*value), false, false,
       [value, name](const std::string& v) {
         if (!absl::SimpleAtoi(v, value)) return BadValue(name, v, "an integer");
         return absl::OkStatus();
       }});
}

void FlagParser::AddInt64(std::string name, int64_t* value, std::string help, std::string env) {
  Add({name, std::move(help), std::move(env), std::to_string(*value), false, false,
       [value, name](const std::string& v) {
         if (!absl::SimpleAtoi(v, value)) return BadValue(name, v, "an integer");
         return absl::OkStatus();
       }});
}

void FlagParser::AddDouble(std::string name, double* value, std::string help, std::string env) {
  Add({name, std::move(help), std::move(env), absl::StrCat(*value), false, false,
       [value, name](const std::string& v) {
         if (!absl::SimpleAtod(v, value)) return BadValue(name, v, "a number");
         return absl::OkStatus();
       }});
}

void FlagParser::AddBool(std::string name, bool* value, std::string help, std::string env) {
  Add({name, std::move(help), std::move(env), *value ? "true" : "false", true, false,
       [value, name](const std::string& v) {
         if (!absl::SimpleAtob(v, value)) return BadValue(name, v, "true or false");
         return absl::OkStatus();
       }});
}

void FlagParser::AddRepeated(std::string name, std::vector<std::string>* values, std::string help) {
  Add({name, std::move(help), "", "", false, true, [values](const std::string& v) {
         values->push_back(v);
         return absl::OkStatus();
       }});
}

void FlagParser::Alias(std::string short_name, std::string long_name) {
  aliases_.emplace_back(std::move(short_name), std::move(long_name));
}

FlagParser::Flag* FlagParser::Find(const std::string& name) {
  std::string resolved = name;
  for (const auto& [alias, target] : aliases_) {
    if (alias == name) resolved = target;
  }
  for (Flag& flag : flags_) {
    if (flag.name == resolved) return &flag;
  }
  return nullptr;
}

absl::Status FlagParser::Parse(const std::vector<std::string>& args,
                               std::vector<std::string>* positional) {
  for (Flag& flag : flags_) {
    if (flag.env.empty()) continue;
    const char* env = std::getenv(flag.env.c_str());
    if (env == nullptr || *env == '\0') continue;
    if (absl::Status s = flag.set(env); !s.ok()) {
      return absl::InvalidArgumentError(absl::StrCat("environment ", flag.env, ": ", s.message()));
    }
  }
  bool flags_done = false;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (flags_done || arg.size() < 2 || arg[0] != '-') {
      if (positional == nullptr) {
        return absl::InvalidArgumentError(absl::StrCat("unexpected argument '", arg, "'"));
      }
      positional->push_back(arg);
      continue;
    }
    if (arg == "--") {
      flags_done = true;
      continue;
    }
    const std::string body = arg.substr(arg[1] == '-' ? 2 : 1);
    const size_t eq = body.find('=');
    const std::string name = body.substr(0, eq);
    if (name == "help" || name == "h") {
      help_requested_ = true;
      continue;
    }
    Flag* flag = Find(name);
    if (flag == nullptr) {
      return absl::InvalidArgumentError(
          absl::StrCat("unknown flag '", arg, "' (see --help for the flags)"));
    }
    std::string value;
    if (eq != std::string::npos) {
      value = body.substr(eq + 1);
    } else if (flag->is_bool) {
      value = "true";
    } else if (i + 1 < args.size()) {
      value = args[++i];
    } else {
      return absl::InvalidArgumentError(absl::StrCat("flag --", flag->name, " needs a value"));
    }
    if (absl::Status s = flag->set(value); !s.ok()) return s;
  }
  return absl::OkStatus();
}

std::string FlagParser::Help() const {
  std::string out = usage_;
  if (!out.empty() && out.back() != '\n') out += '\n';
  if (!flags_.empty()) out += "\nFlags:\n";
  for (const Flag& flag : flags_) {
    std::string left = absl::StrCat("  --", flag.name, flag.is_bool ? "" : " VALUE");
    for (const auto& [alias, target] : aliases_) {
      if (target == flag.name) left = absl::StrCat("  -", alias, ", ", left.substr(2));
    }
    if (left.size() < 28) left.resize(28, ' ');
    absl::StrAppend(&out, left, " ", flag.help);
    if (flag.is_repeated) absl::StrAppend(&out, " (repeatable)");
    if (!flag.default_text.empty()) absl::StrAppend(&out, " [default: ", flag.default_text, "]");
    if (!flag.env.empty()) absl::StrAppend(&out, " [env: ", flag.env, "]");
    out += '\n';
  }
  return out;
}

}  // namespace tryon::util
