#include "core/body/bvh.h"

#include <cmath>
#include <iostream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/body/makehuman_template.h"
#include "core/body/skinning.h"
#include "tests/shared_data_fixtures.h"
#include "tests/test_data.h"

namespace tryon::body {
namespace {

using ::testing::HasSubstr;

// Hips -> Arm -> Hand (+ End Site), and an unmatched joint "Tail". The hips' rotation channels
// are listed Z then X, so frame 1's root rotation is Rz(90) * Rx(90).
constexpr char kBvh[] = R"(HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Arm
  {
    OFFSET 10 0 0
    CHANNELS 3 Zrotation Yrotation Xrotation
    JOINT Hand {
      OFFSET 50 0 0
      CHANNELS 3 xrotation yrotation zrotation
      End Site
      {
        OFFSET 25 0 0
      }
    }
  }
  JOINT Tail
  {
    OFFSET 0 -5 0
    CHANNELS 0
  }
}
MOTION
Frames: 2
Frame Time: 0.5
0 0 0 0 0 0 0 0 0 0 0 0
1 2 3 90 90 0 90 0 0 0 0 0
)";

TEST(BvhTest, ParsesTheHierarchyAndMotion) {
  auto bvh = ParseBvh(kBvh, "test.bvh");
  ASSERT_TRUE(bvh.ok()) << bvh.status();
  ASSERT_EQ(bvh->joints.size(), 4u);
  EXPECT_EQ(bvh->joints[0].name, "Hips");
  EXPECT_EQ(bvh->joints[2].name, "Hand");
  EXPECT_EQ(bvh->joints[2].parent, 1);
  EXPECT_EQ(bvh->joints[3].parent, 0);
  EXPECT_EQ(bvh->joints[1].offset, Eigen::Vector3d(10, 0, 0));
  EXPECT_TRUE(bvh->joints[2].has_end_site);
  EXPECT_EQ(bvh->joints[2].end_site, Eigen::Vector3d(25, 0, 0));
  EXPECT_EQ(bvh->joints[1].first_channel, 6);
  EXPECT_EQ(bvh->joints[1].channels[0], BvhChannel::kZrotation);
  EXPECT_EQ(bvh->joints[2].channels[0], BvhChannel::kXrotation);
  EXPECT_EQ(bvh->joints[1].line, 6);
  EXPECT_EQ(bvh->num_channels, 12);
  EXPECT_EQ(bvh->num_frames(), 2);
  EXPECT_DOUBLE_EQ(bvh->frame_time, 0.5);
  EXPECT_EQ(bvh->FindJoint("Tail"), 3);

  // A name is the rest of its line.
  std::string spaced = kBvh;
  spaced.replace(spaced.find("JOINT Arm"), 9, "JOINT left  arm");
  bvh = ParseBvh(spaced, "spaced");
  ASSERT_TRUE(bvh.ok()) << bvh.status();
  EXPECT_EQ(bvh->joints[1].name, "left  arm");
}

