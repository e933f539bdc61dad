#pragma once
// Input validation. Every message names the mesh and the fault, e.g.
//   "mesh 'target': vertex 12 has a non-finite coordinate (nan)".
// All failures are INVALID_ARGUMENT: they describe something the caller must fix.

#include <cstdint>

#include "absl/status/status.h"
#include "core/mesh/tri_mesh.h"

namespace tryon::mesh {

struct MeshLimits {
  int64_t max_vertices = 2'000'000;
  int64_t max_faces = 4'000'000;
};

// Checks: non-empty (>= 3 vertices, >= 1 face), finite coordinates, face and uv indices in range,
// uv_faces/face_labels/attribute sizes consistent, no degenerate triangles (repeated index or
// area below 1e-12 of the bounding-box diagonal squared), within `limits`.
// Checks in this order: limits, non-empty, structure (ValidateStructure), finite values
// (positions, uvs, normals, attributes), degenerate triangles (reports how many and the first).
absl::Status ValidateMesh(const TriMesh& mesh, const MeshLimits& limits = {});

// The structural part of ValidateMesh, cheap and without geometry: face, uv-face and face-label
// indices in range; uv_faces, normals, face_labels and vertex-attribute sizes consistent with the
// vertex and face counts. Writers and encoders call it before they index anything.
absl::Status ValidateStructure(const TriMesh& mesh);

// Checks that `b` has exactly the vertex count and faces of `a` (e.g. a posed source and its
// reference). The message names both meshes and the first differing face.
absl::Status ValidateSameTopology(const TriMesh& a, const TriMesh& b);

}  // namespace tryon::mesh
