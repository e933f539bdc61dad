#include "core/pattern/contour.h"

#include <algorithm>
#include <cmath>
#include <unordered_map>
#include <utility>

namespace tryon::pattern {

std::vector<std::vector<int>> BoundaryLoops(const Points2& positions,
                                            const mesh::Triangles& faces) {
  // Sort the directed edges by their undirected key; a key seen once is a border edge, kept in
  // its face's direction (a flat sorted array: no per-edge allocation as in a map).
  struct Edge {
    int lo, hi, from, to;
  };
  std::vector<Edge> edges;
  edges.reserve(static_cast<size_t>(faces.rows()) * 3);
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = faces(f, k), b = faces(f, (k + 1) % 3);
      if (a != b) edges.push_back({std::min(a, b), std::max(a, b), a, b});
    }
  }
  std::sort(edges.begin(), edges.end(),
            [](const Edge& x, const Edge& y) { return x.lo != y.lo ? x.lo < y.lo : x.hi < y.hi; });
  std::unordered_map<int, std::vector<int>> outgoing;  // border edges a -> b
  std::unordered_map<int, int> incoming_count;
  std::vector<int> starts;
  for (size_t i = 0; i < edges.size();) {
    size_t j = i + 1;
    while (j < edges.size() && edges[j].lo == edges[i].lo && edges[j].hi == edges[i].hi) ++j;
    if (j == i + 1) {
      outgoing[edges[i].from].push_back(edges[i].to);
      ++incoming_count[edges[i].to];
      starts.push_back(edges[i].from);
    }
    i = j;
  }
  // Chains first start where nothing comes in (open chains), then loops anywhere.
  std::sort(starts.begin(), starts.end());
  starts.erase(std::unique(starts.begin(), starts.end()), starts.end());
  std::stable_partition(starts.begin(), starts.end(),
                        [&](int v) { return incoming_count[v] == 0; });
  std::vector<std::vector<int>> loops;
  for (int start : starts) {
    while (!outgoing[start].empty()) {
      std::vector<int> loop{start};
      int current = start;
      while (true) {
        auto& out = outgoing[current];
        if (out.empty()) break;
        const int next = out.back();
        out.pop_back();
        if (next == start) break;
        loop.push_back(next);
        current = next;
      }
      loops.push_back(std::move(loop));
    }
  }
  std::vector<double> area(loops.size());
  for (size_t i = 0; i < loops.size(); ++i) area[i] = std::abs(LoopSignedArea(positions, loops[i]));
  std::vector<size_t> order(loops.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return area[a] > area[b]; });
  std::vector<std::vector<int>> sorted;
  sorted.reserve(loops.size());
  for (size_t i : order) sorted.push_back(std::move(loops[i]));
  return sorted;
}

std::vector<double> LoopArcLength(const Points2& positions, const std::vector<int>& loop) {
  const size_t n = loop.size();
  std::vector<double> s(n + 1, 0.0);
  for (size_t i = 0; i < n; ++i) {
    s[i + 1] = s[i] + (positions.row(loop[(i + 1) % n]) - positions.row(loop[i])).norm();
  }
  return s;
}

Eigen::Vector2d PointAtArcLength(const Points2& positions, const std::vector<int>& loop,
                                 const std::vector<double>& arc, double s) {
  const size_t n = loop.size();
  const double perimeter = arc[n];
  if (n == 0) return Eigen::Vector2d::Zero();
  if (perimeter <= 0.0) return positions.row(loop[0]).transpose();
  s = std::fmod(s, perimeter);
  if (s < 0) s += perimeter;
  // arc is sorted: the segment [arc[i], arc[i+1]) holds s.
  size_t i = static_cast<size_t>(std::upper_bound(arc.begin(), arc.end(), s) - arc.begin());
  i = std::clamp<size_t>(i, 1, n) - 1;
  const double length = arc[i + 1] - arc[i];
  const double t = length > 0 ? (s - arc[i]) / length : 0.0;
  return ((1.0 - t) * positions.row(loop[i]) + t * positions.row(loop[(i + 1) % n])).transpose();
}

double LoopSignedArea(const Points2& positions, const std::vector<int>& loop) {
  double twice = 0.0;
  const size_t n = loop.size();
  for (size_t i = 0; i < n; ++i) {
    const auto p = positions.row(loop[i]);
    const auto q = positions.row(loop[(i + 1) % n]);
    twice += p(0) * q(1) - p(1) * q(0);
  }
  return 0.5 * twice;
}

}  // namespace tryon::pattern
