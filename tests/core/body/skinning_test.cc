#include "core/body/skinning.h"

#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/body/makehuman_template.h"
#include "tests/shared_data_fixtures.h"
#include "tests/test_data.h"

namespace tryon::body {
namespace {

using ::testing::HasSubstr;

// Two bones along +X: root (0 -> 10), child (10 -> 20); heads and tails given directly.
Skeleton TwoBones() {
  std::vector<Bone> bones(2);
  bones[0].name = "root";
  bones[0].tail = {10, 0, 0};
  bones[1].name = "child";
  bones[1].parent = 0;
  bones[1].head = {10, 0, 0};
  bones[1].tail = {20, 0, 0};
  return *Skeleton::Create(bones, {});
}

Eigen::Quaterniond AboutZ(double degrees) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(degrees * M_PI / 180.0, Eigen::Vector3d::UnitZ()));
}

TEST(SkinningTest, MakeSkinWeightsMergesSortsAndNormalises) {
  auto weights = MakeSkinWeights({{{1, 1.0}, {0, 3.0}, {1, 1.0}}, {{2, 0.5}, {0, 0.0}}}, 3);
  ASSERT_TRUE(weights.ok()) << weights.status();
  ASSERT_EQ(weights->max_influences(), 2);
  EXPECT_EQ(weights->bones(0, 0), 0);
  EXPECT_DOUBLE_EQ(weights->weights(0, 0), 0.6);
  EXPECT_EQ(weights->bones(0, 1), 1);
  EXPECT_DOUBLE_EQ(weights->weights(0, 1), 0.4);
  EXPECT_EQ(weights->bones(1, 0), 2);
  EXPECT_DOUBLE_EQ(weights->weights(1, 0), 1.0);
  EXPECT_EQ(weights->bones(1, 1), -1);
  EXPECT_EQ(weights->weights(1, 1), 0.0);
  EXPECT_TRUE(ValidateSkinWeights(*weights, 2, 3).ok());

  EXPECT_THAT(MakeSkinWeights({{{0, 1.0}}, {}, {{0, 0.0}}}, 1).status().message(),
              HasSubstr("vertex 1 has no weight (2 of 3 vertices have none)"));
  EXPECT_THAT(MakeSkinWeights({{{4, 1.0}}}, 3).status().message(),
              HasSubstr("bone index 4 out of range [0, 3)"));
  EXPECT_THAT(MakeSkinWeights({{{0, -1.0}}}, 3).status().message(), HasSubstr("bad weight"));
  SkinWeights unnormalised = *MakeSkinWeights({{{0, 2.0}}}, 1, /*normalize=*/false);
  EXPECT_THAT(ValidateSkinWeights(unnormalised, 1, 1).message(), HasSubstr("sum to 2"));
  EXPECT_THAT(ValidateSkinWeights(unnormalised, 2, 1).message(), HasSubstr("1 vertices"));
}

