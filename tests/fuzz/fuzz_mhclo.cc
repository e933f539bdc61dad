// ParseMhclo (core/body/mhclo.h) on arbitrary text, then RefitMhclo onto a body just large enough
// for the binding (and onto one vertex too few, which must be refused).
#include <algorithm>
#include <cstdint>

#include "core/body/mhclo.h"
#include "tests/fuzz/fuzz_common.h"

namespace {

constexpr int kMaxBody = 1 << 16;  // larger bindings are only checked against a smaller body

tryon::mesh::Positions Body(int n) {
  tryon::mesh::Positions body(n, 3);
  for (int v = 0; v < n; ++v) body.row(v) << v % 7, (v * 13) % 11 - 5.0, v * 0.5;
  return body;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace tryon;
  auto binding = body::ParseMhclo(fuzz::AsText(data, size), "fuzz");
  if (!binding.ok()) {
    fuzz::CheckRejection(binding.status());
    return 0;
  }
  FUZZ_CHECK(!binding->vertices.empty(), "a binding without vertices was accepted");
  const int needed = binding->max_body_vertex();
  FUZZ_CHECK(needed >= 0, "binding vertices with negative indices");
  if (needed < kMaxBody) {
    auto fitted = body::RefitMhclo(*binding, Body(needed + 1));
    if (fitted.ok()) {
      FUZZ_CHECK(fitted->rows() == static_cast<Eigen::Index>(binding->vertices.size()),
                 "one refit position per garment vertex");
    } else {
      fuzz::CheckRejection(fitted.status());
    }
  }
  auto too_small = body::RefitMhclo(*binding, Body(std::min(needed, kMaxBody)));
  FUZZ_CHECK(!too_small.ok(), "a body without the binding's largest vertex was accepted");
  return 0;
}
