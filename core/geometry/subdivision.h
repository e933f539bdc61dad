#pragma once
// Midpoint (1-to-4) subdivision: every triangle is split into four at its edge midpoints, so the
// surface itself does not move (unlike Loop subdivision). Per-wedge UVs are split the same way
// (a seam stays a seam), face labels are inherited, and per-vertex attributes and normals are
// averaged at the new vertices. Old vertices keep their indices; edge midpoints follow in the
// order the faces meet their edges. For benchmarks at a chosen size and for remeshed twins of a
// mesh (same surface, other triangulation) in tests.

#include "core/mesh/tri_mesh.h"

namespace tryon::geometry {

mesh::TriMesh SubdivideMidpoint(const mesh::TriMesh& mesh);

}  // namespace tryon::geometry
