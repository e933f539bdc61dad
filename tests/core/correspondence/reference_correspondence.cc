#include "tests/core/correspondence/reference_correspondence.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include <Eigen/Dense>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include "tests/independent_measures.h"

namespace tryon::testing {
namespace {

using Sparse = Eigen::SparseMatrix<double>;
using Rhs = Eigen::Matrix<double, Eigen::Dynamic, 3>;

// The frame [v2 - v1, v3 - v1, v4 - v1] with v4 - v1 = n / sqrt(|n|) (the paper's fourth vertex).
Eigen::Matrix3d Frame(const Eigen::Vector3d& v1, const Eigen::Vector3d& v2,
                      const Eigen::Vector3d& v3) {
  const Eigen::Vector3d n = (v2 - v1).cross(v3 - v1);
  Eigen::Matrix3d frame;
  frame << v2 - v1, v3 - v1, n / std::sqrt(n.norm());
  return frame;
}

// Rows of A and b, appended one at a time: a row is a linear form in the four corners (three
// vertices and the fourth vertex) of one or two triangles.
class RowBuilder {
 public:
  RowBuilder(const std::vector<int>& unknown_of_vertex, const mesh::Positions& fixed_positions,
             int num_free)
      : unknown_of_vertex_(unknown_of_vertex), fixed_(fixed_positions), num_free_(num_free) {}

  // coefficient * (corner k of face f), k = 3 the fourth vertex.
  void Add(const mesh::Triangles& faces, int f, int k, double coefficient) {
    if (k == 3) {
      terms_[num_free_ + f] += coefficient;
      return;
    }
    const int v = faces(f, k);
    const int u = unknown_of_vertex_[v];
    if (u >= 0) {
      terms_[u] += coefficient;
    } else {
      rhs_ -= coefficient * fixed_.row(v);  // a marker: known, to the right-hand side
    }
  }
  void Finish(const Eigen::RowVector3d& target, double sqrt_weight) {
    for (const auto& [u, c] : terms_) triplets_.emplace_back(rows_, u, sqrt_weight * c);
    rhs_rows_.push_back(sqrt_weight * (target + rhs_));
    ++rows_;
    terms_.clear();
    rhs_.setZero();
  }
  Sparse Matrix(int cols) const {
    Sparse a(rows_, cols);
    a.setFromTriplets(triplets_.begin(), triplets_.end());
    return a;
  }
  Rhs Right() const {
    Rhs b(rows_, 3);
    for (int r = 0; r < rows_; ++r) b.row(r) = rhs_rows_[r];
    return b;
  }

