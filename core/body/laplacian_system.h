#pragma once
// The ring-constrained Laplacian system of body adaptation (the paper's eq. 4), shared by the
// girth step (body_adaptation.h) and the contour refinement (contour_refinement.h):
//     min |L x - delta'|^2 + w^2 |C x - p'|^2 + sum_v a_v |x_v - l_v|^2
// L is the cotangent Laplacian of the REST mesh (rows normalised: L = I - D^-1 W, weights clamped
// positive), C the constraint rows (points on mesh edges, the girth rings' feature points), a the
// per-vertex anchor weights. The normal matrix L^T L + w^2 C^T C + diag(a) depends on the rest
// mesh only: it is factored once (SimplicialLDLT, AMD) and every request is three
// back-substitutions (one per coordinate) with its own delta', p' and l.

#include <memory>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>

#include "absl/status/statusor.h"
#include "core/body/measurements.h"
#include "core/mesh/tri_mesh.h"
#include "core/util/cancel_token.h"

namespace tryon::body {

class RingConstrainedLaplacian {
 public:
  using SparseMatrix = Eigen::SparseMatrix<double>;

  // INVALID_ARGUMENT for sizes that do not fit (anchor length, constraint vertices out of range,
  // a non-positive weight); INTERNAL when the normal matrix cannot be factored (e.g. no anchors
  // and no constraints on some component); CANCELLED / DEADLINE_EXCEEDED from `cancel`.
  static absl::StatusOr<std::shared_ptr<const RingConstrainedLaplacian>> Create(
      const mesh::Positions& rest, const mesh::Triangles& faces, std::vector<EdgePoint> constraints,
      Eigen::VectorXd anchor, double constraint_weight,
      const util::CancelToken& cancel = util::NeverCancelled());

  // The minimiser for the differential coordinates `delta` (V x 3), the constraint targets
  // (K x 3, one row per constraint) and the anchor positions (V x 3). INVALID_ARGUMENT for wrong
  // sizes, INTERNAL when the solve fails.
  absl::StatusOr<mesh::Positions> Solve(const Eigen::MatrixXd& delta,
                                        const Eigen::MatrixXd& constraint_positions,
                                        const mesh::Positions& anchor_positions) const;

  // L p: the differential coordinates of a body of the rest mesh's topology.
  Eigen::MatrixXd Delta(const mesh::Positions& positions) const { return laplacian_ * positions; }
  // C p: where the constraint points lie on a body.
  Eigen::MatrixXd ConstraintPoints(const mesh::Positions& positions) const;

  int num_vertices() const { return static_cast<int>(anchor_.size()); }
  int num_constraints() const { return static_cast<int>(constraints_.size()); }
  const std::vector<EdgePoint>& constraints() const { return constraints_; }
  const Eigen::VectorXd& anchor() const { return anchor_; }

 private:
  RingConstrainedLaplacian() = default;

  std::vector<EdgePoint> constraints_;
  Eigen::VectorXd anchor_;
  double w2_ = 1.0;
  SparseMatrix laplacian_;
  SparseMatrix laplacian_t_;
  SparseMatrix constraints_t_;  // V x K: C^T
  Eigen::SimplicialLDLT<SparseMatrix, Eigen::Lower, Eigen::AMDOrdering<int>> solver_;
};

}  // namespace tryon::body
