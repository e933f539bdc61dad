#include "core/pattern/corner_matching.h"

#include <limits>

namespace tryon::pattern {

double CornerEnergy(const Eigen::Vector2d& source_position, const Eigen::Vector2d& source_delta,
                    const Eigen::Vector2d& target_position, const Eigen::Vector2d& target_delta,
                    double length_scale, double distance_weight) {
  const double d = (source_position - target_position).norm() / length_scale;
  return -(source_delta.dot(target_delta) - distance_weight * d * d);
}

std::vector<std::pair<int, int>> MatchCorners(const CornerSet& source, const CornerSet& target,
                                              double length_scale,
                                              const CornerMatchOptions& options) {
  const int ns = static_cast<int>(source.positions.rows());
  const int nt = static_cast<int>(target.positions.rows());
  std::vector<std::pair<int, int>> pairs;
  if (ns == 0 || nt == 0 || !(length_scale > 0)) return pairs;
  Eigen::MatrixXd energy(ns, nt);
  for (int i = 0; i < ns; ++i) {
    for (int j = 0; j < nt; ++j) {
      energy(i, j) =
          CornerEnergy(source.positions.row(i).transpose(), source.laplacians.row(i).transpose(),
                       target.positions.row(j).transpose(), target.laplacians.row(j).transpose(),
                       length_scale, options.distance_weight);
    }
  }
  for (int i = 0; i < ns; ++i) {
    Eigen::Index best_t = 0, best_s = 0;
    energy.row(i).minCoeff(&best_t);
    energy.col(best_t).minCoeff(&best_s);
    if (best_s != i) continue;
    const double d = (source.positions.row(i) - target.positions.row(best_t)).norm() / length_scale;
    if (d > options.max_distance) continue;
    pairs.emplace_back(i, static_cast<int>(best_t));
  }
  return pairs;
}

}  // namespace tryon::pattern
