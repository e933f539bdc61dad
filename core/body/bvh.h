#pragma once
// BVH (Biovision hierarchy) motion files, and posing a Skeleton from one of their frames.
//
// Parsing (ParseBvh): HIERARCHY with one or more ROOT blocks; JOINT and `End Site` blocks nest;
// every joint has an OFFSET and optionally CHANNELS n followed by n of X/Y/Z position/rotation in
// any order (case-insensitive, each at most once); names are the rest of the ROOT/JOINT line.
// Then MOTION, `Frames: N`, `Frame Time: t` and N rows, one per line, of as many numbers as all
// joints have channels together. Braces may stand on their own lines or end the header line.
// Every error is INVALID_ARGUMENT "bvh '<name>': line N: ..."; never a crash.
//
// Forward kinematics (the usual reading of BVH): a joint's local transform is
//   Translation(OFFSET + (its X/Y/Z position channels, 0 where absent)) * R
// where R is the product of its rotation channels in the order listed, each about the named axis
// of the parent's frame by the value in degrees (`Zrotation Xrotation Yrotation` -> Rz * Rx * Ry);
// the global transform is the parent's times the local one. In the rest pose (no channels) every
// joint has the identity rotation, so a frame's global rotations are relative to the BVH rest pose.
//
// Posing a skeleton (BvhRetargeter / PoseFromBvhFrame) — see the comment on BvhRetargeter.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/body/skeleton.h"
#include "core/body/skinning.h"

namespace tryon::body {

enum class BvhChannel : uint8_t {
  kXposition,
  kYposition,
  kZposition,
  kXrotation,
  kYrotation,
  kZrotation
};

struct BvhJoint {
  std::string name;
  int parent = -1;  // index into Bvh::joints, -1 for a root
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  std::vector<BvhChannel> channels;
  int first_channel = 0;  // column of its first channel in a motion row
  bool has_end_site = false;
  Eigen::Vector3d end_site = Eigen::Vector3d::Zero();  // the End Site's OFFSET
  int line = 0;                                        // line of its ROOT/JOINT statement
};

struct Bvh {
  std::string name;
  std::vector<BvhJoint> joints;  // file order: every parent before its children
  int num_channels = 0;
  double frame_time = 0.0;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>
      motion;  // frames x channels

