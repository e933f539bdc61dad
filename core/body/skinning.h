#pragma once
// Linear blend skinning (LBS) on a Skeleton.
//
// Conventions:
// - A Pose gives each bone a rotation relative to its parent, as a quaternion whose axes are the
//   rest-pose world axes (the body's frame: mm, Y up) carried along by the parent: identity = rest.
//   The rotation turns the bone (and everything below it) about the bone's REST head. The root(s)
//   are then moved by `root_translation`.
// - ComputeBoneTransforms composes these down the hierarchy into one global rigid transform per
//   bone, mapping rest-pose points to posed points:
//     G[root] = Translation(root_translation) * T(head) * R[root] * T(-head)
//     G[b]    = G[parent(b)] * T(head_b) * R[b] * T(-head_b)
//   so the linear part of G[b] is the product of the rotations from the root down to b, and the
//   posed head of b is G[b] * head_b (= G[parent] * head_b: a bone turns about its own head).
// - SkinPositions: p' = sum_k w_k G[bone_k] p, the weights of each vertex summing to 1.
// To express a rotation about a bone's own axes (bend an elbow about its hinge) conjugate it with
// BoneRestFrame (skeleton.h) and the parent's posed rotation; PoseFromBvhFrame (bvh.h) does the
// equivalent for motion capture.

#include <cstdint>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/body/skeleton.h"
#include "core/mesh/tri_mesh.h"

namespace tryon::body {

// Sparse skin weights: up to K influences per vertex, stored densely as V x K.
// Row v lists the bones of vertex v by decreasing weight, padded with bone -1 and weight 0.
struct SkinWeights {
  Eigen::Matrix<int32_t, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> bones;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> weights;

  int num_vertices() const { return static_cast<int>(bones.rows()); }
  int max_influences() const { return static_cast<int>(bones.cols()); }
};

// One vertex's influences: (bone index, weight).
using VertexInfluences = std::vector<std::pair<int, double>>;

// Builds SkinWeights from per-vertex influence lists: influences of the same bone are added,
// zero weights dropped, the rest sorted by decreasing weight (ties by bone index); with `normalize`
// each vertex's weights are divided by their sum. K = the largest count. INVALID_ARGUMENT for a
// bone index outside [0, num_bones), a negative or non-finite weight, or a vertex left without
// any positive weight (the message names the first such vertex and how many there are).
absl::StatusOr<SkinWeights> MakeSkinWeights(const std::vector<VertexInfluences>& per_vertex,
                                            int num_bones, bool normalize = true);

// Checks a SkinWeights against a mesh and skeleton: sizes, bone indices in range (or -1 with
// weight 0 as padding), finite non-negative weights, each vertex with a positive weight and a sum
// within `sum_tolerance` of 1. INVALID_ARGUMENT naming the first offending vertex.
absl::Status ValidateSkinWeights(const SkinWeights& weights, int num_vertices, int num_bones,
                                 double sum_tolerance = 1e-6);

struct Pose {
  // One rotation per bone (in Skeleton::bones() order), or empty for all identity. Normalised
  // before use; a zero or non-finite quaternion is an error.
  std::vector<Eigen::Quaterniond> rotations;
  Eigen::Vector3d root_translation = Eigen::Vector3d::Zero();  // mm

  // The rest pose of `skeleton` (all identity).
  static Pose Rest(const Skeleton& skeleton);
};

// Global rigid transform per bone (rest -> posed), in bone order.
using BoneTransforms = std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>>;

// INVALID_ARGUMENT when the pose has a rotation count other than 0 or num_bones, or a bad
// quaternion or translation.
absl::StatusOr<BoneTransforms> ComputeBoneTransforms(const Skeleton& skeleton, const Pose& pose);

// Linear blend skinning of rest positions (V x 3). INVALID_ARGUMENT when the weights' vertex count
// differs from rest_positions or a bone index is outside the transforms. `out` is resized.
absl::Status SkinPositions(const mesh::Positions& rest_positions, const SkinWeights& weights,
                           const BoneTransforms& transforms, mesh::Positions& out);
absl::StatusOr<mesh::Positions> SkinPositions(const mesh::Positions& rest_positions,
                                              const SkinWeights& weights,
                                              const BoneTransforms& transforms);

// The posed skeleton: each bone's head and tail moved by its own transform; each joint moved by
// the transform of the first bone that has it as head (else as tail, else as a plane joint;
// a joint no bone uses stays). Joint vertex lists are kept, so UpdateJoints on posed positions
// gives the mean-of-vertices joints instead. `transforms` must have one entry per bone.
Skeleton PoseSkeleton(const Skeleton& rest, const BoneTransforms& transforms);

}  // namespace tryon::body
