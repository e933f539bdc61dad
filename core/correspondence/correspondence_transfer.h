#pragma once
// Deformation transfer through a many-to-many triangle correspondence (Sumner & Popovic 2004,
// section 4 with the correspondence of section 5), between meshes of different topology.
//
// For a target triangle t matched to source triangles s_1..s_n the least-squares terms
//   sum_k ||X_t - S_{s_k}||_F^2 = n ||X_t - mean_k S_{s_k}||_F^2 + const
// so the transfer is transfer::DeformationTransfer with face weight n (the match count) and the
// per-target-face mean of the matched source gradients. Unmatched target triangles get weight 0
// (DeformationTransfer raises it to a tiny floor): they follow their neighbours. The weights depend
// on the correspondence only, so the factor is built once (Prepare) and every pose is one Apply.
// Translation (DeformationTransfer solves the shape up to one translation per component): each
// target vertex is given the motion of its corresponding source points, the mean of d_s - r_s
// over the matched source triangles s of its faces (r_s, d_s: their reference and deformed
// centroids), and each component is moved by the mean over its vertices: semantic placement, as
// the same-topology path (a graded size bends at its own elbow). So the result does not drift; a
// component with no matched triangle keeps its reference centroid.

#include <cstddef>
#include <memory>
#include <vector>

#include "absl/status/statusor.h"
#include "core/correspondence/triangle_correspondence.h"
#include "core/mesh/tri_mesh.h"
#include "core/transfer/deformation_transfer.h"
#include "core/util/cancel_token.h"

namespace tryon::correspondence {

class CorrespondenceTransfer {
 public:
  // `source_faces` / `num_source_vertices`: the source's topology (the one the correspondence was
  // built on). INVALID_ARGUMENT when a pair's face index is out of range of either mesh, the
  // correspondence is empty, or DeformationTransfer::Prepare rejects the target.
  static absl::StatusOr<std::shared_ptr<const CorrespondenceTransfer>> Prepare(
      const mesh::TriMesh& target_reference, const mesh::Triangles& source_faces,
      int num_source_vertices, const TriangleCorrespondence& correspondence,
      const util::CancelToken& cancel = util::NeverCancelled());

  // The deformed target (target vertex order) for the source deformation
  // source_reference -> source_deformed (both in the source's vertex order).
  absl::StatusOr<mesh::Positions> Apply(
      const mesh::Positions& source_reference, const mesh::Positions& source_deformed,
      const util::CancelToken& cancel = util::NeverCancelled()) const;

  const transfer::DeformationTransfer& deformation_transfer() const { return *transfer_; }
  int num_pairs() const { return static_cast<int>(pair_source_.size()); }
  // Approximate heap bytes held (the factor dominates), for a cache's byte bound.
  size_t memory_bytes() const;

 private:
  CorrespondenceTransfer() = default;

  std::shared_ptr<const transfer::DeformationTransfer> transfer_;
  mesh::Triangles source_faces_;
  int num_source_vertices_ = 0;
  int num_target_faces_ = 0;
  // Source faces of target face t: pair_source_[pair_offsets_[t] .. pair_offsets_[t + 1]).
  std::vector<int> pair_offsets_;
  std::vector<int> pair_source_;
  mesh::Triangles target_faces_;
  mesh::Positions target_positions_;
};

}  // namespace tryon::correspondence
