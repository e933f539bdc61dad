#pragma once
// Fold opening: the last step of abnormality resolution, for the sharp folds that the repair's
// relaxations leave (fit_quality.h's flipped triangles: across an edge that was flat at rest, the
// two faces now turned more than 120 degrees against each other).
//
// Where a transfer crumples loose cloth (a kimono sleeve's underside once the arm is lowered from
// the T-pose), the crumpled sheet is nearly isometric to its rest shape: stretch springs do not
// see a fold, and a weak bending term lets the excess cloth buckle into one-edge creases and
// slivers. Relaxing longer or with stiffer bending only moves them about (the SMPL tee onto
// MakeHuman kept 4 to 40 of them, whatever the weights). This step removes them directly, as
// position-based dynamics does (Mueller, Heidelberger, Hennix and Ratcliff 2007: Gauss-Seidel
// projections of each constraint in turn), on a small region around each group of folds, the
// rest of the garment fixed:
//  - edges at their rest length (equality);
//  - hinges: across every edge that was within 60 degrees of flat at rest, the distance between
//    the two opposite corners stays at least what it is with the two triangles min_hinge_degrees
//    apart (inequality): a fold cannot close beyond that;
//  - triangles: the area signed along the local surface orientation (the mean of the corners'
//    vertex normals) stays at least min_area_share of the rest area (inequality): a sliver turned
//    over by its neighbours is turned back;
//  - the body: each vertex stays `clearance` above the plane of its closest skin (penetration.h's
//    SkinUnder without the crease rule, whose garment normals are noise over a fold; found once
//    per attempt).
// Each region is tried from two starts: as it is, and laid out again from its border
// (patch_layout.h), which unfolds what the projections alone only push about. An attempt is kept
// only when its region then has fewer flipped triangles, no more torn edges (beyond max_stretch
// of their rest length, or below its inverse), no edge longer than the longest before (or
// max_stretch) nor shorter than the shortest before (or half its rest length: cloth buckles), and
// no more vertices inside the body; otherwise the region grows by a ring and is tried again, up
// to max_rings. Each group is tried on its own, so one that cannot be opened does not hold back
// the others; a group that failed is tried again only once something within its reach moved;
// passes repeat over what is left while any attempt was kept. Nothing is ever made worse by
// these measures.

#include <cstdint>

#include "absl/status/statusor.h"
#include "core/geometry/triangle_index.h"
#include "core/mesh/tri_mesh.h"
#include "core/util/cancel_token.h"

namespace tryon::fitting {

struct FoldOpeningOptions {
  // Interior angle a hinge is kept at, at least. Flipped means under 60 degrees; 80 leaves a
  // margin (the SMPL tee onto MakeHuman, its inputs moved by 1 um in 16 runs, while the crease
  // rule still chose the contacts: 70 left 2.5 times as many folds, 90 1.4 times).
  double min_hinge_degrees = 80.0;
  // A triangle keeps at least this share of its rest area, signed along the surface around it.
  double min_area_share = 0.5;
  // Region: the flipped faces' corners grown by `rings` rings, then by one more per failed
  // attempt up to max_rings. A fold at a torn armhole seam of the SMPL tee onto MakeHuman needed
  // 5 rings (before the repair stopped tearing such seams).
  int rings = 1;
  int max_rings = 8;
  // Gauss-Seidel sweeps per attempt: this times (rings + 1), as a projection's effect travels
  // about one ring per sweep. With a fixed 20 sweeps the 5-ring region above did not settle.
  int sweeps_per_ring = 10;
  int max_rounds = 10;       // passes over the remaining folds
  double max_stretch = 1.5;  // tear bound for the acceptance test (as the repair's)
  double clearance = 2.0;    // distance kept from the skin, body units
};

struct FoldOpeningReport {
  int flipped_before = 0;
  int flipped_after = 0;
  int rounds = 0;  // passes over the remaining folds
  int kept = 0;    // regions whose opening was kept
};

// Opens the folds of `positions` (rest.num_vertices() x 3, the garment on `body`) in place.
// `body` may be nullptr (no body constraint). INVALID_ARGUMENT for sizes that do not fit, faces
// out of range (mesh::ValidateStructure), non-finite positions or bad options;
// CANCELLED/DEADLINE_EXCEEDED from `cancel` (checked every pass).
absl::StatusOr<FoldOpeningReport> OpenFolds(
    const mesh::TriMesh& rest, mesh::Positions& positions, const geometry::TriangleIndex* body,
    const FoldOpeningOptions& options = {},
    const util::CancelToken& cancel = util::NeverCancelled());

}  // namespace tryon::fitting