  int num_frames() const { return static_cast<int>(motion.rows()); }
  int FindJoint(std::string_view name) const;  // index or -1
};

absl::StatusOr<Bvh> ParseBvh(std::string_view text, std::string name);
// NOT_FOUND when the file cannot be opened; the Bvh is named after the path.
absl::StatusOr<Bvh> ReadBvh(const std::string& path);

// Pass as `frame` for the rest pose (offsets only).
inline constexpr int kBvhRestFrame = -1;

// Global transform of every joint at `frame` (0-based) or kBvhRestFrame; the joint's position is
// its translation. INVALID_ARGUMENT when the frame is out of range.
absl::StatusOr<std::vector<Eigen::Isometry3d, Eigen::aligned_allocator<Eigen::Isometry3d>>>
BvhGlobalTransforms(const Bvh& bvh, int frame);

// One entry of a BVH-joint -> skeleton-bone table.
struct BvhBoneMapping {
  std::string bvh_joint;           // matched after NormalizeBoneName
  std::vector<std::string> bones;  // skeleton bones this joint drives (usually one)
  // Whether the rest-pose difference of these bones is measured from their segments (see
  // BvhRetargeter). false: they take the alignment of their nearest mapped ancestor, for joints
  // whose position in the BVH does not correspond to the bone's head (a pivot placed elsewhere).
  bool align = true;
};

// Lower case with the separators '_', '.', '-' and blanks removed, except leading ones:
// "UpArm_L" -> "uparml", "upperarm01.L" -> "upperarm01l", but "__Clavicle_L" -> "__claviclel"
// (MakeHuman's game rigs mark zero-length connector joints with a leading "__"; they must not
// take the bone of the joint they lead to).
std::string NormalizeBoneName(std::string_view name);

// The table from the joint names of MakeHuman's game-engine style BVH rigs (poses/walk1.bvh:
// Root, Hips, Spine1..3, Neck, Head, Clavicle_L, UpArm_L, LoArm_L, Hand_L, Thumb1_L.., Index..,
// Middle.., Ring.., Pinky.., UpLeg_L, LoLeg_L, Foot_L, Toe_L, Jaw, Eye_L and _R mirrors) to the
// bones of MakeHuman's default.mhskel. Chosen by matching the rest positions joint by joint (in
// units of the body height): each BVH joint goes to the default-skeleton bone whose head sits at
// the same place and which continues the same chain. The default skeleton has more bones than
// such a rig (spine05/04, shoulder01, upperarm02, lowerarm02, upperleg02, lowerleg02, metacarpals,
// neck02/03, the face); those get no rotation of their own and move with their parent:
//   Root->root  Spine1->spine03  Spine2->spine02  Spine3->spine01  Neck->neck01  Head->head
//   Hips->pelvis.L+pelvis.R (align=false: the rig's Hips pivot sits at navel height, above the
//   pelvis heads)  Clavicle->clavicle  UpArm->upperarm01  LoArm->lowerarm01  Hand->wrist
//   Thumb1..3->finger1-1..3  Index->finger2  Middle->finger3  Ring->finger4  Pinky->finger5
//   UpLeg->upperleg01  LoLeg->lowerleg01  Foot->foot  Toe->toe1-1..toe5-1
//   Jaw->jaw, Eye->eye (align=false)
// Unmatched (ignored and counted): the zero-length connector joints "__*" (their rotation still
// reaches the mapped joints below them through the BVH's forward kinematics) and Tongue1..3.
const std::vector<BvhBoneMapping>& MakeHumanGameRigMapping();

struct BvhRetargetOptions {
  // Looked up before MakeHumanGameRigMapping() (which is always consulted after these).
  std::vector<BvhBoneMapping> mapping;
  // Rotation taking BVH axes to the skeleton's; by default detected (see BvhRetargeter).
  std::optional<Eigen::Matrix3d> axes;
  // Move the skeleton root by the BVH root's position channels (scaled).
  bool root_translation = true;
};

// Poses a Skeleton from BVH frames.
//
// Matching: each BVH joint is matched to skeleton bones by (1) a bone of exactly its name (so a
// BVH exported from the skeleton itself, like poses/tpose.bvh, maps one to one), else (2) an entry
// of options.mapping or MakeHumanGameRigMapping() whose normalised name equals the joint's, else
// (3) the one bone whose normalised name equals it. A bone is driven by at most one joint (the
// first in BVH order). Joints without a counterpart are ignored and counted.
//
// Rest-pose difference: a BVH's rotations are relative to ITS rest pose (walk1.bvh: a T-pose,
// Z up, decimetres), the skeleton's rest is another (MakeHuman: an A-pose with bent elbows, Y up,
// mm). For each driven bone b we compute once an alignment rotation A_b that turns the skeleton's
// rest bone into the BVH's rest pose, then at a frame give b the world rotation
//   R_b = C * G_j * C^T * A_b          (G_j: global rotation of b's BVH joint j at the frame)
// so b's segments point where the BVH's do, whatever the two rest poses. A_b is found from the
// segments leaving b: for every nearest driven descendant bone c (driven by BVH joint k, itself a
// descendant of j) the skeleton segment head(c) - head(b) and the BVH rest segment pos(k) -
// pos(j); with no such c, the bone's own head -> tail against j's End Site. A_b is the best
// rotation (Wahba, length-weighted) taking the segments, already turned by the alignment of b's
// nearest driven ancestor, onto C times the BVH segments, composed with that ancestor alignment;
// when the segments are all parallel (one child: a limb chain) it is the smallest such rotation,
// so the bone keeps the twist it inherits. Bones with align=false or without segments take their
// ancestor's alignment. Bones no joint drives get the identity relative to their parent.
// Each bone's local rotation is then R_parent^T * R_b (skinning.h's convention).
//
// Axes C: unless given, the one of the 24 axis-aligned rotations that best maps the BVH rest
// segments onto the skeleton's (Z-up files get Z -> Y, Y -> -Z). Scale: the skeleton's total
// segment length over the BVH's; the root translation is scale * C * (the BVH root's position
// channels), i.e. its displacement from the rest pose. Position channels of other joints are
// ignored (the skeleton's bone lengths stay).
class BvhRetargeter {
 public:
  // INVALID_ARGUMENT when no BVH joint matches a bone or the skeleton has no bones.
  static absl::StatusOr<BvhRetargeter> Create(const Bvh& bvh, const Skeleton& skeleton,
                                              const BvhRetargetOptions& options = {});

  // The pose at `frame` (0-based); INVALID_ARGUMENT when out of range (kBvhRestFrame gives the
  // BVH's rest pose).
  absl::StatusOr<Pose> PoseAt(int frame) const;

  struct Match {
    int bvh_joint = -1;
    int bone = -1;
    bool aligned = false;  // A_b measured from segments (else inherited)
  };
  const std::vector<Match>& matches() const { return matches_; }
  int num_matched_joints() const { return num_matched_joints_; }
  const std::vector<std::string>& ignored_joints() const { return ignored_; }
  const Eigen::Matrix3d& axes() const { return axes_; }
  double scale() const { return scale_; }
  const std::vector<Eigen::Matrix3d>& alignments() const { return alignment_; }  // per bone
  const Bvh& bvh() const { return bvh_; }

 private:
  Bvh bvh_;
  Skeleton skeleton_;
  std::vector<Match> matches_;
  std::vector<int> joint_of_bone_;  // BVH joint driving each bone, or -1
  std::vector<Eigen::Matrix3d> alignment_;
  int num_matched_joints_ = 0;
  std::vector<std::string> ignored_;
  Eigen::Matrix3d axes_ = Eigen::Matrix3d::Identity();
  double scale_ = 1.0;
  bool root_translation_ = true;
};

struct BvhPoseResult {
  Pose pose;
  int matched_joints = 0;
  int ignored_joints = 0;  // BVH joints without a counterpart
  std::vector<std::string> ignored;
  double scale = 1.0;
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();
};

// BvhRetargeter::Create(bvh, skeleton, options) then PoseAt(frame), for one frame.
absl::StatusOr<BvhPoseResult> PoseFromBvhFrame(const Bvh& bvh, int frame, const Skeleton& skeleton,
                                               const BvhRetargetOptions& options = {});

}  // namespace tryon::body
