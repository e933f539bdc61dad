#include "core/body/landmark_lift.h"

#include <algorithm>
#include <utility>

#include "core/geometry/vertex_adjacency.h"

namespace tryon::body {

HeightMap::HeightMap(std::vector<HeightKnot> knots, double min_slope) {
  std::sort(knots.begin(), knots.end(),
            [](const HeightKnot& a, const HeightKnot& b) { return a.from < b.from; });
  for (size_t i = 1; i < knots.size(); ++i) {
    if (!(knots[i].from > knots[i - 1].from)) return;  // the identity
  }
  if (knots.size() < 2) return;
  const double s = std::clamp(min_slope, 1e-6, 1.0);
  const size_t last = knots.size() - 1;
  // Forward, each inner knot at least s * gap above the one below; backward, at least s * gap
  // below the one above. With both ends fixed and s <= 1 the second pass keeps the first's bound.
  for (size_t i = 1; i < last; ++i) {
    knots[i].to = std::max(knots[i].to, knots[i - 1].to + s * (knots[i].from - knots[i - 1].from));
  }
  for (size_t i = last - 1; i >= 1; --i) {
    knots[i].to = std::min(knots[i].to, knots[i + 1].to - s * (knots[i + 1].from - knots[i].from));
  }
  knots_ = std::move(knots);
}

double HeightMap::operator()(double y) const {
  if (knots_.empty()) return y;
  if (y <= knots_.front().from) return y + knots_.front().to - knots_.front().from;
  if (y >= knots_.back().from) return y + knots_.back().to - knots_.back().from;
  size_t i = 1;
  while (knots_[i].from < y) ++i;
  const HeightKnot& a = knots_[i - 1];
  const HeightKnot& b = knots_[i];
  const double t = (y - a.from) / (b.from - a.from);
  return a.to + t * (b.to - a.to);
}

LandmarkLift LandmarkLift::Create(const mesh::Triangles& faces, const std::vector<BodyPart>& parts,
                                  int smoothing_passes) {
  LandmarkLift lift;
  const int n = static_cast<int>(parts.size());
  const geometry::VertexAdjacency adjacency = geometry::BuildVertexAdjacency(n, faces);
  auto is_arm = [&](int v) {
    return parts[v] == BodyPart::kLeftArm || parts[v] == BodyPart::kRightArm;
  };
  lift.left_.assign(n, 0.0);
  lift.right_.assign(n, 0.0);
  for (int v = 0; v < n; ++v) {
    if (parts[v] == BodyPart::kLeftArm) lift.left_[v] = 1.0;
    if (parts[v] == BodyPart::kRightArm) lift.right_[v] = 1.0;
    if (!is_arm(v)) continue;
    for (int i = adjacency.offsets[v]; i < adjacency.offsets[v + 1]; ++i) {
      if (is_arm(adjacency.neighbors[i])) continue;
      (parts[v] == BodyPart::kLeftArm ? lift.left_root_ : lift.right_root_).push_back(v);
      break;
    }
  }
  for (std::vector<double>* share : {&lift.left_, &lift.right_}) {
    std::vector<double> next(n);
    for (int pass = 0; pass < smoothing_passes; ++pass) {
      for (int v = 0; v < n; ++v) {
        const int degree = adjacency.degree(v);
        double sum = 0.0;
        for (int i = adjacency.offsets[v]; i < adjacency.offsets[v + 1]; ++i) {
          sum += (*share)[adjacency.neighbors[i]];
        }
        next[v] = degree == 0 ? (*share)[v] : 0.5 * (*share)[v] + 0.5 * sum / degree;
      }
      std::swap(*share, next);
    }
  }
  return lift;
}

mesh::Positions LandmarkLift::Apply(const mesh::Positions& positions, const HeightMap& map) const {
  auto root_shift = [&](const std::vector<int>& root) {
    if (root.empty()) return 0.0;
    double y = 0.0;
    for (int v : root) y += positions(v, 1);
    y /= static_cast<double>(root.size());
    return map(y) - y;
  };
  const double left = root_shift(left_root_), right = root_shift(right_root_);
  mesh::Positions out = positions;
  for (int v = 0; v < static_cast<int>(left_.size()); ++v) {
    const double y = positions(v, 1);
    const double own = 1.0 - left_[v] - right_[v];
    out(v, 1) = y + own * (map(y) - y) + left_[v] * left + right_[v] * right;
  }
  return out;
}

}  // namespace tryon::body
