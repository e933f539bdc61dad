#include "core/fitting/patch_layout.h"

#include <algorithm>

#include <Eigen/OrderingMethods>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include "absl/strings/str_cat.h"
#include "core/geometry/local_rotations.h"

namespace tryon::fitting {
namespace {

using SparseMatrix = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;
using Solver = Eigen::SimplicialLDLT<SparseMatrix, Eigen::Lower, Eigen::AMDOrdering<int>>;

// Per flagged vertex its index among the unknowns, or -1: sound, or flagged in a flagged patch
// that touches no sound vertex (nothing to rebuild it from; it is left as it is).
std::vector<int> Unknowns(const geometry::VertexAdjacency& adjacency,
                          const std::vector<uint8_t>& flagged, int* count) {
  const int n = adjacency.num_vertices();
  std::vector<uint8_t> unknown(n, 0);
  for (const std::vector<int>& group : geometry::FlaggedGroups(adjacency, flagged)) {
    // Anchored: some vertex of the group has a sound neighbour.
    const bool anchored = std::any_of(group.begin(), group.end(), [&](int v) {
      for (int i = adjacency.offsets[v]; i < adjacency.offsets[v + 1]; ++i) {
        if (!flagged[adjacency.neighbors[i]]) return true;
      }
      return false;
    });
    if (!anchored) continue;
    for (int v : group) unknown[v] = 1;
  }
  std::vector<int> index(n, -1);
  *count = 0;
  for (int v = 0; v < n; ++v) {
    if (unknown[v]) index[v] = (*count)++;
  }
  return index;
}

}  // namespace

absl::Status LayOutFromBorder(const mesh::TriMesh& rest, const geometry::VertexAdjacency& adjacency,
                              const std::vector<uint8_t>& flagged, mesh::Positions& positions) {
  int m = 0;
  const std::vector<int> index = Unknowns(adjacency, flagged, &m);
  if (m == 0) return absl::OkStatus();
  const int n = rest.num_vertices();
  // Rotations are measured on the sound border only: the unknowns' are interpolated.
  std::vector<uint8_t> border(n, 0);
  for (int v = 0; v < n; ++v) {
    if (index[v] < 0) continue;
    for (int k = adjacency.offsets[v]; k < adjacency.offsets[v + 1]; ++k) {
      if (index[adjacency.neighbors[k]] < 0) border[adjacency.neighbors[k]] = 1;
    }
  }
  std::vector<Eigen::Matrix3d> rotation =
      geometry::LocalRotations(adjacency, rest.faces, rest.positions, positions, &border);
  // The reduced uniform Laplacian over the unknowns; sound neighbours go to the right-hand sides.
  std::vector<Eigen::Triplet<double, int>> triplets;
  Eigen::Matrix<double, Eigen::Dynamic, 9> rotation_rhs = Eigen::MatrixXd::Zero(m, 9);
  for (int v = 0; v < n; ++v) {
    const int i = index[v];
    if (i < 0) continue;
    triplets.emplace_back(i, i, adjacency.degree(v));
    for (int k = adjacency.offsets[v]; k < adjacency.offsets[v + 1]; ++k) {
      const int w = adjacency.neighbors[k];
      // A neighbour that is no unknown is sound: a flagged one would be in the same patch.
      if (index[w] >= 0) {
        triplets.emplace_back(i, index[w], -1.0);
      } else {
        rotation_rhs.row(i) += Eigen::Map<const Eigen::Matrix<double, 1, 9>>(rotation[w].data());
      }
    }
  }
  SparseMatrix laplacian(m, m);
  laplacian.setFromTriplets(triplets.begin(), triplets.end());
  Solver solver(laplacian);
  if (solver.info() != Eigen::Success) {
    return absl::InternalError(
        absl::StrCat("mesh '", rest.name, "': the patch layout system could not be factored"));
  }
  const Eigen::MatrixXd blended = solver.solve(Eigen::MatrixXd(rotation_rhs));
  for (int v = 0; v < n; ++v) {
    const int i = index[v];
    if (i < 0) continue;
    Eigen::Matrix3d r;
    Eigen::Map<Eigen::Matrix<double, 1, 9>>(r.data()) = blended.row(i);
    rotation[v] = geometry::NearestRotation(r);
  }
  Eigen::MatrixXd position_rhs = Eigen::MatrixXd::Zero(m, 3);
  for (int v = 0; v < n; ++v) {
    const int i = index[v];
    if (i < 0) continue;
    for (int k = adjacency.offsets[v]; k < adjacency.offsets[v + 1]; ++k) {
      const int w = adjacency.neighbors[k];
      const Eigen::Vector3d edge = (rest.positions.row(v) - rest.positions.row(w)).transpose();
      position_rhs.row(i) += (0.5 * (rotation[v] + rotation[w]) * edge).transpose();
      if (index[w] < 0) position_rhs.row(i) += positions.row(w);
    }
  }
  const Eigen::MatrixXd solved = solver.solve(position_rhs);
  for (int v = 0; v < n; ++v) {
    if (index[v] >= 0) positions.row(v) = solved.row(index[v]);
  }
  return absl::OkStatus();
}

}  // namespace tryon::fitting
