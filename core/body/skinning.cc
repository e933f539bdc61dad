#include "core/body/skinning.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"

namespace tryon::body {

absl::StatusOr<SkinWeights> MakeSkinWeights(const std::vector<VertexInfluences>& per_vertex,
                                            int num_bones, bool normalize) {
  const int num_vertices = static_cast<int>(per_vertex.size());
  std::vector<VertexInfluences> merged(num_vertices);
  int max_influences = 0;
  int first_empty = -1;
  int num_empty = 0;
  for (int v = 0; v < num_vertices; ++v) {
    VertexInfluences list;
    list.reserve(per_vertex[v].size());
    for (const auto& [bone, weight] : per_vertex[v]) {
      if (bone < 0 || bone >= num_bones) {
        return absl::InvalidArgumentError(absl::StrCat("skin weights: vertex ", v, ": bone index ",
                                                       bone, " out of range [0, ", num_bones, ")"));
      }
      if (!std::isfinite(weight) || weight < 0.0) {
        return absl::InvalidArgumentError(
            absl::StrCat("skin weights: vertex ", v, ": bad weight ", weight));
      }
      if (weight == 0.0) continue;
      auto it =
          std::find_if(list.begin(), list.end(), [&](const auto& e) { return e.first == bone; });
      if (it == list.end()) {
        list.emplace_back(bone, weight);
      } else {
        it->second += weight;
      }
    }
    if (list.empty()) {
      if (first_empty < 0) first_empty = v;
      ++num_empty;
      continue;
    }
    std::sort(list.begin(), list.end(), [](const auto& a, const auto& b) {
      return a.second != b.second ? a.second > b.second : a.first < b.first;
    });
    if (normalize) {
      double sum = 0.0;
      for (const auto& e : list) sum += e.second;
      for (auto& e : list) e.second /= sum;
    }
    max_influences = std::max(max_influences, static_cast<int>(list.size()));
    merged[v] = std::move(list);
  }
  if (num_empty > 0) {
    return absl::InvalidArgumentError(absl::StrCat("skin weights: vertex ", first_empty,
                                                   " has no weight (", num_empty, " of ",
                                                   num_vertices, " vertices have none)"));
  }
  SkinWeights weights;
  weights.bones.setConstant(num_vertices, max_influences, -1);
  weights.weights.setZero(num_vertices, max_influences);
  for (int v = 0; v < num_vertices; ++v) {
    for (int k = 0; k < static_cast<int>(merged[v].size()); ++k) {
      weights.bones(v, k) = merged[v][k].first;
      weights.weights(v, k) = merged[v][k].second;
    }
  }
  return weights;
}

absl::Status ValidateSkinWeights(const SkinWeights& weights, int num_vertices, int num_bones,
                                 double sum_tolerance) {
  if (weights.bones.rows() != weights.weights.rows() ||
      weights.bones.cols() != weights.weights.cols()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "skin weights: bone indices are ", weights.bones.rows(), " x ", weights.bones.cols(),
        " but weights ", weights.weights.rows(), " x ", weights.weights.cols()));
  }
  if (weights.num_vertices() != num_vertices) {
    return absl::InvalidArgumentError(absl::StrCat("skin weights: ", weights.num_vertices(),
                                                   " vertices, the mesh has ", num_vertices));
  }
  for (int v = 0; v < num_vertices; ++v) {
    double sum = 0.0;
    for (int k = 0; k < weights.max_influences(); ++k) {
      const int bone = weights.bones(v, k);
      const double w = weights.weights(v, k);
      if (!std::isfinite(w) || w < 0.0) {
        return absl::InvalidArgumentError(
            absl::StrCat("skin weights: vertex ", v, ": bad weight ", w));
      }
      if (bone == -1 && w == 0.0) continue;
      if (bone < 0 || bone >= num_bones) {
        return absl::InvalidArgumentError(absl::StrCat("skin weights: vertex ", v, ": bone index ",
                                                       bone, " out of range [0, ", num_bones, ")"));
      }
      sum += w;
    }
    if (!(sum > 0.0)) {
      return absl::InvalidArgumentError(absl::StrCat("skin weights: vertex ", v, " has no weight"));
    }
    if (std::abs(sum - 1.0) > sum_tolerance) {
      return absl::InvalidArgumentError(
          absl::StrCat("skin weights: vertex ", v, ": weights sum to ", sum, ", not 1"));
    }
  }
  return absl::OkStatus();
}

Pose Pose::Rest(const Skeleton& skeleton) {
  Pose pose;
  pose.rotations.assign(skeleton.num_bones(), Eigen::Quaterniond::Identity());
  return pose;
}

