#pragma once
// Corners of a panel contour (paper §5.3): a contour vertex is a corner when the cosine of the
// angle between its two contour edges exceeds -0.8 (the angle is below ~143 degrees; a straight
// run has cos = -1). Pattern contours are dense polylines, so the "edges" are measured over an
// arc-length neighbourhood rather than to the next vertex: a slightly noisy or finely sampled
// curve then makes no corners, and of the run of vertices near one corner only the sharpest is
// kept (non-maximum suppression over the same neighbourhood). A corner must be sharp at two
// scales, r and r / 2: a true corner keeps its angle as the scale shrinks while a smooth curve
// flattens (its turning halves), so tight curves do not pass for corners.

#include <vector>

#include <Eigen/Core>

#include "core/pattern/pattern.h"

namespace tryon::pattern {

struct CornerOptions {
  double cos_threshold = -0.8;  // the paper's threshold
  // Half-width r of the neighbourhood, as a fraction of the loop's perimeter (1% = 2.5-4.5 cm on
  // the tees' body panels, ~1 cm on their sleeves): wider than the vertex spacing so noise makes
  // no corners, narrower than half the shortest straight edge (the tees' ~10 cm shoulder seams)
  // so neighbouring corners stay apart.
  double neighbourhood = 0.01;
};

// Corner vertices of the closed loop (indices into positions, in loop order).
std::vector<int> DetectCorners(const Points2& positions, const std::vector<int>& loop,
                               const CornerOptions& options = {});

// The cosine of the contour angle at every loop position, measured as DetectCorners does.
std::vector<double> ContourCosines(const Points2& positions, const std::vector<int>& loop,
                                   double neighbourhood);

// Laplacian coordinate of every loop vertex at the same scale r (neighbourhood * perimeter):
// (v - (p(s - r) + p(s + r)) / 2) / r. Dividing by r makes it scale and resolution independent
// (0 on a straight run, 1/sqrt(2) at a right-angled corner), pointing out of a convex corner and
// into a concave one.
Points2 ContourLaplacians(const Points2& positions, const std::vector<int>& loop,
                          double neighbourhood);

}  // namespace tryon::pattern
