#pragma once
// Contour refinement (the paper's §3.4): a body of a template's topology is refined so that its
// front and side silhouettes have given widths at given heights.
//
// A silhouette level is a height above the floor (the body's lowest vertex) with two widths, as a
// depth camera sees the standing body from the front and from the side:
//   front width  the left-right extent (x) of the body's horizontal section at that height,
//   side width   its front-back extent (z).
// Which parts the section covers (SilhouetteRegion): every vertex the region shows, i.e. for a
// MakeHuman body everything but the arms and hands (which hang beside the torso in the A-pose and
// which a camera's silhouette separates from it): at torso heights the torso; below the crotch
// the two legs as a pair, so the front width runs from the outer edge of one thigh to the outer
// edge of the other (gap included) and the side width is the depth of the pair (the legs overlap
// in the side view).
//
// Refinement: each level asks for an anisotropic scale (s_x, s_z) of its section (front / side
// ratio): at torso levels about the section's centre (of its x and z extents), at leg levels each
// leg about its own centre (s_x then solves W = gap + s_x (w_left + w_right) / 2: thicker thighs
// do not move the legs apart; the two centres blend over 1% of the height across the crotch's x
// so the body does not tear there). Scales and centres are interpolated linearly in height
// between levels; beyond the outer levels the scales fade to 1 over `fade`, and the region's
// weight (smoothed over the mesh, so the torso's scale blends into the armpits) turns them off
// on the arms. Every vertex is moved by its height's map: the section-scaled body x~. Then the
// body is rebuilt with the adaptation's ring-constrained Laplacian (laplacian_system.h,
// prefactored, never refactored here): delta' = L x~, the girth rings' points at their place on
// x~, the input body as the (weak) anchors. The widths of the result are measured and the scales
// corrected by Newton steps (each width's derivative in its scale taken on the input body) until
// every width is within the tolerance or the rounds run out; each round is one solve (three
// back-substitutions). With every ratio 1 this gives the body back exactly.
//
// Why not the girth step's recipe (delta' = the body's L x scaled per vertex by diag(s_x, 1, s_z),
// the rings scaled about their centres): the rings, all but hard constraints, then decide the
// shape between them, and a level between two rings hardly moves: on the real-data test's seven
// levels (tests/core/body/contour_refinement_test.cc) the worst width error went from 31 mm only
// to 21 mm in 8 rounds, a level 60 mm below the waist ring not moving towards its target at all;
// with delta' = L x~ all seven are met within 0.2 mm in 3 rounds.
//
// Differences from the paper: it constrains the points of four contour lines (left/right at the
// waist's widest z, front/back in the mid-sagittal plane) between the under-breast and the hip
// planes by offsets of half the width difference, and re-solves on the trunk and thighs only.
// Here any number of levels from the knee to the neck's base, widths only (the paper's side
// contour measures the front and the back apart, from the skeleton), the sections scaled
// directly with the girth rings as the constraints (so the adaptation's factorization serves),
// and a per-level Newton correction so the widths are met.

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "core/body/laplacian_system.h"
#include "core/mesh/tri_mesh.h"
#include "core/util/cancel_token.h"

namespace tryon::body {

// One level of a silhouette, as a request gives it.
struct SilhouetteLevel {
  std::string name;          // a named level (BodyAdapter::SilhouetteLevelNames()), or ""
  double height = 0.0;       // mm above the floor (used when `name` is empty)
  double front_width = 0.0;  // mm, left-right
  double side_width = 0.0;   // mm, front-back
};

// The silhouette of a body at one height.
struct SilhouetteWidth {
  double height = 0.0;  // mm above the floor
  double front_width = 0.0;
  double side_width = 0.0;
  bool legs = false;  // below the crotch: the two legs as a pair
};

// What of a body its silhouette shows.
struct SilhouetteRegion {
  std::vector<uint8_t> shown;  // per vertex: 1 = part of the silhouette (a section uses the
                               // triangles whose three vertices are shown)
  int crotch_vertex = -1;      // below its height a section is the two legs, split at its x;
                               // -1 = the region has no legs
};

// The front and side widths of `positions` at each height above its floor. INVALID_ARGUMENT for
// sizes that do not fit, a height that is not finite, or a plane that cuts no shown triangle.
absl::StatusOr<std::vector<SilhouetteWidth>> MeasureSilhouette(const mesh::Positions& positions,
                                                               const mesh::Triangles& faces,
                                                               const SilhouetteRegion& region,
                                                               const std::vector<double>& heights);

struct ContourRefinementOptions {
  int max_iterations = 8;  // solves (each a Newton step on the level scales)
  double tolerance = 0.5;  // mm: stop once every width is this close
  double fade = 0.06;      // x body height: the scales reach 1 this far beyond the outer levels
  double min_ratio = 0.6;  // accepted target / current width (a silhouette in other units, of
  double max_ratio = 1.6;  // another person or with the arms in it is refused)
  double min_separation = 0.01;  // x body height between two levels
  int smoothing_passes = 20;     // of the region's weight over the mesh
};

struct ContourRefinement {
  mesh::Positions positions;            // the refined body
  std::vector<SilhouetteWidth> target;  // the levels (heights resolved), by increasing height
  std::vector<SilhouetteWidth> before;  // measured on the input body
  std::vector<SilhouetteWidth> after;   // measured on the result
  // Largest and root-mean-square |measured - target| over the levels' front and side widths.
  double max_error_before = 0.0, max_error_after = 0.0;
  double rms_error_before = 0.0, rms_error_after = 0.0;
  int iterations = 0;  // solves
};

class ContourRefiner {
 public:
  // INVALID_ARGUMENT when the region or the faces do not fit the system, or for bad options.
  static absl::StatusOr<ContourRefiner> Create(
      std::shared_ptr<const RingConstrainedLaplacian> system, const mesh::Triangles& faces,
      SilhouetteRegion region, const ContourRefinementOptions& options = {});

  // Refines `body` (the system's topology) to the levels' widths (their `height`; names are only
  // quoted in messages). INVALID_ARGUMENT naming the level for a width that is not finite and
  // positive, a height outside the body, two levels closer than min_separation, a plane that
  // misses the region or a ratio outside [min_ratio, max_ratio]; CANCELLED / DEADLINE_EXCEEDED
  // from `cancel`. No levels: the body as it is. Thread-safe.
  absl::StatusOr<ContourRefinement> Refine(
      const mesh::Positions& body, std::vector<SilhouetteLevel> levels,
      const util::CancelToken& cancel = util::NeverCancelled()) const;

  const SilhouetteRegion& region() const { return region_; }
  const ContourRefinementOptions& options() const { return options_; }

 private:
  ContourRefiner() = default;

  std::shared_ptr<const RingConstrainedLaplacian> system_;
  mesh::Triangles faces_;
  SilhouetteRegion region_;
  ContourRefinementOptions options_;
  std::vector<double> weight_;  // per vertex: the region smoothed over the mesh
};

}  // namespace tryon::body
