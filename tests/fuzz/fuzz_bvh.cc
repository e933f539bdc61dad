// ParseBvh (core/body/bvh.h) on arbitrary text, then what an adapt_body job does with a request's
// pose.bvh: forward kinematics (BvhGlobalTransforms) and PoseFromBvhFrame onto the MakeHuman
// skeleton (loaded once from the shared data; a small synthetic skeleton without it), then the
// bone transforms of the pose.
#include <cstdint>
#include <cstdio>
#include <memory>

#include "core/body/bvh.h"
#include "core/body/makehuman_template.h"
#include "core/body/skinning.h"
#include "tests/fuzz/fuzz_common.h"

namespace tryon::fuzz {
namespace {

// Hips -> spine -> head, and an arm: names the game-rig mapping and an exact-name match can find.
body::Skeleton SmallSkeleton() {
  std::vector<body::Joint> joints;
  std::vector<body::Bone> bones;
  const char* names[] = {"Hips", "Spine1", "Head", "UpArm_L"};
  const int parents[] = {-1, 0, 1, 1};
  const double heads[][3] = {{0, 900, 0}, {0, 1100, 0}, {0, 1500, 0}, {150, 1400, 0}};
  const double tails[][3] = {{0, 1100, 0}, {0, 1500, 0}, {0, 1700, 0}, {450, 1400, 0}};
  for (int b = 0; b < 4; ++b) {
    body::Bone bone;
    bone.name = names[b];
    bone.parent = parents[b];
    bone.head = Eigen::Vector3d(heads[b][0], heads[b][1], heads[b][2]);
    bone.tail = Eigen::Vector3d(tails[b][0], tails[b][1], tails[b][2]);
    bones.push_back(bone);
  }
  auto skeleton = body::Skeleton::Create(bones, joints);
  FUZZ_CHECK(skeleton.ok(), skeleton.status().ToString());
  return *skeleton;
}

const body::Skeleton& TheSkeleton() {
  static const body::Skeleton* skeleton = [] {
    auto body = body::LoadMakeHumanTemplate(DataDir() + "/makehuman");
    if (body.ok()) return new body::Skeleton(body->skeleton);
    std::fprintf(stderr, "fuzz_bvh: no MakeHuman template (%s): a small skeleton instead\n",
                 body.status().ToString().c_str());
    return new body::Skeleton(SmallSkeleton());
  }();
  return *skeleton;
}

void Pose(const body::Bvh& bvh, int frame) {
  auto transforms = body::BvhGlobalTransforms(bvh, frame);
  if (!transforms.ok()) {
    CheckRejection(transforms.status());
    return;
  }
  FUZZ_CHECK(transforms->size() == bvh.joints.size(), "one transform per joint");
  auto posed = body::PoseFromBvhFrame(bvh, frame, TheSkeleton());
  if (!posed.ok()) {
    CheckRejection(posed.status());
    return;
  }
  auto bones = body::ComputeBoneTransforms(TheSkeleton(), posed->pose);
  if (!bones.ok()) CheckRejection(bones.status());
}

}  // namespace
}  // namespace tryon::fuzz

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  (void)tryon::fuzz::TheSkeleton();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace tryon;
  auto bvh = body::ParseBvh(fuzz::AsText(data, size), "fuzz");
  if (!bvh.ok()) {
    fuzz::CheckRejection(bvh.status());
    return 0;
  }
  FUZZ_CHECK(bvh->motion.cols() == bvh->num_channels || bvh->num_frames() == 0,
             "motion rows are not num_channels wide");
  fuzz::Pose(*bvh, body::kBvhRestFrame);
  if (bvh->num_frames() > 0) {
    fuzz::Pose(*bvh, 0);
    fuzz::Pose(*bvh, bvh->num_frames() - 1);
  }
  // Out of range: must be refused, not read.
  auto beyond = body::BvhGlobalTransforms(*bvh, bvh->num_frames());
  FUZZ_CHECK(!beyond.ok(), "frame num_frames() accepted");
  return 0;
}