TEST(SkinningTest, ComposesRotationsAboutBoneHeadsDownTheHierarchy) {
  const Skeleton skeleton = TwoBones();
  Pose pose = Pose::Rest(skeleton);
  pose.rotations[1] = AboutZ(90);
  auto transforms = ComputeBoneTransforms(skeleton, pose);
  ASSERT_TRUE(transforms.ok()) << transforms.status();
  EXPECT_TRUE(((*transforms)[0] * Eigen::Vector3d(20, 0, 0)).isApprox(Eigen::Vector3d(20, 0, 0)));
  EXPECT_TRUE(((*transforms)[1] * Eigen::Vector3d(20, 0, 0)).isApprox(Eigen::Vector3d(10, 10, 0)));
  EXPECT_TRUE(((*transforms)[1] * Eigen::Vector3d(10, 0, 0)).isApprox(Eigen::Vector3d(10, 0, 0)));

  mesh::Positions rest(3, 3);
  rest << 5, 0, 0, 15, 0, 0, 20, 0, 0;
  const SkinWeights weights = *MakeSkinWeights({{{0, 1.0}}, {{0, 0.5}, {1, 0.5}}, {{1, 1.0}}}, 2);
  auto posed = SkinPositions(rest, weights, *transforms);
  ASSERT_TRUE(posed.ok()) << posed.status();
  EXPECT_TRUE(posed->row(0).isApprox(Eigen::RowVector3d(5, 0, 0)));
  EXPECT_TRUE(posed->row(1).isApprox(Eigen::RowVector3d(12.5, 2.5, 0)));  // (15,0,0) and (10,5,0)
  EXPECT_TRUE(posed->row(2).isApprox(Eigen::RowVector3d(10, 10, 0)));

  // The root turns everything about its head; then the translation moves it.
  pose.rotations[0] = AboutZ(90);
  pose.rotations[1] = Eigen::Quaterniond::Identity();
  pose.root_translation = {1, 2, 3};
  transforms = ComputeBoneTransforms(skeleton, pose);
  ASSERT_TRUE(transforms.ok());
  posed = SkinPositions(rest, weights, *transforms);
  EXPECT_TRUE(posed->row(2).isApprox(Eigen::RowVector3d(1, 22, 3)));
  const Skeleton posed_skeleton = PoseSkeleton(skeleton, *transforms);
  EXPECT_TRUE(posed_skeleton.bone(1).head.isApprox(Eigen::Vector3d(1, 12, 3)));
  EXPECT_TRUE(posed_skeleton.bone(1).tail.isApprox(Eigen::Vector3d(1, 22, 3)));
  // Quaternions are normalised before use.
  pose.rotations[0].coeffs() *= 3.0;
  EXPECT_TRUE(ComputeBoneTransforms(skeleton, pose)->at(0).isApprox(transforms->at(0)));
}

TEST(SkinningTest, RejectsBadPosesAndWeights) {
  const Skeleton skeleton = TwoBones();
  Pose pose;
  pose.rotations.resize(1);
  EXPECT_THAT(ComputeBoneTransforms(skeleton, pose).status().message(),
              HasSubstr("1 rotations for a skeleton of 2 bones"));
  pose = Pose::Rest(skeleton);
  pose.rotations[1].coeffs().setZero();
  EXPECT_THAT(ComputeBoneTransforms(skeleton, pose).status().message(),
              HasSubstr("'child' has a zero or non-finite rotation"));
  pose = Pose::Rest(skeleton);
  pose.root_translation.x() = std::nan("");
  EXPECT_EQ(ComputeBoneTransforms(skeleton, pose).status().code(),
            absl::StatusCode::kInvalidArgument);
  // An empty pose is the rest pose.
  EXPECT_TRUE(
      ComputeBoneTransforms(skeleton, Pose())->at(1).isApprox(Eigen::Isometry3d::Identity()));

  const BoneTransforms transforms = *ComputeBoneTransforms(skeleton, Pose());
  mesh::Positions rest = mesh::Positions::Zero(2, 3);
  const SkinWeights one = *MakeSkinWeights({{{1, 1.0}}}, 2);
  EXPECT_THAT(SkinPositions(rest, one, transforms).status().message(),
              HasSubstr("weights for 1 vertices, the mesh has 2"));
  const SkinWeights far = *MakeSkinWeights({{{1, 1.0}}, {{5, 1.0}}}, 6);
  EXPECT_THAT(SkinPositions(rest, far, transforms).status().message(),
              HasSubstr("vertex 1: bone index 5 out of range [0, 2)"));
}

class MakeHumanSkinningTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { body_ = testing::SharedMakeHumanTemplate(); }
  static inline const BodyTemplate* body_ = nullptr;
};

TEST_F(MakeHumanSkinningTest, RestPoseReproducesTheTemplate) {
  TRYON_REQUIRE_DATA("makehuman/base.obj");
  auto transforms = ComputeBoneTransforms(body_->skeleton, Pose::Rest(body_->skeleton));
  ASSERT_TRUE(transforms.ok());
  auto posed = SkinPositions(body_->mesh.positions, body_->weights, *transforms);
  ASSERT_TRUE(posed.ok()) << posed.status();
  EXPECT_LT((*posed - body_->mesh.positions).cwiseAbs().maxCoeff(), 1e-9);
  const Skeleton skeleton = PoseSkeleton(body_->skeleton, *transforms);
  for (int b = 0; b < skeleton.num_bones(); ++b) {
    EXPECT_LT((skeleton.bone(b).head - body_->skeleton.bone(b).head).norm(), 1e-9);
  }
}