 private:
  const std::vector<int>& unknown_of_vertex_;
  const mesh::Positions& fixed_;
  int num_free_;
  int rows_ = 0;
  std::map<int, double> terms_;
  Eigen::RowVector3d rhs_ = Eigen::RowVector3d::Zero();
  std::vector<Eigen::Triplet<double>> triplets_;
  std::vector<Eigen::RowVector3d> rhs_rows_;
};

}  // namespace

mesh::Positions ReferenceCorrespondence(const mesh::TriMesh& source, const mesh::TriMesh& target,
                                        const std::vector<std::pair<int, int>>& markers,
                                        const ReferenceCorrespondenceOptions& options) {
  const mesh::Triangles& faces = source.faces;
  const int nv = source.num_vertices(), nf = source.num_faces();
  mesh::Positions current = source.positions;
  std::vector<int> unknown(nv, 0);
  for (const auto& [s, t] : markers) {
    unknown[s] = -1;
    current.row(s) = target.positions.row(t);
  }
  int num_free = 0;
  for (int v = 0; v < nv; ++v) {
    if (unknown[v] == 0) unknown[v] = num_free++;
  }
  const int n = num_free + nf;

  // T_f(:, j) = sum over corners k of x_k C_f(k, j), C_f = E * Frame(reference)^-1 with E the
  // corners-to-edges map (-1 -1 -1 / 1 0 0 / 0 1 0 / 0 0 1).
  std::vector<Eigen::Matrix<double, 4, 3>> c(nf);
  Eigen::Matrix<double, 4, 3> e;
  e << -1, -1, -1, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  double edge_sum = 0;
  for (int f = 0; f < nf; ++f) {
    const Eigen::Vector3d a = source.positions.row(faces(f, 0)).transpose(),
                          b = source.positions.row(faces(f, 1)).transpose(),
                          d = source.positions.row(faces(f, 2)).transpose();
    c[f] = e * Frame(a, b, d).inverse();
    edge_sum += (b - a).norm() + (d - b).norm() + (a - d).norm();
  }
  const double length = edge_sum / (3.0 * nf);

  RowBuilder rows(unknown, current, num_free);
  const double si = std::sqrt(options.identity_weight), ss = std::sqrt(options.smoothness_weight);
  for (int f = 0; f < nf; ++f) {
    for (int j = 0; j < 3; ++j) {
      for (int k = 0; k < 4; ++k) rows.Add(faces, f, k, c[f](k, j));
      rows.Finish(Eigen::RowVector3d::Unit(j), si);  // T_f(:, j) = I(:, j)
    }
  }
  // Triangles sharing an edge.
  std::map<std::pair<int, int>, std::vector<int>> edge_faces;
  for (int f = 0; f < nf; ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = faces(f, k), b = faces(f, (k + 1) % 3);
      edge_faces[{std::min(a, b), std::max(a, b)}].push_back(f);
    }
  }
  for (const auto& [edge, around] : edge_faces) {
    for (size_t p = 0; p < around.size(); ++p) {
      for (size_t q = p + 1; q < around.size(); ++q) {
        for (int j = 0; j < 3; ++j) {
          for (int k = 0; k < 4; ++k) {
            rows.Add(faces, around[p], k, c[around[p]](k, j));
            rows.Add(faces, around[q], k, -c[around[q]](k, j));
          }
          rows.Finish(Eigen::RowVector3d::Zero(), ss);  // T_i - T_j = 0
        }
      }
    }
  }
  const Sparse a = rows.Matrix(n);
  const Sparse base = a.transpose() * a;
  const Rhs base_rhs = a.transpose() * rows.Right();

  const SurfaceProbe probe(target.positions, target.faces);
  auto solve = [&](double wc, const std::vector<int>& valid, const mesh::Positions& closest) {
    Sparse m = base;
    Rhs r = base_rhs;
    const double w = wc / (length * length);
    for (int v = 0; v < nv; ++v) {
      if (unknown[v] < 0 || !valid[v]) continue;
      m.coeffRef(unknown[v], unknown[v]) += w;
      r.row(unknown[v]) += w * closest.row(v);
    }
    Eigen::SimplicialLDLT<Sparse> ldlt(m);
    const Rhs x = ldlt.solve(r);
    for (int v = 0; v < nv; ++v) {
      if (unknown[v] >= 0) current.row(v) = x.row(unknown[v]);
    }
  };
  std::vector<int> valid(nv, 0);
  mesh::Positions closest = mesh::Positions::Zero(nv, 3);
  solve(0.0, valid, closest);  // markers only
  for (int step = 0; step < options.closest_weight_steps; ++step) {
    const double t =
        options.closest_weight_steps > 1 ? double(step) / (options.closest_weight_steps - 1) : 1.0;
    const double wc = options.closest_weight_start *
                      std::pow(options.closest_weight_end / options.closest_weight_start, t);
    for (int it = 0; it < options.iterations_per_step; ++it) {
      mesh::Positions normals = mesh::Positions::Zero(nv, 3);
      for (int f = 0; f < nf; ++f) {
        const Eigen::RowVector3d p0 = current.row(faces(f, 0));
        const Eigen::RowVector3d nrm =
            (Eigen::RowVector3d(current.row(faces(f, 1))) - p0)
                .cross(Eigen::RowVector3d(current.row(faces(f, 2))) - p0);
        for (int k = 0; k < 3; ++k) normals.row(faces(f, k)) += nrm;
      }
      for (int v = 0; v < nv; ++v) {
        valid[v] = 0;
        if (unknown[v] < 0 || !(normals.row(v).norm() > 0)) continue;
        const SurfaceProbe::Nearest hit =
            probe.NearestFacing(current.row(v).transpose(), normals.row(v).normalized().transpose(),
                                0.0, std::numeric_limits<double>::infinity());
        if (hit.face < 0) continue;
        valid[v] = 1;
        closest.row(v) = hit.point.transpose();
      }
      solve(wc, valid, closest);
    }
  }
  return current;
}

}  // namespace tryon::testing
