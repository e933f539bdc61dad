#pragma once
// SHA-256 as lowercase hex (OpenSSL), the id of an uploaded asset.

#include <string>
#include <string_view>

namespace tryon::server {

std::string Sha256Hex(std::string_view bytes);

// Incremental form for client-streamed uploads.
class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;
  void Update(std::string_view bytes);
  std::string FinalHex();

 private:
  struct State;
  State* state_;
};

}  // namespace tryon::server
