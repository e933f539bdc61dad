#pragma once
// Per-face and per-vertex derived quantities that the correspondence, pattern and fitting code
// all need: face centroids, unit face normals and area-weighted unit vertex normals.

#include <cstdint>
#include <vector>

#include "core/mesh/tri_mesh.h"

namespace tryon::geometry {

// One row per face: the mean of its corners.
mesh::Positions FaceCentroids(const mesh::Positions& positions, const mesh::Triangles& faces);

// One row per face: the unit normal, counter-clockwise; zero for a degenerate face.
mesh::Positions FaceNormals(const mesh::Positions& positions, const mesh::Triangles& faces);

// Face f's normal scaled by twice its area: (b - a) x (c - a) for corners a, b, c. Indices are
// the caller's to check.
Eigen::Vector3d FaceAreaVector(const mesh::Positions& positions, const mesh::Triangles& faces,
                               int f);

// One row per vertex: the area-weighted mean of its faces' normals, unit length; zero for a
// vertex no face uses (or whose faces cancel). Faces with an index out of range are skipped.
// `only` (one flag per vertex, or nullptr): the flagged vertices' normals alone, zero elsewhere,
// the same values as without it (a patch border's need not cost the whole mesh's).
mesh::Positions VertexNormals(const mesh::Positions& positions, const mesh::Triangles& faces,
                              const std::vector<uint8_t>* only = nullptr);

}  // namespace tryon::geometry
