#pragma once
// Skeleton: a tree of bones whose joints are defined on a body mesh.
//
// A bone has a name, a parent (-1 for a root), and head and tail positions in millimetres; bones
// are kept in topological order (every parent before its children), so one forward pass visits
// the hierarchy. Joints are named points defined on the body (MakeHuman style): a joint's position
// is the MEAN of its listed body vertices plus a constant offset, so after any deformation of the
// body `UpdateJoints(positions)` recomputes every joint, and every bone head and tail with it.
// A joint with no vertices is fixed (its position is its offset and never changes). A bone's head
// or tail may also be given directly (no joint): it then stays where it is.
//
// Optional per bone: a roll (radians about the bone axis) and a rotation plane given by three
// joints; BoneRestFrame turns them into an orthonormal frame (our own convention, see there).

#include <array>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/mesh/tri_mesh.h"

namespace tryon::body {

struct Joint {
  std::string name;
  // Body-vertex indices whose mean is the joint (empty = a fixed joint).
  std::vector<int> vertices;
  // Added to the mean of `vertices`; for a fixed joint it is the position itself (mm).
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  // Current position (mm): mean(vertices) + offset, kept up to date by UpdateJoints.
  Eigen::Vector3d position = Eigen::Vector3d::Zero();

  bool fixed() const { return vertices.empty(); }
};

struct Bone {
  std::string name;
  int parent = -1;                                 // index into Skeleton::bones(), -1 for a root
  Eigen::Vector3d head = Eigen::Vector3d::Zero();  // mm
  Eigen::Vector3d tail = Eigen::Vector3d::Zero();  // mm
  int head_joint = -1;  // index into Skeleton::joints(), or -1 when head is given directly
  int tail_joint = -1;  // likewise for tail
  double roll = 0.0;    // radians about the head->tail axis (0 when absent)
  std::array<int, 3> plane_joints = {-1, -1, -1};  // optional rotation plane (three joints)

  bool has_plane() const { return plane_joints[0] >= 0; }
};

class Skeleton {
 public:
  Skeleton() = default;

  // Validates and orders the bones. `bones[i].parent` indexes `bones` as given (any order); the
  // result lists them in depth-first order from the roots (roots and children in their given
  // order) with parents remapped. Heads and tails of bones with joints are recomputed from the
  // joints' current positions. INVALID_ARGUMENT naming the bone or joint for: an empty or
  // duplicate name, a parent or joint index out of range, a cycle, a negative vertex index, a
  // non-finite value. (Vertex indices are checked against a mesh in UpdateJoints.)
  static absl::StatusOr<Skeleton> Create(std::vector<Bone> bones, std::vector<Joint> joints);

  const std::vector<Bone>& bones() const { return bones_; }
  const std::vector<Joint>& joints() const { return joints_; }
  const Bone& bone(int index) const { return bones_[index]; }
  const Joint& joint(int index) const { return joints_[index]; }
  int num_bones() const { return static_cast<int>(bones_.size()); }
  int num_joints() const { return static_cast<int>(joints_.size()); }

  // Index of the bone (joint) with that name, or -1.
  int FindBone(std::string_view name) const;
  int FindJoint(std::string_view name) const;

  // Children of each bone, in bone order.
  const std::vector<std::vector<int>>& children() const { return children_; }
  // True when `bone` is `ancestor` or lies below it.
  bool IsDescendant(int bone, int ancestor) const;

  // Largest vertex index any joint uses, or -1 when every joint is fixed.
  int MaxJointVertex() const;

  // Recomputes every non-fixed joint as the mean of its vertices in `positions` (plus its offset)
  // and every bone head/tail that refers to a joint. INVALID_ARGUMENT (and nothing changed) when
  // a joint vertex is out of range for `positions`.
  absl::Status UpdateJoints(const mesh::Positions& positions);

  // Moves bone heads/tails and joints to new positions directly (a posed copy, see skinning.h).
  // Sizes must match; used by PoseSkeleton.
  void SetPositions(const std::vector<Eigen::Vector3d>& heads,
                    const std::vector<Eigen::Vector3d>& tails,
                    const std::vector<Eigen::Vector3d>& joint_positions);

 private:
  void Index();

  std::vector<Bone> bones_;
  std::vector<Joint> joints_;
  std::vector<std::vector<int>> children_;
  std::unordered_map<std::string, int> bone_index_;
  std::unordered_map<std::string, int> joint_index_;
};

// An orthonormal rest frame of a bone (columns x, y, z): y runs head -> tail; x is the normal of
// the bone's rotation plane (cross(p1 - p0, p2 - p0) of its three plane joints) made orthogonal to
// y, or, without a plane (or a degenerate one), the world axis least aligned with y made
// orthogonal to it; z = x cross y; finally x and z are turned by `roll` about y. A zero-length bone
// gets y = world Y. Useful to express a rotation about the bone's own axes (e.g. an elbow bend).
Eigen::Matrix3d BoneRestFrame(const Skeleton& skeleton, int bone);

}  // namespace tryon::body
