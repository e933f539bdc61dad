#pragma once
// Segmentation of a human body mesh into head, torso, two arms and two legs (Lee, Ma, Choi 2013,
// section 4), two ways:
// - SegmentBodyBySkinWeights: when a skeleton and skin weights come with the body, each vertex
//   takes the part of its most weighted bone (bone -> part by the bone's ancestry).
// - SegmentBodyByMorse: the paper's pose-independent Morse function, the geodesic distance from
//   the top of the head (heat method, HeatGeodesicDistance). Sweeping the level sets from the far
//   end (feet, hands) towards the head with a union-find, the four extremity branches that persist
//   longest are the limbs; the two that meet each other are the legs (they meet at the crotch),
//   the other two the arms (they meet the trunk at the armpits); everything nearer the head is the
//   trunk, and the head is the part of it above I_neck, the iso-contour of least perimeter between
//   the head and the armpits (the paper's rule).
// Left and right: the body's left is the side of `up x front` (Y up, facing +Z: left is +X, as in
// MakeHuman and SMPL). Units: the Morse segmentation uses only relative lengths and works on any
// units; DetectBodyUnits tells metres from millimetres.

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "core/body/skeleton.h"
#include "core/body/skinning.h"
#include "core/geometry/vertex_adjacency.h"
#include "core/mesh/tri_mesh.h"
#include "core/util/cancel_token.h"

namespace tryon::fitting {

enum class BodyPart : uint8_t {
  kHead = 0,
  kTorso = 1,
  kLeftArm = 2,
  kRightArm = 3,
  kLeftLeg = 4,
  kRightLeg = 5,
};
inline constexpr int kNumBodyParts = 6;
const char* BodyPartName(BodyPart part);
inline bool IsLimb(BodyPart part) { return part >= BodyPart::kLeftArm; }

struct BodySegmentation {
  std::vector<uint8_t> vertex_part;  // per vertex, a BodyPart
  // Morse function (geodesic distance from head_top) per vertex; empty for the skin-weight method.
  Eigen::VectorXd morse;
  int head_top = -1;
  // Morse levels of the key contours (0 for the skin-weight method).
  double neck_level = 0;
  double armpit_level = 0;  // the lower (farther) of the two armpits
  double crotch_level = 0;
  std::string method;  // "skin_weights" or "morse"

  BodyPart part(int vertex) const { return static_cast<BodyPart>(vertex_part[vertex]); }
  int Count(BodyPart part) const;
};

// Bones (by name) whose subtrees make each part; any other bone is torso. The defaults fit
// MakeHuman's default skeleton (default.mhskel); the neck bones are torso, as below the Morse
// neck (the least-perimeter contour).
struct SkeletonPartBones {
  std::vector<std::string> head = {"head"};
  std::vector<std::string> left_arm = {"upperarm01.L"};
  std::vector<std::string> right_arm = {"upperarm01.R"};
  std::vector<std::string> left_leg = {"upperleg01.L"};
  std::vector<std::string> right_leg = {"upperleg01.R"};
};

// INVALID_ARGUMENT naming the mesh when the weights do not match it or a listed bone is missing.
absl::StatusOr<BodySegmentation> SegmentBodyBySkinWeights(const mesh::TriMesh& body,
                                                          const body::Skeleton& skeleton,
                                                          const body::SkinWeights& weights,
                                                          const SkeletonPartBones& bones = {});

struct HeatGeodesicOptions {
  // t = time_factor * h^2, h the mean edge length. Crane et al. 2013 take factor 1 for accuracy,
  // but then the heat decays like exp(-d / h) and falls under round-off some 40 edges from the
  // source: MakeHuman's toes are ~200 edges from the head top, and with factor 1 its legs came out
  // 40% too short. Factor 100 (decay exp(-d / 10 h)) keeps the whole body representable; it
  // smooths the distance only near the source (sphere test: mean error 0.3% of the half circle).
  double time_factor = 100.0;
};

// Geodesic distance from `source` to every vertex by the heat method (cotangent Laplacian, lumped
// mass; two sparse Cholesky solves). Vertices of other components get +infinity.
// INVALID_ARGUMENT for an empty mesh, a bad source or degenerate geometry.
absl::StatusOr<Eigen::VectorXd> HeatGeodesicDistance(
    const mesh::TriMesh& mesh, int source, const HeatGeodesicOptions& options = {},
    const util::CancelToken& cancel = util::NeverCancelled());

struct MorseSegmentationOptions {
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();
  Eigen::Vector3d front = Eigen::Vector3d::UnitZ();
  int head_top = -1;  // -1: the vertex highest along `up`
  // A branch of the level-set sweep is a limb when it lives longer than this fraction of the
  // largest geodesic distance (fingers, toes, heels, the nose and breasts live shorter: a
  // female macro body's breast branch lives 0.08; legs and arms live 0.24 and 0.4).
  double persistence = 0.15;
  int perimeter_levels = 120;  // iso-contours sampled between head top and armpits for I_neck
  HeatGeodesicOptions heat;
};

// INVALID_ARGUMENT naming the mesh when the body is not one connected piece, or the sweep does not
// find exactly four limbs (arms touching the body, a non-human shape).
absl::StatusOr<BodySegmentation> SegmentBodyByMorse(
    const mesh::TriMesh& body, const MorseSegmentationOptions& options = {},
    const util::CancelToken& cancel = util::NeverCancelled());

enum class BodyUnits { kMetres, kMillimetres };

// Per vertex, its ring distance (0, 1, ..., rings - 1) from the nearest border between two body
// parts, or -1 farther away: the band where part-by-part matches must be blended. Ring 0 holds
// the vertices with a neighbour in another part.
std::vector<int> PartBorderRings(const geometry::VertexAdjacency& adjacency,
                                 const BodySegmentation& segmentation, int rings);

// From the extent along `up`: 0.5-2.6 is metres, 500-2600 millimetres (heights of people from a
// child to the tallest adult); anything else is INVALID_ARGUMENT naming the mesh and the extent.
absl::StatusOr<BodyUnits> DetectBodyUnits(const mesh::TriMesh& body,
                                          const Eigen::Vector3d& up = Eigen::Vector3d::UnitY());

}  // namespace tryon::fitting
