#include "core/pattern/mutual_closest.h"

#include "core/geometry/point_index.h"

namespace tryon::pattern {

std::vector<std::pair<int, int>> MutualClosestPairs(const Points2& a, const Points2& b) {
  std::vector<std::pair<int, int>> pairs;
  if (a.rows() == 0 || b.rows() == 0) return pairs;
  const geometry::PointIndex<2> index_a(a);
  const geometry::PointIndex<2> index_b(b);
  for (int i = 0; i < static_cast<int>(a.rows()); ++i) {
    double sq = 0.0;
    const int j = index_b.Nearest(Eigen::Vector2d(a.row(i)), &sq);
    if (j < 0) continue;
    if (index_a.Nearest(Eigen::Vector2d(b.row(j)), &sq) == i) pairs.emplace_back(i, j);
  }
  return pairs;
}

}  // namespace tryon::pattern