TEST(BvhTest, ForwardKinematicsAppliesChannelsInTheirOrder) {
  auto bvh = ParseBvh(kBvh, "test.bvh");
  ASSERT_TRUE(bvh.ok());
  auto rest = BvhGlobalTransforms(*bvh, kBvhRestFrame);
  ASSERT_TRUE(rest.ok());
  EXPECT_TRUE((*rest)[2].translation().isApprox(Eigen::Vector3d(60, 0, 0)));
  auto frame = BvhGlobalTransforms(*bvh, 1);
  ASSERT_TRUE(frame.ok());
  // Root at (1, 2, 3) turned by Rz(90) Rx(90): the arm's offset (10, 0, 0) -> (0, 10, 0); the
  // arm's own Zrotation 90 turns the hand's offset (50, 0, 0) -> (0, 50, 0) in the arm's frame,
  // which the root's rotation takes to (0, 0, 50): the order matters (Rx Rz would give (-50, 0,
  // 0)).
  EXPECT_TRUE((*frame)[1].translation().isApprox(Eigen::Vector3d(1, 12, 3)));
  EXPECT_TRUE((*frame)[2].translation().isApprox(Eigen::Vector3d(1, 12, 53)));
  EXPECT_EQ(BvhGlobalTransforms(*bvh, 2).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(BvhTest, MalformedInputGivesTheLineNumber) {
  struct Case {
    std::string from, to;
    const char* message;
  };
  for (const Case& c : {
           Case{"OFFSET 10 0 0", "OFFSET 10 zero 0", "line 8: bad OFFSET number 'zero'"},
           Case{"OFFSET 10 0 0", "OFFSET 10 0", "line 8: OFFSET needs three numbers"},
           Case{"OFFSET 10 0 0", "OFFSET 10 0 0 0", "line 8: OFFSET needs exactly three"},
           Case{"CHANNELS 3 Zrotation Yrotation Xrotation", "CHANNELS 3 Zrotation Wrotation X",
                "line 9: unknown channel 'Wrotation'"},
           Case{"CHANNELS 3 Zrotation Yrotation Xrotation", "CHANNELS 3 Zrotation Yrotation",
                "line 9: CHANNELS 3 lists 2 channels"},
           Case{"CHANNELS 3 Zrotation Yrotation Xrotation", "CHANNELS 2 Zrotation Zrotation",
                "line 9: channel 'Zrotation' repeated"},
           Case{"CHANNELS 3 Zrotation Yrotation Xrotation", "CHANNELS 7", "line 9: CHANNELS needs"},
           Case{"JOINT Arm", "JOINT", "line 6: JOINT without a name"},
           Case{"JOINT Tail\n  {", "JOINT Tail\n", "line 21: expected '{' after 'Tail'"},
           Case{"  OFFSET 0 0 0\n", "", "line 23: joint 'Hips' has no OFFSET"},
           Case{"        OFFSET 25 0 0\n", "", "line 15: End Site of 'Hand' has no OFFSET"},
           Case{"ROOT Hips", "JOINT Hips", "line 2: JOINT outside a ROOT or JOINT block"},
           Case{"0 0 0 0 0 0 0 0 0 0 0 0\n", "0 0 0 0 0 0 0 0 0 0 0\n",
                "line 28: frame 0: expected 12 values, got 11"},
           Case{"1 2 3 90 90 0", "1 2 3 90 ninety 0", "line 29: frame 1: bad number 'ninety'"},
           Case{"1 2 3 90 90 0", "1 2 3 90 nan 0", "line 29: frame 1: bad number 'nan'"},
           Case{"Frames: 2", "Frames: 3", "line 30: the file ends after 2 of 3 frames"},
           Case{"Frames: 2", "Frames: 1", "line 29: more than the 1 frames announced"},
           Case{"Frames: 2", "Frames 2", "line 26: expected 'Frames: N'"},
           Case{"Frame Time: 0.5", "Frame Time: -1", "line 27: expected 'Frame Time: t'"},
           Case{"MOTION", "", "line 26: unexpected 'Frames:'"},
           Case{"MOTION\nFrames", "MOTION 2\nFrames", "line 25: unexpected text after MOTION"},
           Case{"HIERARCHY", "HIERARCHIE", "line 1: expected HIERARCHY"},
           Case{"    CHANNELS 0\n  }\n}", "    CHANNELS 0\n  }\n",
                "line 25: missing '}': the hierarchy ends inside 'Hips'"},
       }) {
    std::string text = kBvh;
    const size_t at = text.find(c.from);
    ASSERT_NE(at, std::string::npos) << c.from;
    text.replace(at, c.from.size(), c.to);
    const auto bvh = ParseBvh(text, "bad.bvh");
    ASSERT_FALSE(bvh.ok()) << c.message;
    EXPECT_EQ(bvh.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(bvh.status().message(), HasSubstr(c.message));
    EXPECT_THAT(bvh.status().message(), HasSubstr("bvh 'bad.bvh'"));
  }
  const std::string text = kBvh;
  const auto truncated = ParseBvh(text.substr(0, text.find("MOTION")), "cut.bvh");
  EXPECT_THAT(truncated.status().message(), HasSubstr("line 25: no MOTION section"));
  EXPECT_EQ(ReadBvh("/nonexistent/walk.bvh").status().code(), absl::StatusCode::kNotFound);
}

// A skeleton whose arm hangs down (-Y) where the BVH's rest arm points along +X, twice the size.
Skeleton HangingArm() {
  std::vector<Bone> bones(3);
  bones[0].name = "Hips";
  bones[0].tail = {20, 0, 0};
  bones[1].name = "arm_bone";
  bones[1].parent = 0;
  bones[1].head = {20, 0, 0};
  bones[1].tail = {20, -100, 0};
  bones[2].name = "hand";
  bones[2].parent = 1;
  bones[2].head = {20, -100, 0};
  bones[2].tail = {20, -150, 0};
  return *Skeleton::Create(bones, {});
}

TEST(BvhTest, RetargetsAcrossDifferentRestPoses) {
  auto bvh = ParseBvh(kBvh, "test.bvh");
  ASSERT_TRUE(bvh.ok());
  const Skeleton skeleton = HangingArm();
  BvhRetargetOptions options;
  options.mapping = {{"Arm", {"arm_bone"}, true}};  // "Hips" by name, "Hand" by normalised name
  options.axes = Eigen::Matrix3d::Identity();
  auto retargeter = BvhRetargeter::Create(*bvh, skeleton, options);
  ASSERT_TRUE(retargeter.ok()) << retargeter.status();
  EXPECT_EQ(retargeter->num_matched_joints(), 3);
  EXPECT_EQ(retargeter->ignored_joints(), std::vector<std::string>{"Tail"});
  EXPECT_DOUBLE_EQ(retargeter->scale(), 2.0);  // (20 + 100 + 50) / (10 + 50 + 25)

  auto direction = [&](const Skeleton& s, int bone) -> Eigen::Vector3d {
    return (s.bone(bone).tail - s.bone(bone).head).normalized();
  };
  auto posed_skeleton = [&](int frame) {
    auto pose = retargeter->PoseAt(frame);
    EXPECT_TRUE(pose.ok()) << pose.status();
    return PoseSkeleton(skeleton, *ComputeBoneTransforms(skeleton, *pose));
  };
  // The BVH's rest pose puts the arm along +X; frame 1 (arm turned 90 degrees about Z, the root
  // turned as well) has the BVH's hand segment along Rz(90) Rx(90) Rz(90) X = +Z.
  const Skeleton rest = posed_skeleton(kBvhRestFrame);
  EXPECT_TRUE(direction(rest, 1).isApprox(Eigen::Vector3d::UnitX(), 1e-12));
  EXPECT_TRUE(direction(rest, 2).isApprox(Eigen::Vector3d::UnitX(), 1e-12));
  const Skeleton moved = posed_skeleton(1);
  auto fk = BvhGlobalTransforms(*bvh, 1);
  const Eigen::Vector3d bvh_arm = ((*fk)[2].translation() - (*fk)[1].translation()).normalized();
  EXPECT_TRUE(direction(moved, 1).isApprox(bvh_arm, 1e-12));
  EXPECT_TRUE(direction(moved, 1).isApprox(Eigen::Vector3d::UnitZ(), 1e-12));
  auto pose = retargeter->PoseAt(1);
  EXPECT_TRUE(pose->root_translation.isApprox(Eigen::Vector3d(2, 4, 6)));

  EXPECT_THAT(retargeter->PoseAt(2).status().message(), HasSubstr("frame 2 out of range [0, 2)"));
  EXPECT_EQ(PoseFromBvhFrame(*bvh, -3, skeleton, options).status().code(),
            absl::StatusCode::kInvalidArgument);
  // Nothing in common: an error, not an identity pose.
  std::vector<Bone> other(1);
  other[0].name = "unrelated";
  other[0].tail = {1, 0, 0};
  EXPECT_THAT(BvhRetargeter::Create(*bvh, *Skeleton::Create(other, {})).status().message(),
              HasSubstr("none of its 4 joints matches a skeleton bone"));
}

TEST(BvhTest, NormalisesNamesButKeepsConnectorPrefixes) {
  EXPECT_EQ(NormalizeBoneName("UpArm_L"), "uparml");
  EXPECT_EQ(NormalizeBoneName("upperarm01.L"), "upperarm01l");
  EXPECT_EQ(NormalizeBoneName("finger1-2.R"), "finger12r");
  EXPECT_EQ(NormalizeBoneName("__Clavicle_L"), "__claviclel");
}

class MakeHumanBvhTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { body_ = testing::SharedMakeHumanTemplate(); }
  static inline const BodyTemplate* body_ = nullptr;
};

double Angle(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

TEST_F(MakeHumanBvhTest, ParsesTheMakeHumanPoses) {
  TRYON_REQUIRE_DATA("makehuman/poses/walk1.bvh");
  auto walk = ReadBvh(testing::DataPath("makehuman/poses/walk1.bvh"));
  ASSERT_TRUE(walk.ok()) << walk.status();
  EXPECT_EQ(walk->joints.size(), 75u);
  EXPECT_EQ(walk->num_channels, 228);
  EXPECT_EQ(walk->num_frames(), 14);
  EXPECT_NEAR(walk->frame_time, 1.0 / 24, 1e-6);
  auto tpose = ReadBvh(testing::DataPath("makehuman/poses/tpose.bvh"));
  ASSERT_TRUE(tpose.ok()) << tpose.status();
  EXPECT_EQ(tpose->joints.size(), 173u);
  EXPECT_EQ(tpose->num_frames(), 1);
}

// walk1.bvh uses a game-engine rig (Root, Spine1, UpArm_L, ...), Z up, in a T-pose rest.
TEST_F(MakeHumanBvhTest, Walk1MovesTheLimbsWhereTheBvhPutsThem) {
  TRYON_REQUIRE_DATA("makehuman/poses/walk1.bvh");
  auto bvh = ReadBvh(testing::DataPath("makehuman/poses/walk1.bvh"));
  ASSERT_TRUE(bvh.ok());
  const Skeleton& skeleton = body_->skeleton;
  auto retargeter = BvhRetargeter::Create(*bvh, skeleton);
  ASSERT_TRUE(retargeter.ok()) << retargeter.status();
  EXPECT_EQ(retargeter->num_matched_joints(), 56);
  ASSERT_EQ(retargeter->ignored_joints().size(), 19u);
  for (const std::string& name : retargeter->ignored_joints()) {
    EXPECT_TRUE(name.rfind("__", 0) == 0 || name.rfind("Tongue", 0) == 0) << name;
  }
  Eigen::Matrix3d z_up_to_y_up;
  z_up_to_y_up << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  EXPECT_EQ(retargeter->axes(), z_up_to_y_up);
  // Decimetres of a slightly different body to mm.
  EXPECT_NEAR(retargeter->scale(), 100.0, 10.0);

  struct Chain {
    const char* joints[3];  // BVH joints: upper, lower, end
    const char* bones[3];   // skeleton bones whose heads are those points
  };
  const std::vector<Chain> chains = {
      {{"UpArm_L", "LoArm_L", "Hand_L"}, {"upperarm01.L", "lowerarm01.L", "wrist.L"}},
      {{"UpArm_R", "LoArm_R", "Hand_R"}, {"upperarm01.R", "lowerarm01.R", "wrist.R"}},
      {{"UpLeg_L", "LoLeg_L", "Foot_L"}, {"upperleg01.L", "lowerleg01.L", "foot.L"}},
      {{"UpLeg_R", "LoLeg_R", "Foot_R"}, {"upperleg01.R", "lowerleg01.R", "foot.R"}},
  };
  const double scale = retargeter->scale();
  double worst_angle = 0.0, worst_wrist = 0.0;
  for (int frame = 0; frame < bvh->num_frames(); ++frame) {
    auto pose = retargeter->PoseAt(frame);
    ASSERT_TRUE(pose.ok()) << pose.status();
    auto transforms = ComputeBoneTransforms(skeleton, *pose);
    ASSERT_TRUE(transforms.ok());
    const Skeleton posed = PoseSkeleton(skeleton, *transforms);
    auto fk = BvhGlobalTransforms(*bvh, frame);
    ASSERT_TRUE(fk.ok());
    for (const Chain& chain : chains) {
      Eigen::Vector3d p[3], q[3];  // BVH (in skeleton axes) and posed skeleton points
      double rest_length[2];
      for (int i = 0; i < 3; ++i) {
        const int j = bvh->FindJoint(chain.joints[i]);
        const int b = skeleton.FindBone(chain.bones[i]);
        ASSERT_GE(j, 0);
        ASSERT_GE(b, 0);
        p[i] = scale * (z_up_to_y_up * (*fk)[j].translation());
        q[i] = posed.bone(b).head;
        if (i > 0) {
          rest_length[i - 1] =
              (skeleton.bone(b).head - skeleton.bone(skeleton.FindBone(chain.bones[i - 1])).head)
                  .norm();
        }
      }
      // Segment directions agree to rounding: each driven bone gets exactly the world rotation that
      // takes its rest segment onto the BVH's, and the bones between (upperarm02, lowerarm02,
      // upperleg02, lowerleg02) follow rigidly, so only floating-point error remains (1e-9 rad).
      for (int s = 0; s < 2; ++s) {
        const double angle = Angle(q[s + 1] - q[s], p[s + 1] - p[s]);
        worst_angle = std::max(worst_angle, angle);
        EXPECT_LT(angle, 1e-9) << chain.bones[s] << " frame " << frame;
      }
      // The end point (wrist, ankle) relative to the upper joint: with the directions equal, the
      // posed end differs from the scaled BVH end only by the two segments' length differences
      // (the skeleton keeps its own proportions), so that sum bounds the distance.
      const double bound = std::abs(rest_length[0] - (p[1] - p[0]).norm()) +
                           std::abs(rest_length[1] - (p[2] - p[1]).norm());
      const double error = ((q[2] - q[0]) - (p[2] - p[0])).norm();
      if (chain.bones[2] == std::string("wrist.L")) worst_wrist = std::max(worst_wrist, error);
      EXPECT_LE(error, bound + 1e-6) << chain.bones[2] << " frame " << frame;
      EXPECT_LT(error, 60.0) << chain.bones[2] << " frame " << frame;
    }
  }
  std::cout << "walk1: worst segment angle " << worst_angle << " rad, worst left-wrist offset "
            << worst_wrist << " mm (proportions)\n";
}

TEST_F(MakeHumanBvhTest, Walk1HandSkinStaysAtThePosedWrist) {
  TRYON_REQUIRE_DATA("makehuman/poses/walk1.bvh");
  auto bvh = ReadBvh(testing::DataPath("makehuman/poses/walk1.bvh"));
  ASSERT_TRUE(bvh.ok());
  const Skeleton& skeleton = body_->skeleton;
  auto result = PoseFromBvhFrame(*bvh, 7, skeleton);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->ignored_joints, 19);
  auto transforms = ComputeBoneTransforms(skeleton, result->pose);
  ASSERT_TRUE(transforms.ok());
  auto posed = SkinPositions(body_->mesh.positions, body_->weights, *transforms);
  ASSERT_TRUE(posed.ok());
  const Skeleton posed_skeleton = PoseSkeleton(skeleton, *transforms);
  // Skin round the wrist weighted to the forearm and wrist bones only: every one of these bones
  // turns about a point that its transform maps to the posed wrist, so a blend of them can only
  // bring a vertex closer to it: distance to the posed wrist <= distance to the rest wrist.
  const int wrist = skeleton.FindBone("wrist.L");
  const std::vector<int> allowed = {skeleton.FindBone("lowerarm01.L"),
                                    skeleton.FindBone("lowerarm02.L"), wrist};
  const Eigen::Vector3d rest_wrist = skeleton.bone(wrist).head;
  const Eigen::Vector3d posed_wrist = posed_skeleton.bone(wrist).head;
  EXPECT_GT((posed_wrist - rest_wrist).norm(), 100.0);  // the arm came down from the A-pose
  int checked = 0;
  const SkinWeights& w = body_->weights;
  for (int v = 0; v < body_->mesh.num_vertices(); ++v) {
    const Eigen::Vector3d p = body_->mesh.positions.row(v).transpose();
    if ((p - rest_wrist).norm() > 30.0) continue;
    bool only_allowed = true;
    for (int k = 0; k < w.max_influences() && w.bones(v, k) >= 0; ++k) {
      only_allowed &= std::find(allowed.begin(), allowed.end(), w.bones(v, k)) != allowed.end();
    }
    if (!only_allowed) continue;
    const Eigen::Vector3d q = posed->row(v).transpose();
    EXPECT_LE((q - posed_wrist).norm(), (p - rest_wrist).norm() + 1e-9) << v;
    ++checked;
  }
  EXPECT_GT(checked, 30);
}

// tpose.bvh is written for the default skeleton itself (same bone names), A-pose rest, one frame
// that raises the arms to a T.
TEST_F(MakeHumanBvhTest, TposeRaisesTheArms) {
  TRYON_REQUIRE_DATA("makehuman/poses/tpose.bvh");
  auto bvh = ReadBvh(testing::DataPath("makehuman/poses/tpose.bvh"));
  ASSERT_TRUE(bvh.ok());
  const Skeleton& skeleton = body_->skeleton;
  auto result = PoseFromBvhFrame(*bvh, 0, skeleton);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->matched_joints, 163);  // every bone
  EXPECT_EQ(result->ignored_joints, 10);   // metatarsal1..5.L/R: not in default.mhskel
  for (const std::string& name : result->ignored) EXPECT_EQ(name.rfind("metatarsal", 0), 0u);
  const Skeleton posed = PoseSkeleton(skeleton, *ComputeBoneTransforms(skeleton, result->pose));
  for (const char* side : {"L", "R"}) {
    const Eigen::Vector3d shoulder =
        posed.bone(posed.FindBone(std::string("upperarm01.") + side)).head;
    const Eigen::Vector3d wrist = posed.bone(posed.FindBone(std::string("wrist.") + side)).head;
    const Eigen::Vector3d rest_shoulder =
        skeleton.bone(skeleton.FindBone(std::string("upperarm01.") + side)).head;
    const Eigen::Vector3d rest_wrist =
        skeleton.bone(skeleton.FindBone(std::string("wrist.") + side)).head;
    const double rest_drop =
        std::asin((rest_shoulder.y() - rest_wrist.y()) / (rest_wrist - rest_shoulder).norm());
    const double drop = std::asin((shoulder.y() - wrist.y()) / (wrist - shoulder).norm());
    std::cout << "tpose: arm " << side << " below horizontal " << drop * 180 / M_PI << " deg (rest "
              << rest_drop * 180 / M_PI << " deg)\n";
    EXPECT_GT(rest_drop, 0.5);  // the A-pose: about 40 degrees down
    EXPECT_LT(std::abs(drop), 0.1);
  }
}

}  // namespace
}  // namespace tryon::body
