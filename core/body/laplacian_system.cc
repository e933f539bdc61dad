#include "core/body/laplacian_system.h"

#include <algorithm>
#include <map>
#include <utility>

#include "absl/strings/str_cat.h"

namespace tryon::body {

namespace {

using SparseMatrix = RingConstrainedLaplacian::SparseMatrix;
using Triplet = Eigen::Triplet<double>;

Eigen::Vector3d Row(const mesh::Positions& p, int v) { return p.row(v).transpose(); }

// Cotangent weights of the mesh, clamped positive, as the rows of L = I - D^-1 W.
SparseMatrix CotangentLaplacian(const mesh::Positions& p, const mesh::Triangles& faces) {
  const int n = static_cast<int>(p.rows());
  std::map<std::pair<int, int>, double> weight;
  for (int f = 0; f < faces.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int i = faces(f, k), j = faces(f, (k + 1) % 3), o = faces(f, (k + 2) % 3);
      const Eigen::Vector3d a = Row(p, i) - Row(p, o), b = Row(p, j) - Row(p, o);
      const double cross = a.cross(b).norm();
      const double cot = cross > 1e-12 ? a.dot(b) / cross : 0.0;
      weight[{std::min(i, j), std::max(i, j)}] += 0.5 * cot;
    }
  }
  std::vector<double> sum(n, 0.0);
  for (auto& [edge, w] : weight) {
    w = std::max(w, 1e-3);
    sum[edge.first] += w;
    sum[edge.second] += w;
  }
  std::vector<Triplet> triplets;
  triplets.reserve(n + 2 * weight.size());
  for (int i = 0; i < n; ++i) triplets.emplace_back(i, i, 1.0);
  for (const auto& [edge, w] : weight) {
    triplets.emplace_back(edge.first, edge.second, -w / sum[edge.first]);
    triplets.emplace_back(edge.second, edge.first, -w / sum[edge.second]);
  }
  SparseMatrix laplacian(n, n);
  laplacian.setFromTriplets(triplets.begin(), triplets.end());
  return laplacian;
}

}  // namespace

absl::StatusOr<std::shared_ptr<const RingConstrainedLaplacian>> RingConstrainedLaplacian::Create(
    const mesh::Positions& rest, const mesh::Triangles& faces, std::vector<EdgePoint> constraints,
    Eigen::VectorXd anchor, double constraint_weight, const util::CancelToken& cancel) {
  const int n = static_cast<int>(rest.rows());
  if (anchor.size() != n || !(constraint_weight > 0.0) || !rest.allFinite()) {
    return absl::InvalidArgumentError(
        absl::StrCat("Laplacian system: ", n, " finite vertices need as many anchor weights (got ",
                     anchor.size(), ") and a positive constraint weight"));
  }
  if (faces.size() > 0 && (faces.minCoeff() < 0 || faces.maxCoeff() >= n)) {
    return absl::InvalidArgumentError("Laplacian system: a face index is out of range");
  }
  for (const EdgePoint& e : constraints) {
    if (e.v0 < 0 || e.v0 >= n || e.v1 < 0 || e.v1 >= n) {
      return absl::InvalidArgumentError("Laplacian system: a constraint vertex is out of range");
    }
  }
  std::shared_ptr<RingConstrainedLaplacian> system(new RingConstrainedLaplacian());
  system->constraints_ = std::move(constraints);
  system->anchor_ = std::move(anchor);
  system->w2_ = constraint_weight * constraint_weight;
  system->laplacian_ = CotangentLaplacian(rest, faces);
  system->laplacian_t_ = system->laplacian_.transpose();
  {
    std::vector<Triplet> triplets;
    for (size_t i = 0; i < system->constraints_.size(); ++i) {
      const EdgePoint& e = system->constraints_[i];
      triplets.emplace_back(e.v0, static_cast<int>(i), 1.0 - e.lambda);
      triplets.emplace_back(e.v1, static_cast<int>(i), e.lambda);
    }
    system->constraints_t_.resize(n, static_cast<int>(system->constraints_.size()));
    system->constraints_t_.setFromTriplets(triplets.begin(), triplets.end());
  }
  SparseMatrix normal = system->laplacian_t_ * system->laplacian_;
  normal += system->w2_ *
            SparseMatrix(system->constraints_t_ * SparseMatrix(system->constraints_t_.transpose()));
  {
    std::vector<Triplet> diagonal;
    for (int v = 0; v < n; ++v) diagonal.emplace_back(v, v, system->anchor_(v));
    SparseMatrix anchors(n, n);
    anchors.setFromTriplets(diagonal.begin(), diagonal.end());
    normal += anchors;
  }
  if (absl::Status s = cancel.Check(); !s.ok()) return s;
  system->solver_.analyzePattern(normal);
  if (absl::Status s = cancel.Check(); !s.ok()) return s;
  system->solver_.factorize(normal);
  if (system->solver_.info() != Eigen::Success) {
    return absl::InternalError("Laplacian system: the normal matrix cannot be factored");
  }
  return std::shared_ptr<const RingConstrainedLaplacian>(std::move(system));
}

Eigen::MatrixXd RingConstrainedLaplacian::ConstraintPoints(const mesh::Positions& positions) const {
  Eigen::MatrixXd points(constraints_.size(), 3);
  for (size_t i = 0; i < constraints_.size(); ++i) {
    points.row(static_cast<int>(i)) = constraints_[i].Evaluate(positions).transpose();
  }
  return points;
}

absl::StatusOr<mesh::Positions> RingConstrainedLaplacian::Solve(
    const Eigen::MatrixXd& delta, const Eigen::MatrixXd& constraint_positions,
    const mesh::Positions& anchor_positions) const {
  const int n = num_vertices();
  if (delta.rows() != n || delta.cols() != 3 || anchor_positions.rows() != n ||
      constraint_positions.rows() != num_constraints() || constraint_positions.cols() != 3) {
    return absl::InvalidArgumentError(absl::StrCat("Laplacian system: the solve needs ", n,
                                                   " x 3 differential coordinates and anchors and ",
                                                   num_constraints(), " x 3 constraint targets"));
  }
  const Eigen::MatrixXd rhs = laplacian_t_ * delta + w2_ * (constraints_t_ * constraint_positions) +
                              anchor_.asDiagonal() * anchor_positions;
  const Eigen::MatrixXd solved = solver_.solve(rhs);
  if (solver_.info() != Eigen::Success || !solved.allFinite()) {
    return absl::InternalError("Laplacian system: the solve failed");
  }
  return mesh::Positions(solved);
}

}  // namespace tryon::body
