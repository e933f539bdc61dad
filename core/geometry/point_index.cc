#include "core/geometry/point_index.h"

#include <algorithm>
#include <limits>
#include <queue>
#include <utility>

namespace tryon::geometry {
namespace {

constexpr int kLeafSize = 8;

}  // namespace

template <int D>
PointIndex<D>::PointIndex(const Points& points) {
  points_.resize(points.rows());
  for (int i = 0; i < points.rows(); ++i) points_[i] = points.row(i).transpose();
  // The build permutes (point, index) entries rather than indices into points_: the selection
  // then compares contiguous keys instead of chasing an index per comparison (the same
  // comparisons, so the same tree).
  std::vector<Entry> entries(points_.size());
  for (size_t i = 0; i < points_.size(); ++i) entries[i] = {points_[i], static_cast<int>(i)};
  if (!points_.empty()) {
    nodes_.reserve(2 * points_.size() / kLeafSize + 2);
    Build(0, size(), entries);
  }
  order_.resize(points_.size());
  ordered_points_.resize(points_.size());
  for (size_t i = 0; i < entries.size(); ++i) {
    order_[i] = entries[i].index;
    ordered_points_[i] = entries[i].point;
  }
}

template <int D>
int PointIndex<D>::Build(int begin, int end, std::vector<Entry>& entries) {
  const int id = static_cast<int>(nodes_.size());
  nodes_.push_back(Node{begin, end});
  if (end - begin <= kLeafSize) return id;
  Point lo = entries[begin].point, hi = lo;
  for (int i = begin + 1; i < end; ++i) {
    lo = lo.cwiseMin(entries[i].point);
    hi = hi.cwiseMax(entries[i].point);
  }
  int axis = 0;
  (hi - lo).maxCoeff(&axis);
  if (hi[axis] == lo[axis]) return id;  // all points coincide: keep one leaf
  const int mid = begin + (end - begin) / 2;
  std::nth_element(entries.begin() + begin, entries.begin() + mid, entries.begin() + end,
                   [&](const Entry& a, const Entry& b) { return a.point[axis] < b.point[axis]; });
  const double split = entries[mid].point[axis];
  const int left = Build(begin, mid, entries);
  const int right = Build(mid, end, entries);
  Node& node = nodes_[id];
  node.axis = axis;
  node.split = split;
  node.left = left;
  node.right = right;
  return id;
}

template <int D>
template <typename Visitor>
void PointIndex<D>::Traverse(const Point& query, Visitor& visitor) const {
  if (nodes_.empty()) return;
  // The stack holds (node, squared distance to its half-space); a far child is reached only if
  // its splitting plane is within the visitor's bound.
  std::pair<int, double> stack[128];
  int top = 0;
  stack[top++] = {0, 0.0};
  while (top > 0) {
    const auto [id, plane_d2] = stack[--top];
    if (!visitor.Reaches(plane_d2)) continue;
    const Node& node = nodes_[id];
    if (node.axis < 0) {
      for (int i = node.begin; i < node.end; ++i) {
        visitor.Visit(order_[i], (ordered_points_[i] - query).squaredNorm());
      }
      continue;
    }
    const double delta = query[node.axis] - node.split;
    const int near = delta < 0 ? node.left : node.right;
    const int far = delta < 0 ? node.right : node.left;
    stack[top++] = {far, std::max(plane_d2, delta * delta)};
    stack[top++] = {near, plane_d2};
  }
}

template <int D>
int PointIndex<D>::Nearest(const Point& query, double* squared_distance) const {
  return NearestIf(query, nullptr, squared_distance);
}

template <int D>
int PointIndex<D>::NearestIf(const Point& query, const std::function<bool(int)>& accept,
                             double* squared_distance) const {
  struct {
    const std::function<bool(int)>& accept;
    int best = -1;
    double best_d2 = std::numeric_limits<double>::infinity();
    bool Reaches(double d2) const { return d2 < best_d2; }
    void Visit(int p, double d2) {
      if (d2 < best_d2 && (!accept || accept(p))) {
        best_d2 = d2;
        best = p;
      }
    }
  } visitor{accept};
  Traverse(query, visitor);
  if (squared_distance) *squared_distance = visitor.best_d2;
  return visitor.best;
}

template <int D>
int PointIndex<D>::NearestWithinIf(const Point& query, double radius,
                                   const std::function<bool(int)>& accept,
                                   double* squared_distance) const {
  struct {
    const std::function<bool(int)>& accept;
    int best = -1;
    double best_d2;
    // Inclusive (<=): a subtree or point at exactly the best distance may hold a lower index.
    bool Reaches(double d2) const { return d2 <= best_d2; }
    void Visit(int p, double d2) {
      if (d2 > best_d2 || (d2 == best_d2 && best >= 0 && p > best)) return;
      if (accept && !accept(p)) return;
      best_d2 = d2;
      best = p;
    }
  } visitor{accept, -1, radius >= 0 ? radius * radius : -1.0};
  Traverse(query, visitor);
  const double d2 = visitor.best < 0 ? std::numeric_limits<double>::infinity() : visitor.best_d2;
  if (squared_distance) *squared_distance = d2;
  return visitor.best;
}

template <int D>
std::vector<int> PointIndex<D>::KNearest(const Point& query, int k) const {
  std::vector<int> result;
  if (k <= 0) return result;
  struct {
    int k;
    std::priority_queue<std::pair<double, int>> heap;  // max-heap of the k best so far
    double Bound() const {
      return static_cast<int>(heap.size()) < k ? std::numeric_limits<double>::infinity()
                                               : heap.top().first;
    }
    bool Reaches(double d2) const { return d2 < Bound(); }
    void Visit(int p, double d2) {
      if (d2 >= Bound()) return;
      heap.emplace(d2, p);
      if (static_cast<int>(heap.size()) > k) heap.pop();
    }
  } visitor{k, {}};
  Traverse(query, visitor);
  result.resize(visitor.heap.size());
  for (int i = static_cast<int>(result.size()) - 1; i >= 0; --i) {
    result[i] = visitor.heap.top().second;
    visitor.heap.pop();
  }
  return result;
}

template <int D>
std::vector<int> PointIndex<D>::WithinRadius(const Point& query, double radius) const {
  struct {
    double r2;
    std::vector<int> found;
    bool Reaches(double d2) const { return d2 <= r2; }
    void Visit(int p, double d2) {
      if (d2 <= r2) found.push_back(p);
    }
  } visitor{radius * radius, {}};
  if (!(radius >= 0)) return {};
  Traverse(query, visitor);
  return std::move(visitor.found);
}

template class PointIndex<2>;
template class PointIndex<3>;

}  // namespace tryon::geometry
