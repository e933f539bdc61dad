#pragma once
// Body matching: where each vertex of the reference body H_R lands on the target body H_T.
//
// - Shared topology (same vertex count and identical faces: bodies morphed or posed from one
//   template): the direct vertex correspondence.
// - Otherwise, per body part (body_segmentation.h), a cylindrical parameterisation in the spirit
//   of Lee et al. 2013 section 5.4 and CAD'17's (length along bone, angle): each part's axis is the
//   polyline through the centroids of `axis_samples` bands of the Morse function (geodesic
//   distance from the head top), its reference direction the torso's front turned by the
//   smallest rotation taking the torso's up onto the local axis (no twist, the paper's rule).
//   A vertex has (l, phi, rho): l the arc length of its band position along the axis (design-
//   preserving: l / axis length), phi its angle about the axis, rho its distance. A reference
//   vertex's image is the target point at the same (l, phi) with rho interpolated from the
//   `neighbours` nearest target vertices in (l, R cos phi, R sin phi) (R the reference part's mean
//   radius, so angle and length weigh alike: CAD'17's l_a = a C / 360), then snapped to the closest
//   point of the target surface. The torso takes the same parameterisation, its length measured
//   from the armpit line. The paper's torso alignment (E = w1 EC + w2 ES, then Algorithm 1's
//   closest-point refinement) then runs on the whole map (register_bodies, body_registration.h).
// Both bodies in the same units (millimetres for the fitting job).

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "core/fitting/body_part_index.h"
#include "core/fitting/body_registration.h"
#include "core/fitting/body_segmentation.h"
#include "core/mesh/tri_mesh.h"
#include "core/util/cancel_token.h"

namespace tryon::fitting {

enum class MatchMode {
  kSizePreserving,    // l in body units from the part's start: a sleeve keeps its length
  kDesignPreserving,  // l as a fraction of the part's length: a sleeve ends where it ended
};

struct BodyMatchingOptions {
  MatchMode mode = MatchMode::kSizePreserving;
  int axis_samples = 12;             // bands per part along its axis
  int neighbours = 4;                // target vertices interpolated per reference vertex
  bool force_parameterised = false;  // use the parameterisation even for shared topology (tests)
  Eigen::Vector3d front = Eigen::Vector3d::UnitZ();  // the torso's front, both bodies
  // A reference vertex whose nearest target parameter lies farther than this many mean target
  // edge lengths (or past the end of the target part) is not trusted.
  double trust_distance = 4.0;
  // The parts are matched independently, so the map jumps at part borders; the displacement
  // (image - position) of the vertices within `border_rings` rings of a border is then replaced by
  // the harmonic blend of its surroundings (`border_iterations` Jacobi sweeps, everything else
  // fixed: the paper's linear interpolation at borders) and re-snapped to the target surface.
  // Then `smoothing_iterations` sweeps of weight 0.5 over all displacements (the paper's
  // smoothness term E_S) remove the nearest-neighbour jitter.
  int border_rings = 3;
  int border_iterations = 30;
  int smoothing_iterations = 50;
  // Then the whole map is refitted as one smooth displacement field and refined by closest
  // points (body_registration.h): the paper's torso alignment, for every part. Off: the
  // parameterised map, snapped to the surface, as it is.
  bool register_bodies = true;
  BodyRegistrationOptions registration;
};

struct BodyMatch {
  mesh::Positions image;         // per reference vertex, its point on the target body
  std::vector<uint8_t> trusted;  // per reference vertex
  bool shared_topology = false;
};

// True when the two meshes have the same vertex count and identical face lists.
bool SharesTopology(const mesh::TriMesh& a, const mesh::TriMesh& b);

// `target_parts`: the target's part index for target_segmentation when the caller has one (built
// here otherwise).
// INVALID_ARGUMENT naming the body when a segmentation does not fit its body, a part is missing
// on one body, or the bodies' heights differ by more than 3x (units mixed up).
absl::StatusOr<BodyMatch> MatchBodies(const mesh::TriMesh& reference,
                                      const BodySegmentation& reference_segmentation,
                                      const mesh::TriMesh& target,
                                      const BodySegmentation& target_segmentation,
                                      const BodyMatchingOptions& options = {},
                                      const util::CancelToken& cancel = util::NeverCancelled(),
                                      const BodyPartIndex* target_parts = nullptr);

}  // namespace tryon::fitting
