#pragma once
// Per-face and per-vertex derived quantities that the correspondence, pattern and fitting code
// all need: face centroids, unit face normals and area-weighted unit vertex normals.

#include "core/mesh/tri_mesh.h"

namespace tryon::geometry {

// One row per face: the mean of its corners.
mesh::Positions FaceCentroids(const mesh::Positions& positions, const mesh::Triangles& faces);

// One row per face: the unit normal, counter-clockwise; zero for a degenerate face.
mesh::Positions FaceNormals(const mesh::Positions& positions, const mesh::Triangles& faces);

// One row per vertex: the area-weighted mean of its faces' normals, unit length; zero for a
// vertex no face uses (or whose faces cancel). Faces with an index out of range are skipped.
mesh::Positions VertexNormals(const mesh::Positions& positions, const mesh::Triangles& faces);

}  // namespace tryon::geometry
