#pragma once
// Dense vertex correspondence between one source panel and one target panel of the same
// meaning (paper §5.3-5.5):
//  1. align the source to the target by scale and translation (the artists draw paired panels in
//     the same orientation): its bounding box onto the target's, per axis by default. UV
//     layouts do not always keep that orientation (the Korosteleva tees turn each panel so its
//     first edge lies along u, which turns the same sleeve differently in two designs), so a
//     small rotation is searched too: the angle whose aligned contour lies closest to the
//     target contour (symmetric mean closest-point distance); max_rotation_degrees = 0 is the
//     paper's plain scale and translation;
//  2. contour loops of both, corners where cos(angle) > -0.8 (corners.h);
//  3. corners matched by Eq. 3, mutual best (corner_matching.h);
//  4. Laplacian deformation of the source contour onto the matched corners, then mutually
//     closest contour vertex pairs between the deformed source contour and the target contour;
//  5. Laplacian deformation of the whole source panel with all contour pairs as constraints
//     (one factorisation per panel);
//  6. mutually closest vertex pairs between the deformed source panel and the target panel;
//     by default border vertices only among border vertices and interior among interior, so a
//     seam or hem vertex never pairs with a vertex just inside the other panel.

#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "core/pattern/corner_matching.h"
#include "core/pattern/corners.h"
#include "core/pattern/laplacian_2d.h"
#include "core/pattern/pattern.h"
#include "core/util/cancel_token.h"

namespace tryon::pattern {

enum class PanelAlignment {
  kBoundingBox,         // per-axis scale: source bbox onto target bbox (default)
  kUniformBoundingBox,  // one scale (the geometric mean of the two axis ratios), bbox centres
  kAreaCentroid,        // one scale sqrt(area ratio), area centroids
};

struct PanelMatchOptions {
  PanelAlignment alignment = PanelAlignment::kBoundingBox;
  double max_rotation_degrees = 30.0;  // search [-30, 30] degrees in 1 degree steps: first
  double rotation_step_degrees = 1.0;  // every 5th step, then the steps next to the best

  CornerOptions corners;
  CornerMatchOptions corner_matching;
  LaplacianDeformOptions contour_deformation;
  // The panel's contour pairs are hard constraints (see laplacian_2d.h): ~7x faster at 100k
  // triangles, and on the tees slightly better (8400 vs 7826 markers, 99.6% vs 99.4% on the
  // same label).
  LaplacianDeformOptions panel_deformation{.hard_constraints = true};
  bool border_to_border = true;  // step 6 as described above; false: all against all
};

using IndexPairs = std::vector<std::pair<int, int>>;  // (source panel vertex, target panel vertex)

// Wall time of MatchPanels' steps, seconds (for benchmarks and job reports).
struct PanelMatchSeconds {
  double align = 0;         // step 1, with the rotation search
  double corners = 0;       // steps 2-3
  double contour = 0;       // step 4
  double panel_deform = 0;  // step 5 (assembly, factorisation, solve)
  double dense = 0;         // step 6
};

struct PanelMatch {
  std::vector<int> source_corners;  // panel vertex indices
  std::vector<int> target_corners;
  IndexPairs corner_pairs;
  IndexPairs contour_pairs;     // including the corner pairs
  IndexPairs vertex_pairs;      // the dense result, one-to-one
  double rotation_degrees = 0;  // the rotation step 1 chose (counter-clockwise)
  Points2 aligned_source;       // source positions after step 1 (target frame)
  Points2 deformed_source;      // after step 5
  PanelMatchSeconds seconds;
};

// The scale-and-translation image of `source` in the frame of `target` (step 1 without the
// rotation search).
Points2 AlignPanel(const Panel& source, const Panel& target, PanelAlignment alignment);

// Step 1 with the rotation search; *rotation_degrees (if given) receives the chosen angle.
Points2 AlignPanelWithRotation(const Panel& source, const Panel& target,
                               const PanelMatchOptions& options,
                               double* rotation_degrees = nullptr);

// INVALID_ARGUMENT (naming both panels) when a panel is degenerate: fewer than 3 vertices, no
// faces, a zero-width or zero-height bounding box or zero area, no boundary; CANCELLED /
// DEADLINE_EXCEEDED from `cancel`.
absl::StatusOr<PanelMatch> MatchPanels(const Panel& source, const Panel& target,
                                       const PanelMatchOptions& options = {},
                                       const util::CancelToken& cancel = util::NeverCancelled());

// INVALID_ARGUMENT naming `pattern_name` and the panel when it is degenerate (see above).
absl::Status ValidatePanel(const Panel& panel, const std::string& pattern_name);

}  // namespace tryon::pattern
