#include "core/correspondence/correspondence_transfer.h"

#include <string>
#include <utility>

#include "absl/strings/str_cat.h"

namespace tryon::correspondence {

absl::StatusOr<std::shared_ptr<const CorrespondenceTransfer>> CorrespondenceTransfer::Prepare(
    const mesh::TriMesh& target_reference, const mesh::Triangles& source_faces,
    int num_source_vertices, const TriangleCorrespondence& correspondence,
    const util::CancelToken& cancel) {
  const std::string what =
      absl::StrCat("correspondence transfer onto '", target_reference.name, "'");
  const int num_target_faces = target_reference.num_faces();
  const int num_source_faces = static_cast<int>(source_faces.rows());
  if (correspondence.pairs.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": the correspondence has no pairs"));
  }
  for (Eigen::Index f = 0; f < source_faces.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      if (source_faces(f, k) < 0 || source_faces(f, k) >= num_source_vertices) {
        return absl::InvalidArgumentError(
            absl::StrCat(what, ": source face ", f, " has vertex index ", source_faces(f, k),
                         " out of range [0, ", num_source_vertices, ")"));
      }
    }
  }
  std::vector<double> weights(num_target_faces, 0.0);
  for (size_t p = 0; p < correspondence.pairs.size(); ++p) {
    const TrianglePair& pair = correspondence.pairs[p];
    if (pair.source_face < 0 || pair.source_face >= num_source_faces || pair.target_face < 0 ||
        pair.target_face >= num_target_faces) {
      return absl::InvalidArgumentError(
          absl::StrCat(what, ": pair ", p, " (source face ", pair.source_face, ", target face ",
                       pair.target_face, ") is out of range (", num_source_faces, " source faces, ",
                       num_target_faces, " target faces)"));
    }
    weights[pair.target_face] += 1.0;
  }
  absl::StatusOr<std::shared_ptr<const transfer::DeformationTransfer>> dt =
      transfer::DeformationTransfer::Prepare(target_reference, weights, cancel);
  if (!dt.ok()) return dt.status();

  std::shared_ptr<CorrespondenceTransfer> out(new CorrespondenceTransfer());
  out->transfer_ = *std::move(dt);
  out->source_faces_ = source_faces;
  out->num_source_vertices_ = num_source_vertices;
  out->num_target_faces_ = num_target_faces;
  out->pair_offsets_.assign(num_target_faces + 1, 0);
  for (const TrianglePair& pair : correspondence.pairs) ++out->pair_offsets_[pair.target_face + 1];
  for (int t = 0; t < num_target_faces; ++t) out->pair_offsets_[t + 1] += out->pair_offsets_[t];
  out->pair_source_.resize(correspondence.pairs.size());
  std::vector<int> fill(out->pair_offsets_.begin(), out->pair_offsets_.end() - 1);
  for (const TrianglePair& pair : correspondence.pairs) {
    out->pair_source_[fill[pair.target_face]++] = pair.source_face;
  }
  out->target_faces_ = target_reference.faces;
  out->target_positions_ = target_reference.positions;
  return std::shared_ptr<const CorrespondenceTransfer>(std::move(out));
}

absl::StatusOr<mesh::Positions> CorrespondenceTransfer::Apply(
    const mesh::Positions& source_reference, const mesh::Positions& source_deformed,
    const util::CancelToken& cancel) const {
  if (source_reference.rows() != num_source_vertices_ ||
      source_deformed.rows() != num_source_vertices_) {
    return absl::InvalidArgumentError(
        absl::StrCat("correspondence transfer: the source has ", num_source_vertices_,
                     " vertices but ", source_reference.rows(), " reference and ",
                     source_deformed.rows(), " deformed positions were given"));
  }
  absl::StatusOr<transfer::DeformationGradients> source_gradients =
      transfer::ComputeDeformationGradients(source_reference, source_deformed, source_faces_);
  if (!source_gradients.ok()) return source_gradients.status();
  if (absl::Status s = cancel.Check(); !s.ok()) return s;

  // Per target face: the mean of its matched source gradients. Per target vertex: the motion of
  // its corresponding source points, the mean of d_s - r_s over the matched source triangles s of
  // its faces (r_s, d_s: s's reference and deformed centroids). Per component: the mean over its
  // vertices, i.e. the motion of the vertex centroid that Apply moves. This is the semantic
  // placement (a graded size bends at its own elbow, not at the source's), the rule the
  // same-topology path uses too. It is not the first-order extrapolation d_s + S_s (x - r_s) - x,
  // which is exact for an affine motion of two co-located meshes but, for a target placed or
  // sized differently, applies the source's hinge to the target: 22 mm off on the demo's sleeve.
  const int num_components = transfer_->num_components();
  const int num_target_vertices = transfer_->num_vertices();
  transfer::DeformationGradients target_gradients(num_target_faces_, Eigen::Matrix3d::Identity());
  std::vector<Eigen::Vector3d> vertex_motion(num_target_vertices, Eigen::Vector3d::Zero());
  std::vector<int> vertex_count(num_target_vertices, 0);
  auto centroid = [&](const mesh::Positions& p, int s) -> Eigen::Vector3d {
    return (p.row(source_faces_(s, 0)) + p.row(source_faces_(s, 1)) + p.row(source_faces_(s, 2)))
               .transpose() /
           3.0;
  };
  for (int t = 0; t < num_target_faces_; ++t) {
    const int begin = pair_offsets_[t], end = pair_offsets_[t + 1];
    if (begin == end) continue;
    Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
    for (int p = begin; p < end; ++p) {
      const int s = pair_source_[p];
      const Eigen::Matrix3d& gradient = (*source_gradients)[s];
      sum += gradient;
      const Eigen::Vector3d motion = centroid(source_deformed, s) - centroid(source_reference, s);
      for (int k = 0; k < 3; ++k) {
        const int v = target_faces_(t, k);
        vertex_motion[v] += motion;
        ++vertex_count[v];
      }
    }
    target_gradients[t] = sum / static_cast<double>(end - begin);
  }
  std::vector<Eigen::Vector3d> offsets(num_components, Eigen::Vector3d::Zero());
  std::vector<int> counts(num_components, 0);
  const std::vector<int>& vertex_component = transfer_->vertex_component();
  for (int v = 0; v < num_target_vertices; ++v) {
    if (vertex_count[v] == 0) continue;
    offsets[vertex_component[v]] += vertex_motion[v] / vertex_count[v];
    ++counts[vertex_component[v]];
  }
  for (int c = 0; c < num_components; ++c) {
    if (counts[c] > 0) offsets[c] /= static_cast<double>(counts[c]);
  }
  return transfer_->Apply(target_gradients, offsets, cancel);
}

size_t CorrespondenceTransfer::memory_bytes() const {
  return transfer_->memory_bytes() + static_cast<size_t>(source_faces_.size()) * sizeof(int32_t) +
         (pair_offsets_.size() + pair_source_.size()) * sizeof(int) +
         static_cast<size_t>(target_faces_.size()) * sizeof(int32_t) +
         static_cast<size_t>(target_positions_.size()) * sizeof(double) + sizeof(*this);
}

}  // namespace tryon::correspondence
