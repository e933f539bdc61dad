#pragma once
// Fit quality of a garment on a body: the numbers a fitting job reports and the tests check.
//  - Penetration: vertices inside the body (signed distance < 0), count and share.
//  - Stretch: per edge, current length / rest length (C_R). The share within [1 - tol, 1 + tol],
//    the extremes and percentiles; the paper's stress maps span 60-140%.
//  - Flips: a triangle is flipped when its normal turned by more than 90 degrees relative to the
//    same triangle of a reference configuration (the transferred garment before the relaxation,
//    or C_R when the garment did not change pose), i.e. n_fitted . n_reference < 0. This is the
//    area sign in the reference triangle's frame: it catches folds that turned a triangle inside
//    out, and it does not depend on the body. Degenerate triangles (zero area now or in the
//    reference) are counted apart.
//  - Distance: mean and maximum unsigned distance from garment vertices to the body surface.

#include <cstdint>

#include "absl/status/statusor.h"
#include "core/geometry/triangle_index.h"
#include "core/mesh/tri_mesh.h"

namespace tryon::fitting {

struct FitQualityOptions {
  double stretch_tolerance = 0.1;  // edges within 1 +- this count as "at rest length"
  int threads = 2;
};

struct FitQuality {
  int vertices = 0;
  int inside = 0;  // signed distance < 0
  double inside_share = 0;
  double mean_body_distance = 0;  // mean |signed distance|, body units
  double max_body_distance = 0;

  int edges = 0;
  double stretch_within_share = 0;  // share of edges with ratio in [1 - tol, 1 + tol]
  double stretch_min = 0, stretch_max = 0, stretch_mean = 0;
  double stretch_p05 = 0, stretch_p50 = 0, stretch_p95 = 0;

  int faces = 0;
  int flipped = 0;     // n . n_reference < 0
  int degenerate = 0;  // zero area now or in the reference: not classified
};

// `rest` is C_R (topology and rest lengths), `fitted` and `reference` have rest.num_vertices()
// rows (pass rest.positions as the reference when nothing better is known). `body` may be nullptr
// (distance and penetration fields stay 0). INVALID_ARGUMENT for mismatched sizes or faces out of
// range.
absl::StatusOr<FitQuality> MeasureFitQuality(const mesh::TriMesh& rest,
                                             const mesh::Positions& fitted,
                                             const mesh::Positions& reference,
                                             const geometry::TriangleIndex* body,
                                             const FitQualityOptions& options = {});

}  // namespace tryon::fitting
