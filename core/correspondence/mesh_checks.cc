#include "core/correspondence/mesh_checks.h"

#include <string>

#include "absl/strings/str_cat.h"

namespace tryon::correspondence {

absl::Status CheckCorrespondenceMesh(const mesh::TriMesh& m, const char* role) {
  const std::string what = absl::StrCat(role, " mesh '", m.name, "'");
  if (m.num_faces() == 0) return absl::InvalidArgumentError(absl::StrCat(what, " has no faces"));
  for (int f = 0; f < m.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int v = m.faces(f, k);
      if (v < 0 || v >= m.num_vertices()) {
        return absl::InvalidArgumentError(absl::StrCat(what, ": face ", f, " has vertex index ", v,
                                                       " out of range [0, ", m.num_vertices(),
                                                       ")"));
      }
    }
  }
  for (int v = 0; v < m.num_vertices(); ++v) {
    if (!m.positions.row(v).allFinite()) {
      return absl::InvalidArgumentError(
          absl::StrCat(what, ": vertex ", v, " has a non-finite coordinate"));
    }
  }
  return absl::OkStatus();
}

}  // namespace tryon::correspondence
