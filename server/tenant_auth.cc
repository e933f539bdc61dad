#include "server/tenant_auth.h"

#include <sys/stat.h>

#include <fstream>
#include <sstream>
#include <vector>

#include <spdlog/spdlog.h>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "server/sha256.h"

namespace tryon::server {
namespace {

bool ValidTenant(absl::string_view name) {
  if (name.empty() || name.size() > 64) return false;
  for (char c : name) {
    if (!absl::ascii_isalnum(static_cast<unsigned char>(c)) && c != '.' && c != '_' && c != '-') {
      return false;
    }
  }
  return true;
}

bool ValidSha256Hex(absl::string_view hex) {
  if (hex.size() != 64) return false;
  for (char c : hex) {
    if (!absl::ascii_isxdigit(static_cast<unsigned char>(c))) return false;
  }
  return true;
}

// The file's modification time (ns) and size, which say whether it changed; false if unreadable.
bool Stamp(const std::string& path, int64_t* mtime_ns, int64_t* size) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return false;
  *mtime_ns = static_cast<int64_t>(st.st_mtim.tv_sec) * 1'000'000'000 + st.st_mtim.tv_nsec;
  *size = static_cast<int64_t>(st.st_size);
  return true;
}

}  // namespace

absl::StatusOr<TokenTable> TokenTable::Parse(absl::string_view text, const std::string& name) {
  TokenTable table;
  int line_number = 0;
  for (absl::string_view line : absl::StrSplit(text, '\n')) {
    ++line_number;
    if (const size_t hash = line.find('#'); hash != absl::string_view::npos) {
      line = line.substr(0, hash);
    }
    const std::vector<absl::string_view> fields =
        absl::StrSplit(line, absl::ByAnyChar(" \t\r"), absl::SkipEmpty());
    if (fields.empty()) continue;
    auto bad = [&](const std::string& why) {
      return absl::InvalidArgumentError(absl::StrCat(name, ":", line_number, ": ", why));
    };
    if (fields.size() != 2) return bad("expected 'TENANT SHA256_HEX_OF_TOKEN'");
    if (!ValidTenant(fields[0])) return bad("a tenant is 1-64 of A-Z a-z 0-9 . _ -");
    if (!ValidSha256Hex(fields[1])) {
      return bad("the token's SHA-256 must be 64 hex digits (e.g. from `sha256sum`)");
    }
    const std::string hex = absl::AsciiStrToLower(fields[1]);
    if (!table.tenants_.emplace(hex, std::string(fields[0])).second) {
      return bad("this token hash is listed twice");
    }
  }
  if (table.tenants_.empty()) return absl::InvalidArgumentError(name + ": no tokens");
  return table;
}

const std::string* TokenTable::TenantOf(absl::string_view token) const {
  const auto it = tenants_.find(Sha256Hex(std::string_view(token.data(), token.size())));
  return it == tenants_.end() ? nullptr : &it->second;
}

absl::StatusOr<TokenTable> TenantAuth::ReadTable(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return TokenTable::Parse(text.str(), path);
}

absl::StatusOr<std::unique_ptr<TenantAuth>> TenantAuth::Create(const std::string& path) {
  std::unique_ptr<TenantAuth> auth(new TenantAuth(path));
  if (path.empty()) return auth;
  if (!Stamp(path, &auth->mtime_ns_, &auth->size_)) {
    return absl::NotFoundError(absl::StrCat("--auth-tokens '", path, "': cannot read it"));
  }
  auto table = ReadTable(path);
  if (!table.ok()) return table.status();
  auth->table_ = std::make_shared<const TokenTable>(*std::move(table));
  auth->next_check_ = std::chrono::steady_clock::now() + std::chrono::seconds(1);
  spdlog::info("auth: {} token(s) from {}", auth->table_->size(), path);
  return auth;
}

std::shared_ptr<const TokenTable> TenantAuth::Current() {
  std::lock_guard<std::mutex> lock(mu_);
  const auto now = std::chrono::steady_clock::now();
  if (now < next_check_) return table_;
  next_check_ = now + std::chrono::seconds(1);
  int64_t mtime = 0, size = 0;
  if (!Stamp(path_, &mtime, &size)) return table_;  // a file being replaced: keep the last
  if (mtime == mtime_ns_ && size == size_) return table_;
  mtime_ns_ = mtime;
  size_ = size;
  auto table = ReadTable(path_);
  if (!table.ok()) {
    spdlog::warn("auth: {} changed but does not parse ({}); keeping the {} token(s) before", path_,
                 std::string(table.status().message()), table_->size());
    return table_;
  }
  table_ = std::make_shared<const TokenTable>(*std::move(table));
  spdlog::info("auth: reloaded {} token(s) from {}", table_->size(), path_);
  return table_;
}

absl::StatusOr<std::string> TenantAuth::Authenticate(const grpc::ServerContextBase& context) {
  if (!enabled()) return std::string();
  const auto& metadata = context.client_metadata();
  const auto it = metadata.find("authorization");
  if (it == metadata.end()) {
    return absl::UnauthenticatedError(
        "this server needs a token: send 'authorization: Bearer TOKEN' metadata (CLI: "
        "--token-file FILE or TRYON_TOKEN)");
  }
  const absl::string_view value(it->second.data(), it->second.size());
  constexpr absl::string_view kBearer = "Bearer ";
  if (!absl::StartsWithIgnoreCase(value, kBearer) || value.size() == kBearer.size()) {
    return absl::UnauthenticatedError("the authorization metadata must be 'Bearer TOKEN'");
  }
  const std::shared_ptr<const TokenTable> table = Current();
  const std::string* tenant = table->TenantOf(value.substr(kBearer.size()));
  if (tenant == nullptr) return absl::UnauthenticatedError("the token is not valid here");
  return *tenant;
}

}  // namespace tryon::server
