#pragma once
// Local rotations of a deformed mesh: per vertex, the rotation that best carries its one-ring
// (and its normal) from one set of positions to another, the polar part of the ring's covariance
// as in as-rigid-as-possible modelling (Sorkine and Alexa 2007, uniform weights). A frame field
// that varies smoothly over the surface, unlike per-triangle frames, which turn with every
// in-plane shear of a triangle.

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "core/geometry/vertex_adjacency.h"
#include "core/mesh/tri_mesh.h"

namespace tryon::geometry {

// The rotation closest to m in the Frobenius norm (polar decomposition), never a reflection.
Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& m);

// One rotation per vertex of `from` (identity for a vertex no face uses). The normals, weighted
// like an edge of the ring, fix the turn about the tangent plane that a flat ring leaves open.
// `from` and `to` have the same rows; faces index them.
std::vector<Eigen::Matrix3d> LocalRotations(const mesh::Triangles& faces,
                                            const mesh::Positions& from, const mesh::Positions& to);
// The same with the adjacency of `faces` built by the caller (iterative solvers call this often).
// `only` (one flag per vertex): the rotations of the flagged vertices alone, identity elsewhere
// (a local repair needs a patch border's, not the whole mesh's).
std::vector<Eigen::Matrix3d> LocalRotations(const VertexAdjacency& adjacency,
                                            const mesh::Triangles& faces,
                                            const mesh::Positions& from, const mesh::Positions& to,
                                            const std::vector<uint8_t>* only = nullptr);

}  // namespace tryon::geometry