TEST_F(MakeHumanSkinningTest, BendingOneForearmMovesOnlyItsVerticesAndTheHandFollowsTheWrist) {
  TRYON_REQUIRE_DATA("makehuman/base.obj");
  const Skeleton& skeleton = body_->skeleton;
  const int forearm = skeleton.FindBone("lowerarm01.L");
  const int wrist = skeleton.FindBone("wrist.L");
  ASSERT_GE(forearm, 0);
  ASSERT_GE(wrist, 0);
  // Bend the elbow by 60 degrees about the forearm's own x axis (its plane normal).
  const Eigen::Vector3d axis = BoneRestFrame(skeleton, forearm).col(0);
  const Eigen::Matrix3d rotation = Eigen::AngleAxisd(M_PI / 3, axis).toRotationMatrix();
  Pose pose = Pose::Rest(skeleton);
  pose.rotations[forearm] = Eigen::Quaterniond(rotation);
  auto transforms = ComputeBoneTransforms(skeleton, pose);
  ASSERT_TRUE(transforms.ok());
  auto posed = SkinPositions(body_->mesh.positions, body_->weights, *transforms);
  ASSERT_TRUE(posed.ok());
  const Skeleton posed_skeleton = PoseSkeleton(skeleton, *transforms);

  // The skeleton: the elbow stays, the wrist swings about it.
  const Eigen::Vector3d elbow = skeleton.bone(forearm).head;
  const Eigen::Vector3d rest_wrist = skeleton.bone(wrist).head;
  const Eigen::Vector3d posed_wrist = posed_skeleton.bone(wrist).head;
  EXPECT_LT((posed_skeleton.bone(forearm).head - elbow).norm(), 1e-9);
  EXPECT_LT((posed_wrist - (elbow + rotation * (rest_wrist - elbow))).norm(), 1e-9);
  EXPECT_GT((posed_wrist - rest_wrist).norm(), 100.0);

  // Vertices: those without weight on the forearm or below it stay exactly; those weighted only
  // to it move rigidly with it.
  int moved = 0, rigid = 0;
  const SkinWeights& w = body_->weights;
  for (int v = 0; v < body_->mesh.num_vertices(); ++v) {
    double below = 0.0;
    for (int k = 0; k < w.max_influences() && w.bones(v, k) >= 0; ++k) {
      if (skeleton.IsDescendant(w.bones(v, k), forearm)) below += w.weights(v, k);
    }
    const Eigen::Vector3d p = body_->mesh.positions.row(v).transpose();
    const Eigen::Vector3d q = posed->row(v).transpose();
    if (below == 0.0) {
      EXPECT_LT((q - p).norm(), 1e-9) << v;
    } else {
      moved += (q - p).norm() > 1e-6 ? 1 : 0;
    }
    if (below > 1.0 - 1e-12) {
      EXPECT_LT((q - (elbow + rotation * (p - elbow))).norm(), 1e-9) << v;
      ++rigid;
    }
  }
  EXPECT_GT(moved, 500);
  EXPECT_GT(rigid, 500);

  // The wrist and hand skin: every vertex within 30 mm of the rest wrist joint keeps its distance
  // to the posed wrist, and their centroid sits where the posed skeleton puts the wrist. Bound: the
  // MakeHuman wrist joint is the centre of a helper cube inside the wrist, and the skin ring round
  // it averages to a point 4.5 mm from it at rest; the hand moves rigidly with the forearm here,
  // so that distance is kept: 5 mm.
  Eigen::Vector3d rest_sum = Eigen::Vector3d::Zero(), posed_sum = Eigen::Vector3d::Zero();
  int near = 0;
  for (int v = 0; v < body_->mesh.num_vertices(); ++v) {
    const Eigen::Vector3d p = body_->mesh.positions.row(v).transpose();
    if ((p - rest_wrist).norm() > 30.0) continue;
    const Eigen::Vector3d q = posed->row(v).transpose();
    EXPECT_NEAR((q - posed_wrist).norm(), (p - rest_wrist).norm(), 1e-9) << v;
    rest_sum += p;
    posed_sum += q;
    ++near;
  }
  ASSERT_GT(near, 50);
  EXPECT_LT((rest_sum / near - rest_wrist).norm(), 5.0);
  EXPECT_LT((posed_sum / near - posed_wrist).norm(), 5.0);
}

}  // namespace
}  // namespace tryon::body
