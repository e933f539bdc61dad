#pragma once
// A body's BVH that knows the body parts: each face's group is the mask of the parts its three
// corners belong to (bit p for BodyPart p), so that a closest-point search restricted to one
// part (the matching's snaps, the registration's closest points: "a face with a corner in the
// part") is filtered inside the tree (TriangleIndex::FaceFilter::group_set), skipping whole
// subtrees of other parts, instead of testing a predicate face by face.

#include <memory>

#include "absl/status/statusor.h"
#include "core/fitting/body_segmentation.h"
#include "core/geometry/triangle_index.h"
#include "core/mesh/tri_mesh.h"

namespace tryon::fitting {

class BodyPartIndex {
 public:
  // INVALID_ARGUMENT naming the body when the segmentation has another vertex count or a part
  // value out of range, or a face indexes no vertex.
  static absl::StatusOr<std::unique_ptr<const BodyPartIndex>> Build(
      const mesh::TriMesh& body, const BodySegmentation& segmentation);

  // The plain BVH too: Closest, SignedDistance and unfiltered searches ignore the groups.
  const geometry::TriangleIndex& surface() const { return surface_; }

  // A filter admitting the faces with at least one corner in `part` (no normal condition; set
  // `facing` and `min_cosine` on the result for one).
  static geometry::TriangleIndex::FaceFilter WithACornerIn(BodyPart part);

 private:
  BodyPartIndex(const mesh::TriMesh& body, std::vector<int> face_masks)
      : surface_(body.positions, body.faces, face_masks) {}
  geometry::TriangleIndex surface_;
};

// `given` when the caller has one, else a fresh index kept in `own` (as geometry::IndexOrBuild).
absl::StatusOr<const BodyPartIndex*> PartIndexOrBuild(const BodyPartIndex* given,
                                                      const mesh::TriMesh& body,
                                                      const BodySegmentation& segmentation,
                                                      std::unique_ptr<const BodyPartIndex>& own);

}  // namespace tryon::fitting
