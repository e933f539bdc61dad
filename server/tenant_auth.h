#pragma once
// TenantAuth: who is calling. With --auth-tokens FILE every call of tryon.v1.Tryon must carry
// `authorization: Bearer TOKEN` metadata whose SHA-256 the file lists beside a tenant name; the
// tenant then owns the jobs and assets the call makes, and sees no other tenant's (the service
// answers NOT_FOUND, as for an unknown id). Without the flag there is one tenant, "" (no
// authentication: loopback deployments and the tests of old).
//
// The file: one `TENANT SHA256_HEX` a line (tenant: 1-64 of [A-Za-z0-9._-]; the hash of the
// token's bytes, 64 hex digits), `#` starts a comment, blank lines are skipped; a tenant may
// have several tokens (rotation). Only hashes are kept, and tokens are never logged. The file is
// read again when its modification time or size changes (checked at most once a second, on the
// calls themselves); a file that no longer parses keeps the last good table and logs why.

#include <chrono>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <unordered_map>

#include <grpcpp/server_context.h>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"

namespace tryon::server {

// A parsed token file: SHA-256 hex of a token -> its tenant.
class TokenTable {
 public:
  // INVALID_ARGUMENT naming the line for a malformed one, a duplicate hash or an empty file.
  static absl::StatusOr<TokenTable> Parse(absl::string_view text, const std::string& name);
  // The tenant whose token `token` is, or nullptr.
  const std::string* TenantOf(absl::string_view token) const;
  size_t size() const { return tenants_.size(); }

 private:
  std::unordered_map<std::string, std::string> tenants_;  // sha256 hex -> tenant
};

class TenantAuth {
 public:
  // No file: every caller is tenant "". Otherwise the file must parse now (INVALID_ARGUMENT or
  // NOT_FOUND at start-up, so a typo is not a server that refuses everyone).
  static absl::StatusOr<std::unique_ptr<TenantAuth>> Create(const std::string& path);

  bool enabled() const { return !path_.empty(); }
  // The caller's tenant, or UNAUTHENTICATED (no token, not a bearer token, an unknown token).
  absl::StatusOr<std::string> Authenticate(const grpc::ServerContextBase& context);

 private:
  explicit TenantAuth(std::string path) : path_(std::move(path)) {}
  static absl::StatusOr<TokenTable> ReadTable(const std::string& path);
  // Re-reads the file when it changed; keeps the last good table otherwise.
  std::shared_ptr<const TokenTable> Current();

  const std::string path_;
  std::mutex mu_;
  std::shared_ptr<const TokenTable> table_;
  std::chrono::steady_clock::time_point next_check_;
  int64_t mtime_ns_ = -1;
  int64_t size_ = -1;
};

}  // namespace tryon::server
