#include "core/body/skeleton.h"

#include <algorithm>
#include <cmath>
#include <unordered_set>
#include <utility>

#include <Eigen/Geometry>

#include "absl/strings/str_cat.h"

namespace tryon::body {

namespace {

bool Finite(const Eigen::Vector3d& v) { return v.allFinite(); }

absl::Status BoneError(const std::string& bone, const std::string& why) {
  return absl::InvalidArgumentError(absl::StrCat("skeleton: bone '", bone, "': ", why));
}

absl::Status JointError(const std::string& joint, const std::string& why) {
  return absl::InvalidArgumentError(absl::StrCat("skeleton: joint '", joint, "': ", why));
}

}  // namespace

absl::StatusOr<Skeleton> Skeleton::Create(std::vector<Bone> bones, std::vector<Joint> joints) {
  const int num_bones = static_cast<int>(bones.size());
  const int num_joints = static_cast<int>(joints.size());
  std::unordered_set<std::string> names;
  for (const Joint& joint : joints) {
    if (joint.name.empty()) return JointError(joint.name, "empty name");
    if (!names.insert(joint.name).second) return JointError(joint.name, "duplicate name");
    for (int v : joint.vertices) {
      if (v < 0) return JointError(joint.name, absl::StrCat("negative vertex index ", v));
    }
    if (!Finite(joint.offset) || !Finite(joint.position)) {
      return JointError(joint.name, "non-finite position or offset");
    }
  }
  names.clear();
  for (const Bone& bone : bones) {
    if (bone.name.empty()) return BoneError(bone.name, "empty name");
    if (!names.insert(bone.name).second) return BoneError(bone.name, "duplicate name");
    if (bone.parent < -1 || bone.parent >= num_bones) {
      return BoneError(bone.name, absl::StrCat("parent index ", bone.parent, " out of range"));
    }
    for (int j : {bone.head_joint, bone.tail_joint, bone.plane_joints[0], bone.plane_joints[1],
                  bone.plane_joints[2]}) {
      if (j < -1 || j >= num_joints) {
        return BoneError(bone.name, absl::StrCat("joint index ", j, " out of range"));
      }
    }
    if (bone.has_plane() && (bone.plane_joints[1] < 0 || bone.plane_joints[2] < 0)) {
      return BoneError(bone.name, "rotation plane needs three joints");
    }
    if (!Finite(bone.head) || !Finite(bone.tail) || !std::isfinite(bone.roll)) {
      return BoneError(bone.name, "non-finite head, tail or roll");
    }
  }

  // Depth-first order from the roots; bones never reached lie on a cycle.
  std::vector<std::vector<int>> children(num_bones);
  std::vector<int> roots;
  for (int b = 0; b < num_bones; ++b) {
    if (bones[b].parent < 0) {
      roots.push_back(b);
    } else {
      children[bones[b].parent].push_back(b);
    }
  }
  std::vector<int> order;
  order.reserve(num_bones);
  std::vector<int> stack;
  for (int r = static_cast<int>(roots.size()) - 1; r >= 0; --r) stack.push_back(roots[r]);
  while (!stack.empty()) {
    const int b = stack.back();
    stack.pop_back();
    order.push_back(b);
    for (int c = static_cast<int>(children[b].size()) - 1; c >= 0; --c) {
      stack.push_back(children[b][c]);
    }
  }
  if (static_cast<int>(order.size()) != num_bones) {
    std::vector<bool> seen(num_bones, false);
    for (int b : order) seen[b] = true;
    for (int b = 0; b < num_bones; ++b) {
      if (!seen[b]) return BoneError(bones[b].name, "lies on a parent cycle");
    }
  }
  std::vector<int> new_index(num_bones);
  for (int i = 0; i < num_bones; ++i) new_index[order[i]] = i;

  Skeleton skeleton;
  skeleton.bones_.reserve(num_bones);
  for (int i = 0; i < num_bones; ++i) {
    Bone bone = std::move(bones[order[i]]);
    if (bone.parent >= 0) bone.parent = new_index[bone.parent];
    skeleton.bones_.push_back(std::move(bone));
  }
  skeleton.joints_ = std::move(joints);
  for (Bone& bone : skeleton.bones_) {
    if (bone.head_joint >= 0) bone.head = skeleton.joints_[bone.head_joint].position;
    if (bone.tail_joint >= 0) bone.tail = skeleton.joints_[bone.tail_joint].position;
  }
  skeleton.Index();
  return skeleton;
}

void Skeleton::Index() {
  children_.assign(bones_.size(), {});
  bone_index_.clear();
  joint_index_.clear();
  for (int b = 0; b < num_bones(); ++b) {
    bone_index_.emplace(bones_[b].name, b);
    if (bones_[b].parent >= 0) children_[bones_[b].parent].push_back(b);
  }
  for (int j = 0; j < num_joints(); ++j) joint_index_.emplace(joints_[j].name, j);
}

int Skeleton::FindBone(std::string_view name) const {
  const auto it = bone_index_.find(std::string(name));
  return it == bone_index_.end() ? -1 : it->second;
}

int Skeleton::FindJoint(std::string_view name) const {
  const auto it = joint_index_.find(std::string(name));
  return it == joint_index_.end() ? -1 : it->second;
}

bool Skeleton::IsDescendant(int bone, int ancestor) const {
  while (bone >= 0) {
    if (bone == ancestor) return true;
    bone = bones_[bone].parent;
  }
  return false;
}

int Skeleton::MaxJointVertex() const {
  int max_vertex = -1;
  for (const Joint& joint : joints_) {
    for (int v : joint.vertices) max_vertex = std::max(max_vertex, v);
  }
  return max_vertex;
}

absl::Status Skeleton::UpdateJoints(const mesh::Positions& positions) {
  const int max_vertex = MaxJointVertex();
  if (max_vertex >= positions.rows()) {
    for (const Joint& joint : joints_) {
      for (int v : joint.vertices) {
        if (v >= positions.rows()) {
          return JointError(joint.name, absl::StrCat("vertex ", v, " out of range for a mesh of ",
                                                     positions.rows(), " vertices"));
        }
      }
    }
  }
  for (Joint& joint : joints_) {
    if (joint.fixed()) {
      joint.position = joint.offset;
      continue;
    }
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (int v : joint.vertices) sum += positions.row(v).transpose();
    joint.position = sum / static_cast<double>(joint.vertices.size()) + joint.offset;
  }
  for (Bone& bone : bones_) {
    if (bone.head_joint >= 0) bone.head = joints_[bone.head_joint].position;
    if (bone.tail_joint >= 0) bone.tail = joints_[bone.tail_joint].position;
  }
  return absl::OkStatus();
}

void Skeleton::SetPositions(const std::vector<Eigen::Vector3d>& heads,
                            const std::vector<Eigen::Vector3d>& tails,
                            const std::vector<Eigen::Vector3d>& joint_positions) {
  for (int b = 0; b < num_bones() && b < static_cast<int>(heads.size()); ++b) {
    bones_[b].head = heads[b];
    if (b < static_cast<int>(tails.size())) bones_[b].tail = tails[b];
  }
  for (int j = 0; j < num_joints() && j < static_cast<int>(joint_positions.size()); ++j) {
    joints_[j].position = joint_positions[j];
  }
}

Eigen::Matrix3d BoneRestFrame(const Skeleton& skeleton, int bone_index) {
  const Bone& bone = skeleton.bone(bone_index);
  Eigen::Vector3d y = bone.tail - bone.head;
  y = y.norm() > 0.0 ? Eigen::Vector3d(y.normalized()) : Eigen::Vector3d::UnitY();
  Eigen::Vector3d x = Eigen::Vector3d::Zero();
  if (bone.has_plane()) {
    const Eigen::Vector3d p0 = skeleton.joint(bone.plane_joints[0]).position;
    const Eigen::Vector3d p1 = skeleton.joint(bone.plane_joints[1]).position;
    const Eigen::Vector3d p2 = skeleton.joint(bone.plane_joints[2]).position;
    x = (p1 - p0).cross(p2 - p0);
    x -= x.dot(y) * y;
  }
  if (!(x.norm() > 1e-9)) {
    int axis = 0;
    y.cwiseAbs().minCoeff(&axis);
    x = Eigen::Vector3d::Unit(axis);
    x -= x.dot(y) * y;
  }
  x.normalize();
  Eigen::Vector3d z = x.cross(y);
  if (bone.roll != 0.0) {
    const Eigen::AngleAxisd roll(bone.roll, y);
    x = roll * x;
    z = roll * z;
  }
  Eigen::Matrix3d frame;
  frame.col(0) = x;
  frame.col(1) = y;
  frame.col(2) = z;
  return frame;
}

}  // namespace tryon::body
