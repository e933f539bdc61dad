#include "core/body/skeleton.h"

#include <cmath>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/body/makehuman_template.h"
#include "tests/test_data.h"

namespace tryon::body {
namespace {

using ::testing::HasSubstr;

Joint MakeJoint(std::string name, std::vector<int> vertices, Eigen::Vector3d offset = {0, 0, 0}) {
  Joint joint;
  joint.name = std::move(name);
  joint.vertices = std::move(vertices);
  joint.offset = offset;
  joint.position = offset;
  return joint;
}

Bone MakeBone(std::string name, int parent, int head_joint, int tail_joint) {
  Bone bone;
  bone.name = std::move(name);
  bone.parent = parent;
  bone.head_joint = head_joint;
  bone.tail_joint = tail_joint;
  return bone;
}

// A chain given children first: hand (parent forearm), forearm (parent upper), upper (root).
absl::StatusOr<Skeleton> MakeArm() {
  std::vector<Joint> joints = {MakeJoint("shoulder", {0, 1}), MakeJoint("elbow", {2}),
                               MakeJoint("wrist", {3}), MakeJoint("tip", {}, {30, 0, 0})};
  std::vector<Bone> bones = {MakeBone("hand", 1, 2, 3), MakeBone("forearm", 2, 1, 2),
                             MakeBone("upper", -1, 0, 1)};
  return Skeleton::Create(std::move(bones), std::move(joints));
}

mesh::Positions ArmPositions() {
  mesh::Positions p(4, 3);
  p << 0, 1, 0,  //
      0, -1, 0,  //
      10, 0, 0,  //
      20, 0, 0;
  return p;
}

TEST(SkeletonTest, OrdersParentsFirstAndFindsByName) {
  auto skeleton = MakeArm();
  ASSERT_TRUE(skeleton.ok()) << skeleton.status();
  ASSERT_EQ(skeleton->num_bones(), 3);
  EXPECT_EQ(skeleton->bone(0).name, "upper");
  EXPECT_EQ(skeleton->bone(1).name, "forearm");
  EXPECT_EQ(skeleton->bone(2).name, "hand");
  EXPECT_EQ(skeleton->bone(0).parent, -1);
  EXPECT_EQ(skeleton->bone(1).parent, 0);
  EXPECT_EQ(skeleton->bone(2).parent, 1);
  EXPECT_EQ(skeleton->FindBone("forearm"), 1);
  EXPECT_EQ(skeleton->FindBone("nope"), -1);
  EXPECT_EQ(skeleton->FindJoint("wrist"), 2);
  EXPECT_EQ(skeleton->children()[0], std::vector<int>{1});
  EXPECT_TRUE(skeleton->IsDescendant(2, 0));
  EXPECT_FALSE(skeleton->IsDescendant(0, 2));
  EXPECT_EQ(skeleton->MaxJointVertex(), 3);
  // The fixed joint's position is its offset, from the start.
  EXPECT_EQ(skeleton->bone(2).tail, Eigen::Vector3d(30, 0, 0));
}

TEST(SkeletonTest, UpdateJointsTakesTheMeanOfTheJointVertices) {
  auto skeleton = MakeArm();
  ASSERT_TRUE(skeleton.ok());
  mesh::Positions p = ArmPositions();
  ASSERT_TRUE(skeleton->UpdateJoints(p).ok());
  EXPECT_EQ(skeleton->joint(0).position, Eigen::Vector3d(0, 0, 0));  // mean of (0,1,0), (0,-1,0)
  EXPECT_EQ(skeleton->bone(0).head, Eigen::Vector3d(0, 0, 0));
  EXPECT_EQ(skeleton->bone(0).tail, Eigen::Vector3d(10, 0, 0));
  EXPECT_EQ(skeleton->bone(1).head, Eigen::Vector3d(10, 0, 0));
  EXPECT_EQ(skeleton->bone(2).tail, Eigen::Vector3d(30, 0, 0));
  // After a deformation the joints follow; the fixed one stays.
  p.col(1).array() += 5.0;
  ASSERT_TRUE(skeleton->UpdateJoints(p).ok());
  EXPECT_EQ(skeleton->bone(1).head, Eigen::Vector3d(10, 5, 0));
  EXPECT_EQ(skeleton->bone(2).head, Eigen::Vector3d(20, 5, 0));
  EXPECT_EQ(skeleton->bone(2).tail, Eigen::Vector3d(30, 0, 0));
}

TEST(SkeletonTest, UpdateJointsRejectsAVertexOutOfRangeAndChangesNothing) {
  auto skeleton = MakeArm();
  ASSERT_TRUE(skeleton.ok());
  ASSERT_TRUE(skeleton->UpdateJoints(ArmPositions()).ok());
  const absl::Status status = skeleton->UpdateJoints(ArmPositions().topRows(3));
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(status.message(), HasSubstr("joint 'wrist': vertex 3 out of range"));
  EXPECT_EQ(skeleton->bone(2).head, Eigen::Vector3d(20, 0, 0));
}

TEST(SkeletonTest, RejectsBadInput) {
  struct Case {
    std::vector<Bone> bones;
    std::vector<Joint> joints;
    const char* message;
  };
  Bone a = MakeBone("a", -1, -1, -1);
  Bone b = MakeBone("b", 0, -1, -1);
  Bone cycle_a = MakeBone("a", 1, -1, -1);
  Bone cycle_b = MakeBone("b", 0, -1, -1);
  Bone bad_parent = MakeBone("a", 5, -1, -1);
  Bone bad_joint = MakeBone("a", -1, 3, -1);
  Bone nan_bone = a;
  nan_bone.head.x() = std::nan("");
  for (const Case& c : {
           Case{{a, a}, {}, "bone 'a': duplicate name"},
           Case{{MakeBone("", -1, -1, -1)}, {}, "empty name"},
           Case{{cycle_a, cycle_b}, {}, "lies on a parent cycle"},
           Case{{bad_parent}, {}, "parent index 5 out of range"},
           Case{{bad_joint}, {MakeJoint("j", {0})}, "joint index 3 out of range"},
           Case{{a, b}, {MakeJoint("j", {-2})}, "joint 'j': negative vertex index -2"},
           Case{{a, b}, {MakeJoint("j", {0}), MakeJoint("j", {1})}, "joint 'j': duplicate"},
           Case{{nan_bone}, {}, "non-finite"},
       }) {
    const auto skeleton = Skeleton::Create(c.bones, c.joints);
    ASSERT_FALSE(skeleton.ok()) << c.message;
    EXPECT_EQ(skeleton.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(skeleton.status().message(), HasSubstr(c.message));
  }
}

TEST(SkeletonTest, BoneRestFrameIsOrthonormalAlongTheBoneAndUsesThePlane) {
  std::vector<Joint> joints = {MakeJoint("h", {}, {0, 0, 0}), MakeJoint("t", {}, {0, 10, 0}),
                               MakeJoint("p", {}, {5, 0, 0})};
  Bone bone = MakeBone("b", -1, 0, 1);
  bone.plane_joints = {0, 1, 2};  // the plane z = 0: normal -Z (cross(t - h, p - h))
  auto skeleton = Skeleton::Create({bone}, joints);
  ASSERT_TRUE(skeleton.ok());
  const Eigen::Matrix3d frame = BoneRestFrame(*skeleton, 0);
  EXPECT_TRUE((frame.transpose() * frame).isIdentity(1e-12));
  EXPECT_NEAR(frame.determinant(), 1.0, 1e-12);
  EXPECT_TRUE(frame.col(1).isApprox(Eigen::Vector3d::UnitY()));
  EXPECT_TRUE(frame.col(0).isApprox(-Eigen::Vector3d::UnitZ()));
  // A roll of 90 degrees turns x about y.
  bone.roll = M_PI / 2;
  skeleton = Skeleton::Create({bone}, joints);
  ASSERT_TRUE(skeleton.ok());
  EXPECT_TRUE(BoneRestFrame(*skeleton, 0).col(0).isApprox(-Eigen::Vector3d::UnitX(), 1e-12));
}

TEST(SkeletonTest, MakeHumanSkeletonFollowsItsBody) {
  TRYON_REQUIRE_DATA("makehuman/base.obj");
  auto body = LoadMakeHumanTemplate(testing::DataPath("makehuman"));
  ASSERT_TRUE(body.ok()) << body.status();
  Skeleton& skeleton = body->skeleton;
  EXPECT_EQ(skeleton.num_bones(), 163);
  EXPECT_EQ(skeleton.num_joints(), 326);
  EXPECT_EQ(skeleton.bone(0).name, "root");
  for (int b = 1; b < skeleton.num_bones(); ++b) {
    EXPECT_GE(skeleton.bone(b).parent, 0) << skeleton.bone(b).name;
    EXPECT_LT(skeleton.bone(b).parent, b) << skeleton.bone(b).name;
  }
  EXPECT_EQ(skeleton.bone(skeleton.FindBone("lowerarm01.L")).parent,
            skeleton.FindBone("upperarm02.L"));
  // Every joint lies inside the body's bounding box.
  const Eigen::RowVector3d lo = body->mesh.positions.colwise().minCoeff();
  const Eigen::RowVector3d hi = body->mesh.positions.colwise().maxCoeff();
  for (const Joint& joint : skeleton.joints()) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_GE(joint.position[k], lo[k]) << joint.name;
      EXPECT_LE(joint.position[k], hi[k]) << joint.name;
    }
  }
  // UpdateJoints on the template's own positions changes nothing; a moved body carries the
  // skin-defined joints along, the fixed ones (on MakeHuman's helper cubes) stay.
  const Skeleton rest = skeleton;
  ASSERT_TRUE(skeleton.UpdateJoints(body->mesh.positions).ok());
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    EXPECT_LT((skeleton.joint(j).position - rest.joint(j).position).norm(), 1e-9);
  }
  mesh::Positions moved = body->mesh.positions;
  moved.col(0).array() += 100.0;
  ASSERT_TRUE(skeleton.UpdateJoints(moved).ok());
  int followed = 0;
  for (int j = 0; j < skeleton.num_joints(); ++j) {
    const Eigen::Vector3d delta = skeleton.joint(j).position - rest.joint(j).position;
    const Eigen::Vector3d expected =
        skeleton.joint(j).fixed() ? Eigen::Vector3d::Zero() : Eigen::Vector3d(100, 0, 0);
    EXPECT_LT((delta - expected).norm(), 1e-9) << skeleton.joint(j).name;
    followed += skeleton.joint(j).fixed() ? 0 : 1;
  }
  EXPECT_EQ(followed, 90);
}

}  // namespace
}  // namespace tryon::body
