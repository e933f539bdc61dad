#pragma once
// Corner correspondence between two aligned panels (paper §5.4, Eq. 3): a source corner s and a
// target corner t cost E(s, t) = -(delta_s . delta_t - |v_s - v_t|^2); pairs that are each
// other's cheapest are kept (mutual best), so corners without a counterpart stay unmatched.

#include <utility>
#include <vector>

#include "core/pattern/pattern.h"

namespace tryon::pattern {

struct CornerSet {
  Points2 positions;   // in the common (aligned) frame
  Points2 laplacians;  // scale-free contour Laplacians (ContourLaplacians), one row a corner
};

struct CornerMatchOptions {
  // Distances are divided by `length_scale` (the caller passes the target panel's bounding-box
  // diagonal) so both terms are dimensionless: the Laplacian term lies in [-0.5, 0.5] for right
  // angles, the distance term is weight * (d / diagonal)^2. In the paper's raw units (mesh
  // Laplacians of edge-length size, distances in cm) the distance term dominates and the
  // Laplacians break near-ties. Weight 4 keeps that order at garment scale: a corner a quarter
  // of the diagonal away costs 0.25, as much as the largest disagreement in kind. On the tees
  // (tee A -> tee B) weights 2 to 16 give the same 24 matched pairs, all on the right
  // specification vertex; 1 matches only 20 and 100 puts 2 of 20 on the wrong one.
  double distance_weight = 4.0;
  // Mutual best pairs farther apart than this (fraction of length_scale) are dropped: a source
  // corner with no true counterpart would otherwise take a far one that happens to be free.
  double max_distance = 0.2;
};

double CornerEnergy(const Eigen::Vector2d& source_position, const Eigen::Vector2d& source_delta,
                    const Eigen::Vector2d& target_position, const Eigen::Vector2d& target_delta,
                    double length_scale, double distance_weight);

// Mutual-best pairs (index into source, index into target), in source order.
std::vector<std::pair<int, int>> MatchCorners(const CornerSet& source, const CornerSet& target,
                                              double length_scale,
                                              const CornerMatchOptions& options = {});

}  // namespace tryon::pattern
