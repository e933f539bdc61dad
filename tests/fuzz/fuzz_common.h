#pragma once
// Shared by the libFuzzer targets: invariant checks that abort (so libFuzzer records the input as
// a crash) and the data directory.

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "core/mesh/tri_mesh.h"

// Aborts with a message unless `cond` holds: a decoder broke its own contract.
#define FUZZ_CHECK(cond, what)                                                                  \
  do {                                                                                          \
    if (!(cond)) {                                                                              \
      std::fprintf(stderr, "FUZZ_CHECK failed at %s:%d: %s\n  %s\n", __FILE__, __LINE__, #cond, \
                   std::string(what).c_str());                                                  \
      std::abort();                                                                             \
    }                                                                                           \
  } while (0)

namespace tryon::fuzz {

inline std::string_view AsText(const uint8_t* data, size_t size) {
  return std::string_view(reinterpret_cast<const char*>(data), size);
}

// Rejections must be INVALID_ARGUMENT (every parser documents it): anything else (INTERNAL,
// UNKNOWN from a stray exception) is a finding.
inline void CheckRejection(const absl::Status& status) {
  FUZZ_CHECK(status.code() == absl::StatusCode::kInvalidArgument, status.ToString());
  FUZZ_CHECK(!status.message().empty(), "an error without a message");
}

// The shared data (../shared/data): $TRYON_DATA_DIR, else the build's TRYON_DATA_DIR.
inline std::string DataDir() {
  if (const char* env = std::getenv("TRYON_DATA_DIR"); env != nullptr && *env != '\0') return env;
#ifdef TRYON_DATA_DIR
  return TRYON_DATA_DIR;
#else
  return "../shared/data";
#endif
}

// Equal, NaN equal to NaN (decoders keep NaN payloads as they are, not their sign).
inline bool SameValue(double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); }

template <typename A, typename B>
bool SameMatrix(const A& a, const B& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) return false;
  for (Eigen::Index r = 0; r < a.rows(); ++r) {
    for (Eigen::Index c = 0; c < a.cols(); ++c) {
      if (!SameValue(static_cast<double>(a(r, c)), static_cast<double>(b(r, c)))) return false;
    }
  }
  return true;
}

}  // namespace tryon::fuzz
