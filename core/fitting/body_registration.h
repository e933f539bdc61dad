#pragma once
// Body registration: a smooth deformation that carries the reference body onto the
// target body, fitted to a rough correspondence and refined by closest points.
//
// This is Lee et al. 2013's torso alignment (section 5.2) generalised to the whole body: their
// energy E = w1 EC + w2 ES fits a translation field to contour correspondences (EC) while keeping
// it smooth (ES), and their Algorithm 1 then refines it by closest points. Here the unknowns are
// the registered positions p, one per reference vertex, minimising
//   E(p) = sum_i w_i |p_i - c_i|^2 + lambda sum_i |(L p)_i - s_i R_i (L x)_i|^2
// with x the reference positions, c_i a point on the target, w_i its weight, L the uniform graph
// Laplacian of the reference, and R_i, s_i the rotation and growth of vertex i's one-ring at the
// current iterate (geometry::LocalRotations; as in Laplacian surface editing). A limb turned about
// its joint and a body of other proportions cost nothing; what the term removes is the part-by-
// part, vertex-by-vertex jitter of the parameterised matching, which a garment hanging several
// centimetres from the skin would amplify into torn triangles. Open-border vertices have no
// bending row (their one-sided Laplacian would pull a cut end back).
//
// Schedule: c starts as the parameterised image (body_matching.h; untrusted vertices weigh
// `untrusted_weight` in the first level, 1 afterwards). Then `levels` levels of lambda, geometric
// from `smoothness_start` to `smoothness_end`, each with `iterations_per_level` iterations: c_i
// becomes the closest point of the target on faces of vertex i's body part (any part within
// `border_rings` rings of a part border), accepted when the target face's normal is within
// `max_normal_angle_degrees` of the vertex's current normal; a rejected vertex keeps c_i = its
// current position (a proximal term that exerts no force at a fixed point), and R_i, s_i are
// refitted. The matrix W + lambda L^T L depends on lambda only: one symbolic analysis, one
// numeric factorisation per level, and every iteration is a solve with three right-hand sides.

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "core/fitting/body_part_index.h"
#include "core/fitting/body_segmentation.h"
#include "core/geometry/triangle_index.h"
#include "core/mesh/tri_mesh.h"
#include "core/util/cancel_token.h"

namespace tryon::fitting {

struct BodyRegistrationOptions {
  // lambda in E(p), per level; dimensionless (L is the uniform Laplacian). 1e3 smooths over
  // about lambda^(1/4) ~ 6 rings.
  double smoothness_start = 1000.0;
  double smoothness_end = 10.0;
  int levels = 3;
  int iterations_per_level = 2;
  double untrusted_weight = 0.01;
  int border_rings = 3;
  double max_normal_angle_degrees = 60.0;
};

struct BodyRegistration {
  mesh::Positions positions;  // per reference vertex, near the target surface
  // Mean distance to the accepted closest point, before each iteration's solve and after the last.
  std::vector<double> mean_distance;
  int rejected = 0;  // vertices without an accepted closest point at the last measurement
  int factorizations = 0;
};

// `initial` holds one point per reference vertex (the rough correspondence), `trusted` a flag per
// vertex (empty = all trusted). `target_parts`: the target's part index for
// target_segmentation when the caller has one (built here otherwise). INVALID_ARGUMENT for sizes
// that do not fit the meshes or bad options.
absl::StatusOr<BodyRegistration> RegisterBody(
    const mesh::TriMesh& reference, const BodySegmentation& reference_segmentation,
    const mesh::TriMesh& target, const BodySegmentation& target_segmentation,
    const mesh::Positions& initial, const std::vector<uint8_t>& trusted,
    const BodyRegistrationOptions& options = {},
    const util::CancelToken& cancel = util::NeverCancelled(),
    const BodyPartIndex* target_parts = nullptr);

}  // namespace tryon::fitting
