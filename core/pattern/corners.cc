#include "core/pattern/corners.h"

#include <algorithm>
#include <cmath>

#include "core/pattern/contour.h"

namespace tryon::pattern {
namespace {

double Radius(const std::vector<double>& arc, double neighbourhood) {
  return std::max(neighbourhood, 0.0) * arc.back();
}

}  // namespace

std::vector<double> ContourCosines(const Points2& positions, const std::vector<int>& loop,
                                   double neighbourhood) {
  const size_t n = loop.size();
  std::vector<double> cosines(n, -1.0);
  if (n < 3) return cosines;
  const std::vector<double> arc = LoopArcLength(positions, loop);
  const double r = Radius(arc, neighbourhood);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d v = positions.row(loop[i]).transpose();
    // Never closer than the adjacent vertices: with r below the spacing this is the plain angle.
    const double back = std::max(r, arc[i] - (i == 0 ? arc[n] - arc[n - 1] : arc[i - 1]));
    const double ahead = std::max(r, arc[i + 1] - arc[i]);
    const Eigen::Vector2d a = PointAtArcLength(positions, loop, arc, arc[i] - back) - v;
    const Eigen::Vector2d b = PointAtArcLength(positions, loop, arc, arc[i] + ahead) - v;
    const double norms = a.norm() * b.norm();
    cosines[i] = norms > 0 ? a.dot(b) / norms : -1.0;
  }
  return cosines;
}

std::vector<int> DetectCorners(const Points2& positions, const std::vector<int>& loop,
                               const CornerOptions& options) {
  const size_t n = loop.size();
  std::vector<int> corners;
  if (n < 3) return corners;
  const std::vector<double> cosines = ContourCosines(positions, loop, options.neighbourhood);
  const std::vector<double> fine = ContourCosines(positions, loop, 0.5 * options.neighbourhood);
  const std::vector<double> arc = LoopArcLength(positions, loop);
  const double perimeter = arc[n];
  const double r = Radius(arc, options.neighbourhood);
  auto arc_distance = [&](size_t i, size_t j) {
    const double d = std::abs(arc[i] - arc[j]);
    return std::min(d, perimeter - d);
  };
  for (size_t i = 0; i < n; ++i) {
    if (cosines[i] <= options.cos_threshold || fine[i] <= options.cos_threshold) continue;
    // Non-maximum suppression: the sharpest vertex within r; ties go to the earlier index.
    bool is_max = true;
    for (int dir : {-1, 1}) {
      for (size_t step = 1; step < n && is_max; ++step) {
        const size_t j = (i + n + dir * step) % n;
        if (j == i || arc_distance(i, j) > r) break;
        if (cosines[j] > cosines[i] || (cosines[j] == cosines[i] && j < i)) is_max = false;
      }
    }
    if (is_max) corners.push_back(loop[i]);
  }
  return corners;
}

Points2 ContourLaplacians(const Points2& positions, const std::vector<int>& loop,
                          double neighbourhood) {
  const size_t n = loop.size();
  Points2 out = Points2::Zero(static_cast<Eigen::Index>(n), 2);
  if (n < 3) return out;
  const std::vector<double> arc = LoopArcLength(positions, loop);
  const double r = Radius(arc, neighbourhood);
  for (size_t i = 0; i < n; ++i) {
    const double back = std::max(r, arc[i] - (i == 0 ? arc[n] - arc[n - 1] : arc[i - 1]));
    const double ahead = std::max(r, arc[i + 1] - arc[i]);
    const Eigen::Vector2d mid = 0.5 * (PointAtArcLength(positions, loop, arc, arc[i] - back) +
                                       PointAtArcLength(positions, loop, arc, arc[i] + ahead));
    const double scale = 0.5 * (back + ahead);
    out.row(static_cast<Eigen::Index>(i)) =
        (positions.row(loop[i]).transpose() - mid).transpose() / (scale > 0 ? scale : 1.0);
  }
  return out;
}

}  // namespace tryon::pattern
