#pragma once
// The input check the correspondence stages share: faces present, indices in range, finite
// coordinates. (Degenerate triangles are each stage's own rule.)

#include "absl/status/status.h"
#include "core/mesh/tri_mesh.h"

namespace tryon::correspondence {

// INVALID_ARGUMENT naming `role` and the mesh.
absl::Status CheckCorrespondenceMesh(const mesh::TriMesh& m, const char* role);

}  // namespace tryon::correspondence
