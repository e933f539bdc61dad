#pragma once
// Sumner & Popovic 2004 deformation transfer, the solve phase.
//
// Each triangle gets a fourth vertex v4 = v1 + n / sqrt(|n|) (n = (v2-v1) x (v3-v1)); its frame
// V = [v2-v1, v3-v1, v4-v1]. The source's deformation gradients S_j = V'_j V_j^-1 are imposed on
// the target by min sum_j w_j || X_j Vt_j^-1 - S_j ||_F^2 over the target's vertex and
// fourth-vertex positions X: one sparse normal system (V+F unknowns, the same matrix for x, y and
// z). The matrix depends on the target's reference only, so it is factored once (Prepare) and every
// pose is a back-substitution (Apply). Gradients are translation-invariant, so each connected
// component is pinned at one vertex for the solve and then translated to the offset the caller asks
// for.
//
// Implementation notes. The per-face equations are the same for x, y and z, so A (3F x unknowns)
// is kept implicitly as one 4 x 3 block per face and A^T W A is assembled from per-face blocks
// (lower triangle only) and factored by util::SparseCholesky (Eigen's LDLT, AMD or METIS). By
// default each fourth vertex is eliminated in closed form first (it only touches its own face):
// the same minimiser with V instead of V + F unknowns, a smaller factor and a faster solve. Apply
// solves the three right-hand sides together, reading the factor once per substitution. The
// symbolic and numeric factorisations themselves cannot be interrupted (about 0.3 s at 100k
// triangles, 2 s at 400k on this project's machines); the CancelToken is polled around them.
//
// What is reproduced exactly: the identity (target == source reference gives the deformed source)
// and any similarity map on any target. A general affine map A is reproduced only where the
// target's triangles lie in the planes of the source's: the fourth vertex follows the deformed
// normal, which an anisotropic A does not send to A n, so S_j equals A only in the source
// triangle's plane.

#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "core/mesh/tri_mesh.h"
#include "core/util/cancel_token.h"

namespace tryon::transfer {

using DeformationGradients = std::vector<Eigen::Matrix3d>;  // one per triangle

// Sumner's frame [v2-v1, v3-v1, v4-v1] with v4-v1 = n / sqrt(|n|), n = (v2-v1) x (v3-v1); for a
// collapsed triangle (n = 0) the third column is zero. Shared by the transfer and the
// correspondence phase (core/correspondence/nonrigid_icp.h).
Eigen::Matrix3d SumnerFrame(const Eigen::Vector3d& p1, const Eigen::Vector3d& p2,
                            const Eigen::Vector3d& p3);

// S_j = V'_j V_j^-1 for every triangle of `faces` (shared by reference and deformed).
// INVALID_ARGUMENT if a reference triangle is degenerate.
absl::StatusOr<DeformationGradients> ComputeDeformationGradients(const mesh::Positions& reference,
                                                                 const mesh::Positions& deformed,
                                                                 const mesh::Triangles& faces);

struct DeformationTransferOptions {
  // Each fourth vertex appears in its own triangle's three equations only, so it can be eliminated
  // from the normal system exactly (a Schur complement on a diagonal block, no fill): V unknowns
  // instead of V + F, the same minimiser. false keeps Sumner's V + F unknowns (for comparison).
  bool eliminate_fourth_vertices = true;
};

class DeformationTransfer {
 public:
  // Factors the normal system of `target_reference`. `face_weights` (one per face, >= 0; empty =
  // all 1) scale each triangle's term, as a many-to-many correspondence needs. A zero weight is
  // raised to 1e-8 of the mean weight so that the system stays positive definite; such a face
  // then simply follows its neighbours. INVALID_ARGUMENT (naming the mesh and the face) for
  // out-of-range indices, non-finite coordinates, degenerate triangles or bad weights; CANCELLED /
  // DEADLINE_EXCEEDED from `cancel`, which is polled during assembly and between the symbolic
  // and numeric factorisation.
  static absl::StatusOr<std::shared_ptr<const DeformationTransfer>> Prepare(
      const mesh::TriMesh& target_reference, const std::vector<double>& face_weights = {},
      const util::CancelToken& cancel = util::NeverCancelled());
  static absl::StatusOr<std::shared_ptr<const DeformationTransfer>> Prepare(
      const mesh::TriMesh& target_reference, const std::vector<double>& face_weights,
      const DeformationTransferOptions& options,
      const util::CancelToken& cancel = util::NeverCancelled());

  // Solves for the deformed target given one target gradient per face. Each connected component
  // c is translated so its centroid is the reference centroid plus component_offsets[c] (empty =
  // no offset). Returns V x 3 positions in the target's vertex order.
  absl::StatusOr<mesh::Positions> Apply(
      const DeformationGradients& target_gradients,
      const std::vector<Eigen::Vector3d>& component_offsets = {},
      const util::CancelToken& cancel = util::NeverCancelled()) const;

  // Same-topology convenience: gradients from (source_reference -> source_deformed), component
  // offsets from the source's centroid motion, so target == source_reference gives source_deformed.
  absl::StatusOr<mesh::Positions> ApplySameTopology(
      const mesh::Positions& source_reference, const mesh::Positions& source_deformed,
      const util::CancelToken& cancel = util::NeverCancelled()) const;

  int num_vertices() const;
  int num_faces() const;
  int num_components() const;
  // Per-vertex component id (0..num_components-1), as Apply uses it.
  const std::vector<int>& vertex_component() const;
  // Approximate heap bytes held (the factor dominates), for the cache's byte bound.
  size_t memory_bytes() const;
  // Size of the factored system (free vertices, plus the fourth vertices unless eliminated) and
  // the nonzeros of its L factor, for statistics.
  int num_unknowns() const;
  int64_t factor_nonzeros() const;

  ~DeformationTransfer();
  struct Impl;

 private:
  explicit DeformationTransfer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace tryon::transfer
