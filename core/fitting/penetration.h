#pragma once
// Penetration push-out (Lee, Ma and Choi 2013, section 6.1 "simple penetration handling"): every
// garment vertex inside the target body, or outside but closer to its skin than a clearance, is
// moved to the closest point of the body surface plus `clearance` along the closest-point
// direction (from the vertex to that point when inside, from the point to the vertex when
// outside). The closest-point direction, not the vertex normal, is the shortest way out and stays
// sound where the garment's normals are garbage (flipped or stretched triangles after transfer).
// A vertex lying exactly on the surface uses the closest face's normal.
//
// Creases (armpit, crotch, between the legs): the closest skin of a garment vertex squeezed into a
// crease may be the facing part (the arm's inner side for a torso panel vertex). Pushing it there
// sends neighbouring vertices to opposite sides of the crease and flips the triangles between
// them. With garment normals (outward, from the garment's faces) the push goes to the closest skin
// that faces the same way as the garment (face normal . garment normal > 0), as the paper's valid
// side test n(v_C) . n(f_R) > 0 does for segmentation.
//
// The body must be a closed, consistently oriented surface for the inside test
// (geometry::TriangleIndex::SignedDistance); near open borders the sign is a local guess.

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "core/geometry/triangle_index.h"
#include "core/mesh/tri_mesh.h"
#include "core/util/cancel_token.h"

namespace tryon::fitting {

struct PenetrationOptions {
  // Target distance from the skin after the push, in the body's units (mm for MakeHuman bodies):
  // a few mm keeps the garment visibly outside the skin without floating.
  double clearance = 2.0;
  // Vertices deeper than this are left alone and counted in `too_deep` (a garment part transferred
  // onto the wrong limb is not fixed by pushing it out through the nearest skin). +inf: no limit.
  double max_depth = 1e30;
  // Threads for the queries (each vertex is independent).
  int threads = 2;
  // The crease rule above, with the garment's normals from its faces. false: the plain closest
  // skin (a garment whose normals are noise, crumpled by a transfer, is better served by it; see
  // the fit job).
  bool crease_rule = true;
};

struct PenetrationReport {
  int inside_before = 0;           // signed distance < 0
  int below_clearance_before = 0;  // signed distance < clearance (includes inside)
  int moved = 0;                   // vertices pushed
  int too_deep = 0;                // inside deeper than max_depth, left where they were
  int inside_after = 0;            // re-measured after the push
  double max_depth_before = 0;     // deepest penetration (>= 0)
  double max_displacement = 0;     // longest push
};

// +1 when the garment's winding makes its normals point away from the body, -1 when it is wound
// the other way: a vote of the vertices within `near` of the body (a few hundred sampled), each
// comparing its normal with its closest skin face's.
double GarmentOrientation(const geometry::TriangleIndex& body, const mesh::Positions& positions,
                          const mesh::Positions& normals, double near = 50.0);

// geometry::VertexNormals times GarmentOrientation: normals pointing away from the body.
mesh::Positions OutwardGarmentNormals(const geometry::TriangleIndex& body,
                                      const mesh::Triangles& garment_faces,
                                      const mesh::Positions& positions, double near = 50.0);

// Pushes `positions` (garment vertices) out of `body` in place. `movable`, when non-empty (one
// flag per vertex), restricts the push to flagged vertices (the paper moves only unconstrained
// ones); the others are still counted. INVALID_ARGUMENT for a negative or non-finite clearance,
// a wrong-sized `movable` or non-finite positions; CANCELLED/DEADLINE_EXCEEDED from `cancel`.
// `garment_faces` (may be empty: plain closest-point pushes) give the outward normals of the crease
// rule above.
absl::StatusOr<PenetrationReport> PushOutOfBody(
    const geometry::TriangleIndex& body, const mesh::Triangles& garment_faces,
    mesh::Positions& positions, const PenetrationOptions& options = {},
    const std::vector<uint8_t>& movable = {},
    const util::CancelToken& cancel = util::NeverCancelled());

// The position a point at `query` is pushed to so that it lies `clearance` outside the body, and
// whether it needed a push at all (signed distance < clearance). Shared with the cloth relaxation's
// per-iteration collision handling. `signed_distance` receives the distance before the push.
// `garment_normal` (unit, outward; nullptr or zero: none) applies the crease rule above.
// The skin a garment vertex at `query` with outward `garment_normal` rests on: the closest face,
// or by the crease rule the closest face facing the garment's way (within reach). nullptr or a
// zero normal: plain closest point. `hit` receives the chosen surface point and face, `outward`
// the way out there, `crease` (optional) whether the crease rule chose it. Returns the signed
// distance for a plain hit; for a crease hit the lesser of the signed distance and the height over
// the chosen skin (a vertex inside the facing part must be pushed). The push target is always
// hit->point + clearance * outward.
double SkinUnder(const geometry::TriangleIndex& body, const Eigen::Vector3d& query,
                 const Eigen::Vector3d* garment_normal, geometry::TriangleIndex::Hit* hit,
                 Eigen::Vector3d* outward, bool* crease = nullptr);

bool ProjectOutside(const geometry::TriangleIndex& body, const Eigen::Vector3d& query,
                    double clearance, Eigen::Vector3d* projected, double* signed_distance = nullptr,
                    const Eigen::Vector3d* garment_normal = nullptr);

}  // namespace tryon::fitting
