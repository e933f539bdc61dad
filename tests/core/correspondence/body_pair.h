#pragma once
// Real data for marker-mode transfer, built from the MakeHuman body's own parts: two bodies of
// different shape AND different triangulation, with a known semantic correspondence and known
// poses, like Sumner & Popovic's cat -> lion set but with a truth for every target vertex.
// - source: the base body morphed by the female gender target, decimated (CGAL edge collapse,
//   Lindstrom-Turk) from 26,756 to ~14k triangles;
// - target: the male gender target plus larger waist, upper arms and thighs (circumference
//   targets, so the joints keep their meaning), decimated to ~10k triangles;
// - every decimated vertex is located on its shape's full-resolution surface (face and
//   barycentric coordinates of the template), so the skin weights are interpolated there and a
//   source vertex has an exact counterpart on the target (the same template location);
// - markers: 55 source vertices spread by farthest-point sampling, each with the target vertex
//   nearest to its counterpart;
// - poses: four frames of walk1.bvh and the T-pose of tpose.bvh, applied by linear blend skinning
//   to both bodies (each body's own skeleton, SkeletonBinding, the same joint rotations): the
//   source's posed shapes are the input, the target's the truth.
// Vertex parts (torso, arms, legs, head: the bone with the largest weight) let a test report its
// errors per part.

#include <string>
#include <vector>

#include "core/correspondence/marker.h"
#include "core/mesh/tri_mesh.h"

namespace tryon::testing {

enum class BodyPart { kTorso = 0, kArms, kLegs, kHead };
inline constexpr int kNumBodyParts = 4;
const char* BodyPartName(BodyPart part);

struct PosedBodyPair {
  mesh::TriMesh source, target;  // rest shapes, millimetres
  std::vector<correspondence::Marker> markers;
  std::vector<BodyPart> target_part;  // per target vertex
  std::vector<std::string> pose_names;
  std::vector<mesh::Positions> source_poses;  // the input
  std::vector<mesh::Positions> target_poses;  // the truth
  double target_diagonal = 0;                 // bounding-box diagonal of the rest target (mm)
};

// Built once per test binary (about a second); nullptr when the MakeHuman data is missing.
const PosedBodyPair* SharedPosedBodyPair();

}  // namespace tryon::testing