absl::StatusOr<BoneTransforms> ComputeBoneTransforms(const Skeleton& skeleton, const Pose& pose) {
  const int num_bones = skeleton.num_bones();
  if (!pose.rotations.empty() && static_cast<int>(pose.rotations.size()) != num_bones) {
    return absl::InvalidArgumentError(absl::StrCat(
        "pose: ", pose.rotations.size(), " rotations for a skeleton of ", num_bones, " bones"));
  }
  if (!pose.root_translation.allFinite()) {
    return absl::InvalidArgumentError("pose: non-finite root translation");
  }
  BoneTransforms transforms(num_bones);
  for (int b = 0; b < num_bones; ++b) {
    const Bone& bone = skeleton.bone(b);
    Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
    if (!pose.rotations.empty()) {
      const Eigen::Quaterniond& q = pose.rotations[b];
      const double norm = q.norm();
      if (!std::isfinite(norm) || norm < 1e-12) {
        return absl::InvalidArgumentError(
            absl::StrCat("pose: bone '", bone.name, "' has a zero or non-finite rotation"));
      }
      rotation = q.normalized().toRotationMatrix();
    }
    Eigen::Isometry3d local = Eigen::Isometry3d::Identity();
    local.linear() = rotation;
    local.translation() = bone.head - rotation * bone.head;
    if (bone.parent < 0) {
      local.translation() += pose.root_translation;
      transforms[b] = local;
    } else {
      transforms[b] = transforms[bone.parent] * local;
    }
  }
  return transforms;
}

absl::Status SkinPositions(const mesh::Positions& rest_positions, const SkinWeights& weights,
                           const BoneTransforms& transforms, mesh::Positions& out) {
  const Eigen::Index num_vertices = rest_positions.rows();
  if (weights.bones.rows() != num_vertices || weights.weights.rows() != num_vertices ||
      weights.bones.cols() != weights.weights.cols()) {
    return absl::InvalidArgumentError(absl::StrCat("skinning: weights for ", weights.bones.rows(),
                                                   " vertices, the mesh has ", num_vertices));
  }
  const int num_bones = static_cast<int>(transforms.size());
  const int k_max = weights.max_influences();
  const int32_t* bones = weights.bones.data();
  for (Eigen::Index i = 0; i < weights.bones.size(); ++i) {
    if (bones[i] >= num_bones || bones[i] < -1) {
      return absl::InvalidArgumentError(absl::StrCat("skinning: vertex ", i / std::max(k_max, 1),
                                                     ": bone index ", bones[i],
                                                     " out of range [0, ", num_bones, ")"));
    }
  }
  // 3 x 4 affine matrices, contiguous, column-major.
  std::vector<Eigen::Matrix<double, 3, 4>, Eigen::aligned_allocator<Eigen::Matrix<double, 3, 4>>>
      affine(num_bones);
  for (int b = 0; b < num_bones; ++b) affine[b] = transforms[b].matrix().topRows<3>();
  out.resize(num_vertices, 3);
  const double* w_row = weights.weights.data();
  const int32_t* b_row = bones;
  for (Eigen::Index v = 0; v < num_vertices; ++v, w_row += k_max, b_row += k_max) {
    Eigen::Matrix<double, 3, 4> blend = Eigen::Matrix<double, 3, 4>::Zero();
    for (int k = 0; k < k_max; ++k) {
      const int bone = b_row[k];
      if (bone < 0) break;  // padding comes last
      blend.noalias() += w_row[k] * affine[bone];
    }
    const Eigen::Vector3d p = rest_positions.row(v).transpose();
    out.row(v) = (blend.leftCols<3>() * p + blend.col(3)).transpose();
  }
  return absl::OkStatus();
}

absl::StatusOr<mesh::Positions> SkinPositions(const mesh::Positions& rest_positions,
                                              const SkinWeights& weights,
                                              const BoneTransforms& transforms) {
  mesh::Positions out;
  absl::Status status = SkinPositions(rest_positions, weights, transforms, out);
  if (!status.ok()) return status;
  return out;
}

Skeleton PoseSkeleton(const Skeleton& rest, const BoneTransforms& transforms) {
  const int num_bones = rest.num_bones();
  std::vector<Eigen::Vector3d> heads(num_bones), tails(num_bones);
  std::vector<int> owner(rest.num_joints(), -1);
  std::vector<int> owner_rank(rest.num_joints(), 3);
  for (int b = 0; b < num_bones; ++b) {
    const Bone& bone = rest.bone(b);
    heads[b] = transforms[b] * bone.head;
    tails[b] = transforms[b] * bone.tail;
    auto claim = [&](int joint, int rank) {
      if (joint >= 0 && rank < owner_rank[joint]) {
        owner[joint] = b;
        owner_rank[joint] = rank;
      }
    };
    claim(bone.head_joint, 0);
    claim(bone.tail_joint, 1);
    for (int j : bone.plane_joints) claim(j, 2);
  }
  std::vector<Eigen::Vector3d> joints(rest.num_joints());
  for (int j = 0; j < rest.num_joints(); ++j) {
    const Eigen::Vector3d& p = rest.joint(j).position;
    joints[j] = owner[j] >= 0 ? Eigen::Vector3d(transforms[owner[j]] * p) : p;
  }
  Skeleton posed = rest;
  posed.SetPositions(heads, tails, joints);
  return posed;
}

}  // namespace tryon::body
