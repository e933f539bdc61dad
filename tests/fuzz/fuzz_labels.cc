// ParseVertexLabels (core/pattern/vertex_labels.h), the CLI's --source-labels/--target-labels
// files, then what the CLI does with them (ApplyVertexLabels onto the mesh, which runs
// FaceLabelsFromVertexLabels and its seam propagation): here onto a triangle strip with one vertex
// per label, so every face has edge neighbours and seam-only runs are propagated.
#include <algorithm>
#include <cstdint>

#include "core/mesh/validate.h"
#include "core/pattern/vertex_labels.h"
#include "tests/fuzz/fuzz_common.h"

namespace {

constexpr int kMaxVertices = 1 << 14;

tryon::mesh::TriMesh Strip(int n) {
  tryon::mesh::TriMesh m;
  m.name = "strip";
  m.positions.resize(n, 3);
  for (int v = 0; v < n; ++v) m.positions.row(v) << v / 2, v % 2, 0;
  const int nf = std::max(0, n - 2);
  m.faces.resize(nf, 3);
  for (int f = 0; f < nf; ++f) {
    if (f % 2 == 0) {
      m.faces.row(f) << f, f + 1, f + 2;
    } else {
      m.faces.row(f) << f + 1, f, f + 2;
    }
  }
  return m;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace tryon;
  auto labels = pattern::ParseVertexLabels(fuzz::AsText(data, size), "fuzz.txt");
  if (!labels.ok()) {
    fuzz::CheckRejection(labels.status());
    return 0;
  }
  for (const std::string& label : *labels) FUZZ_CHECK(!label.empty(), "an empty label");
  const int n = static_cast<int>(labels->size());
  if (n > kMaxVertices) return 0;
  mesh::TriMesh strip = Strip(n);
  const absl::Status applied = pattern::ApplyVertexLabels(*labels, &strip);
  if (!applied.ok()) {
    fuzz::CheckRejection(applied);
    return 0;
  }
  const absl::Status structure = mesh::ValidateStructure(strip);
  FUZZ_CHECK(structure.ok(), structure.ToString());
  // One label too many for the mesh: refused.
  mesh::TriMesh smaller = Strip(n > 0 ? n - 1 : 0);
  if (n > 0) {
    FUZZ_CHECK(!pattern::ApplyVertexLabels(*labels, &smaller).ok(), "label count not checked");
  }
  return 0;
}
