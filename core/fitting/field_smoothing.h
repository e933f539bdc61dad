#pragma once
// Translation-field smoothing, the first step of abnormality resolution in Lee, Ma and Choi 2013
// (section 6.1): the transferred garment P is the rest garment C_R moved by a per-vertex
// translation d = P - C_R. Where the garment transfer did not trust its mapping (valid = 0), d is
// re-solved as the smoothest field that agrees with d at the valid vertices: the minimiser of
// the paper's sum over edges |d(v) - d(w)|^2 (Eq. 5) with the valid vertices as constraints,
// i.e. the harmonic interpolation with uniform (graph-Laplacian) weights. The bi-harmonic option
// minimises sum over vertices |L d|^2 instead, which also continues the field's gradient across
// the valid/invalid border (no kink where a large invalid patch starts).
//
// Connected pieces of the garment without any valid vertex have nothing to interpolate from and
// keep their transferred positions (reported in `kept_unconstrained`).

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "core/mesh/tri_mesh.h"
#include "core/util/cancel_token.h"

namespace tryon::fitting {

enum class FieldSmoothness {
  kHarmonic,    // L d = 0 at free vertices (the paper's Eq. 5)
  kBiharmonic,  // L^T L d = 0 at free vertices
};

struct FieldSmoothingOptions {
  FieldSmoothness smoothness = FieldSmoothness::kHarmonic;
};

struct SmoothedField {
  mesh::Positions positions;   // C_R + smoothed d, garment vertex order
  int solved_vertices = 0;     // invalid vertices whose translation was re-solved
  int kept_unconstrained = 0;  // invalid vertices left as transferred (no valid vertex reachable)
};

// `rest` is C_R (its faces define the edge graph), `transferred` is P (rest.num_vertices() x 3),
// `valid` has one entry per vertex (nonzero = trusted). One sparse factorisation solves x, y, z
// together. INVALID_ARGUMENT for mismatched sizes, non-finite input or out-of-range faces;
// CANCELLED/DEADLINE_EXCEEDED from `cancel`.
absl::StatusOr<SmoothedField> SmoothTranslationField(
    const mesh::TriMesh& rest, const mesh::Positions& transferred,
    const std::vector<uint8_t>& valid, const FieldSmoothingOptions& options = {},
    const util::CancelToken& cancel = util::NeverCancelled());

// The paper's validity metric M(v) = sum over edges (v, w) of |d(v) - d(w)|^2 (Eq. 5), per vertex,
// with d = transferred - rest: large where a vertex moved far from its neighbours. Part 1 of the
// fitting flags validity itself; this is for callers that want the paper's criterion
// (valid = M(v) < threshold) on top. INVALID_ARGUMENT as for SmoothTranslationField.
absl::StatusOr<Eigen::VectorXd> TranslationRoughness(const mesh::TriMesh& rest,
                                                     const mesh::Positions& transferred);

}  // namespace tryon::fitting
