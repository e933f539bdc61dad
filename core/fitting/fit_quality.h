#pragma once
// Fit quality of a garment on a body: the numbers a fitting job reports and the tests check.
//  - Penetration: vertices inside the body (signed distance < 0), count and share.
//  - Stretch: per edge, current length / rest length (C_R). The share within [1 - tol, 1 + tol],
//    the extremes and percentiles; the paper's stress maps span 60-140%.
//  - Flips: a triangle is flipped when it is turned over against a neighbour: across an interior
//    edge whose two faces were within 60 degrees of coplanar in C_R, their normals are now more
//    than 120 degrees apart (the surface folds back on itself there). Every turned-over region of
//    a mesh is bordered by such edges, so none is missed, whatever pose the garment took; folds
//    sewn into C_R (sharper than 60 degrees) are not counted.
//  - Turned: a triangle whose normal turned by more than 90 degrees from the same triangle of a
//    reference configuration (n . n_reference < 0; the transferred garment before abnormality
//    resolution). This measures what the resolution changed, not what is wrong: where the
//    transfer itself folded the garment (a loose sleeve across a pose change), unfolding it
//    counts here. Degenerate triangles (zero area now or in the reference) are counted apart.
//  - Distance: mean and maximum unsigned distance from garment vertices to the body surface.

#include <array>
#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "core/geometry/triangle_index.h"
#include "core/mesh/tri_mesh.h"

namespace tryon::fitting {

struct FitQualityOptions {
  double stretch_tolerance = 0.1;  // edges within 1 +- this count as "at rest length"
  // Flips: two faces within acos(fold_rest_cosine) of coplanar at rest whose normals are now
  // further apart than acos(fold_cosine).
  double fold_rest_cosine = 0.5;
  double fold_cosine = -0.5;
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
  int flipped = 0;     // turned over against a neighbour (a fold)
  int turned = 0;      // n . n_reference < 0
  int degenerate = 0;  // zero area now or in the reference: not classified
};

// Per face of `rest`, 1 when it is flipped in `fitted` (see the header): the faces on either side
// of each folded edge. `fitted` has rest.num_vertices() rows (checked by the caller).
std::vector<uint8_t> FlippedFaces(const mesh::TriMesh& rest, const mesh::Positions& fitted,
                                  const FitQualityOptions& options = {});

// The face pairs across interior edges of `rest` that were within acos(fold_rest_cosine) of
// coplanar: what FlippedFaces tests. A caller measuring many configurations of one garment (the
// repair's rounds) finds them once and passes them to the overload below.
std::vector<std::array<int, 2>> FoldCandidates(const mesh::TriMesh& rest,
                                               const FitQualityOptions& options = {});
std::vector<uint8_t> FlippedFaces(const mesh::TriMesh& rest,
                                  const std::vector<std::array<int, 2>>& candidates,
                                  const mesh::Positions& fitted,
                                  const FitQualityOptions& options = {});
// Whether one fold candidate pair (faces of `faces`) is flipped at `fitted`: the test above, for
// a caller that measures a part of the garment (the fold opening's regions).
bool PairFlipped(const mesh::Triangles& faces, const mesh::Positions& fitted,
                 const std::array<int, 2>& pair, const FitQualityOptions& options = {});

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
