#pragma once
// Sumner & Popovic 2004, section 5, second step: the many-to-many triangle correspondence between
// the deformed source (the non-rigid ICP result, lying on the target) and the target. Two
// triangles are compatible when their centroids are within `max_centroid_distance` and their
// normals make an angle below `max_normal_angle_degrees`. Every source triangle is paired with
// its compatible target triangles and every target triangle with its compatible source
// triangles; the union of both directions, without repeats, is the correspondence.
//
// Which compatible triangles: by default only the nearest (by centroid) in each direction, which
// gives about F_source + F_target pairs and keeps each target triangle's gradient sharp; with
// `all_within_distance` every compatible triangle within the distance (a blurred average).

#include <vector>

#include "absl/status/statusor.h"
#include "core/mesh/tri_mesh.h"
#include "core/util/cancel_token.h"

namespace tryon::correspondence {

struct TriangleCorrespondenceOptions {
  // In the meshes' units; 0 = automatic: 2 x the larger of the two meshes' mean edge lengths.
  double max_centroid_distance = 0.0;
  double max_normal_angle_degrees = 90.0;
  bool all_within_distance = false;
  // Optional semantic groups (sewing-pattern panels), one per face of each mesh: two faces whose
  // groups are both >= 0 and differ are not compatible. Empty = no groups.
  std::vector<int> source_face_groups;
  std::vector<int> target_face_groups;
};

struct TrianglePair {
  int source_face = -1;
  int target_face = -1;
  friend bool operator==(const TrianglePair&, const TrianglePair&) = default;
};

struct TriangleCorrespondence {
  std::vector<TrianglePair> pairs;  // sorted by (target_face, source_face), unique
  int num_source_faces = 0;
  int num_target_faces = 0;
  int unmatched_source_faces = 0;      // source triangles in no pair
  int unmatched_target_faces = 0;      // target triangles in no pair
  double max_centroid_distance = 0.0;  // the distance used (after the automatic choice)
};

// `deformed_source`: the source's faces with its deformed positions (NonRigidIcpResult::deformed).
// INVALID_ARGUMENT for an empty mesh, indices out of range, non-finite coordinates or bad options.
absl::StatusOr<TriangleCorrespondence> BuildTriangleCorrespondence(
    const mesh::TriMesh& deformed_source, const mesh::TriMesh& target,
    const TriangleCorrespondenceOptions& options = {},
    const util::CancelToken& cancel = util::NeverCancelled());

}  // namespace tryon::correspondence
