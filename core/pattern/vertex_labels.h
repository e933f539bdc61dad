#pragma once
// Per-vertex panel labels (one name a vertex, e.g. the Korosteleva 2021 `*_segmentation.txt`:
// front, back, lfsleeve, ..., or `stitch` on seams) and the per-face labels derived from them,
// which is what the pattern code groups faces by.

#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/mesh/tri_mesh.h"

namespace tryon::pattern {

// One label a non-empty line (surrounding blanks and a trailing '\r' are dropped). `name` names
// the source in errors. An empty line is INVALID_ARGUMENT (it would shift every later vertex).
absl::StatusOr<std::vector<std::string>> ParseVertexLabels(std::string_view text,
                                                           const std::string& name);
// Reads a labels file (NOT_FOUND when missing).
absl::StatusOr<std::vector<std::string>> ReadVertexLabels(const std::string& path);

struct FaceLabels {
  std::vector<int32_t> face_labels;      // per face, into label_names
  std::vector<std::string> label_names;  // in order of first appearance among the vertex labels
};

// Face f gets the most frequent label among its corners, `ignore` (the seam label) not counted;
// a tie goes to the corner that comes first. A face whose corners all carry `ignore` (a face
// lying on a seam) takes the most frequent label of its edge neighbours, repeatedly, so seam
// strips inherit the panel they border; only a component with no other label keeps `ignore`.
// INVALID_ARGUMENT when the label count differs from the vertex count or a face index is out of
// range.
absl::StatusOr<FaceLabels> FaceLabelsFromVertexLabels(int num_vertices,
                                                      const mesh::Triangles& faces,
                                                      const std::vector<std::string>& labels,
                                                      const std::string& ignore = "stitch");

// Sets mesh->face_labels / label_names from per-vertex labels (as above).
absl::Status ApplyVertexLabels(const std::vector<std::string>& labels, mesh::TriMesh* mesh,
                               const std::string& ignore = "stitch");

}  // namespace tryon::pattern
