#include "core/pattern/laplacian_2d.h"

#include <algorithm>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include "absl/strings/str_cat.h"
#include "core/geometry/vertex_adjacency.h"

namespace tryon::pattern {

PointGraph LoopGraph(int num_points, const std::vector<std::vector<int>>& loops) {
  std::vector<std::vector<int>> lists(num_points);
  for (const auto& loop : loops) {
    const size_t n = loop.size();
    if (n < 2) continue;
    for (size_t i = 0; i < n; ++i) {
      const int v = loop[i];
      for (int u : {loop[(i + n - 1) % n], loop[(i + 1) % n]}) {
        if (u != v) lists[v].push_back(u);
      }
    }
  }
  PointGraph graph;
  graph.offsets.assign(1, 0);
  for (auto& list : lists) {
    std::sort(list.begin(), list.end());
    list.erase(std::unique(list.begin(), list.end()), list.end());
    graph.neighbors.insert(graph.neighbors.end(), list.begin(), list.end());
    graph.offsets.push_back(static_cast<int>(graph.neighbors.size()));
  }
  return graph;
}

PointGraph MeshGraph(int num_points, const mesh::Triangles& faces) {
  geometry::VertexAdjacency adjacency = geometry::BuildVertexAdjacency(num_points, faces);
  return PointGraph{std::move(adjacency.offsets), std::move(adjacency.neighbors)};
}

absl::StatusOr<Points2> DeformLaplacian2d(const Points2& rest, const PointGraph& graph,
                                          const std::vector<int>& constrained,
                                          const Points2& targets,
                                          const LaplacianDeformOptions& options) {
  const int n = static_cast<int>(rest.rows());
  if (static_cast<int>(graph.offsets.size()) != n + 1) {
    return absl::InvalidArgumentError(absl::StrCat(
        "Laplacian deformation: graph has ", graph.offsets.size() - 1, " rows for ", n, " points"));
  }
  if (static_cast<Eigen::Index>(constrained.size()) != targets.rows()) {
    return absl::InvalidArgumentError(absl::StrCat("Laplacian deformation: ", constrained.size(),
                                                   " constraints but ", targets.rows(),
                                                   " targets"));
  }
  using Sparse = Eigen::SparseMatrix<double>;
  for (int c : constrained) {
    if (c < 0 || c >= n) {
      return absl::InvalidArgumentError(
          absl::StrCat("Laplacian deformation: constrained point ", c, " out of range"));
    }
  }
  for (int j : graph.neighbors) {
    if (j < 0 || j >= n) {
      return absl::InvalidArgumentError(
          absl::StrCat("Laplacian deformation: neighbour ", j, " out of range"));
    }
  }
  if (options.hard_constraints) {
    Points2 out = rest;
    std::vector<int> free_index(n, 0);
    for (size_t k = 0; k < constrained.size(); ++k) {
      free_index[constrained[k]] = -1;
      out.row(constrained[k]) = targets.row(static_cast<Eigen::Index>(k));
    }
    int num_free = 0;
    for (int i = 0; i < n; ++i) {
      if (free_index[i] == 0) free_index[i] = num_free++;
    }
    if (num_free == 0) return out;
    // K v at rest gives the right-hand side; constrained neighbours move to the right.
    std::vector<Eigen::Triplet<double>> triplets;
    triplets.reserve(graph.neighbors.size() + num_free);
    Eigen::MatrixX2d rhs = Eigen::MatrixX2d::Zero(num_free, 2);
    for (int i = 0; i < n; ++i) {
      const int fi = free_index[i];
      if (fi < 0) continue;
      const int begin = graph.offsets[i], end = graph.offsets[i + 1];
      const double degree = end - begin;
      triplets.emplace_back(fi, fi, degree + options.rest_weight);
      rhs.row(fi) = (degree + options.rest_weight) * rest.row(i);
      for (int k = begin; k < end; ++k) {
        const int j = graph.neighbors[k];
        rhs.row(fi) -= rest.row(j);
        if (free_index[j] >= 0) {
          triplets.emplace_back(fi, free_index[j], -1.0);
        } else {
          rhs.row(fi) += out.row(j);
        }
      }
    }
    Sparse system(num_free, num_free);
    system.setFromTriplets(triplets.begin(), triplets.end());
    Eigen::SimplicialLDLT<Sparse> solver(system);
    if (solver.info() != Eigen::Success) {
      return absl::InternalError("Laplacian deformation: factorisation failed");
    }
    const Eigen::MatrixX2d solution = solver.solve(rhs);
    for (int i = 0; i < n; ++i) {
      if (free_index[i] >= 0) out.row(i) = solution.row(free_index[i]);
    }
    return out;
  }
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(graph.neighbors.size() + n);
  for (int i = 0; i < n; ++i) {
    const int begin = graph.offsets[i], end = graph.offsets[i + 1];
    triplets.emplace_back(i, i, 1.0);
    if (end == begin) continue;
    const double w = 1.0 / (end - begin);
    for (int k = begin; k < end; ++k) {
      const int j = graph.neighbors[k];
      if (j < 0 || j >= n) {
        return absl::InvalidArgumentError(
            absl::StrCat("Laplacian deformation: neighbour ", j, " out of range"));
      }
      triplets.emplace_back(i, j, -w);
    }
  }
  Sparse laplacian(n, n);
  laplacian.setFromTriplets(triplets.begin(), triplets.end());
  const Eigen::MatrixXd rest_dense = rest;
  const Eigen::MatrixXd delta = laplacian * rest_dense;
  Sparse system = Sparse(laplacian.transpose()) * laplacian;
  Eigen::MatrixXd rhs = laplacian.transpose() * delta + options.rest_weight * rest_dense;
  std::vector<Eigen::Triplet<double>> diagonal;
  diagonal.reserve(n + constrained.size());
  for (int i = 0; i < n; ++i) diagonal.emplace_back(i, i, options.rest_weight);
  for (size_t k = 0; k < constrained.size(); ++k) {
    const int c = constrained[k];
    if (c < 0 || c >= n) {
      return absl::InvalidArgumentError(
          absl::StrCat("Laplacian deformation: constrained point ", c, " out of range"));
    }
    diagonal.emplace_back(c, c, options.constraint_weight);
    rhs.row(c) += options.constraint_weight * targets.row(static_cast<Eigen::Index>(k));
  }
  Sparse extra(n, n);
  extra.setFromTriplets(diagonal.begin(), diagonal.end());
  system += extra;
  Eigen::SimplicialLDLT<Sparse> solver(system);
  if (solver.info() != Eigen::Success) {
    return absl::InternalError("Laplacian deformation: factorisation failed");
  }
  const Eigen::MatrixXd solution = solver.solve(rhs);
  if (solver.info() != Eigen::Success) {
    return absl::InternalError("Laplacian deformation: solve failed");
  }
  return Points2(solution);
}

}  // namespace tryon::pattern
