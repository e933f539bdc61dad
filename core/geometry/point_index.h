#pragma once
// PointIndex<D>: a k-d tree over a fixed set of 2D or 3D points for nearest-neighbour queries
// (closest-point ICP, dense 2D pattern matching, fitting). Built once in O(N log N); queries are
// const and safe to run from many threads at once. Indices returned are rows of the input matrix.

#include <functional>
#include <vector>

#include <Eigen/Core>

namespace tryon::geometry {

template <int D>
class PointIndex {
  static_assert(D == 2 || D == 3, "PointIndex supports 2D and 3D points");

 public:
  using Point = Eigen::Matrix<double, D, 1>;
  using Points = Eigen::Matrix<double, Eigen::Dynamic, D, Eigen::RowMajor>;

  PointIndex() = default;
  explicit PointIndex(const Points& points);

  int size() const { return static_cast<int>(points_.size()); }
  const Point& point(int i) const { return points_[i]; }

  // The nearest point's index, or -1 when the index is empty. Ties go to either.
  int Nearest(const Point& query, double* squared_distance = nullptr) const;
  // The nearest point whose index `accept` admits (a compatible normal, another component, ...),
  // or -1 when none does. The search prunes by distance, so a selective predicate costs more.
  int NearestIf(const Point& query, const std::function<bool(int)>& accept,
                double* squared_distance = nullptr) const;
  // The nearest point within `radius` (inclusive) whose index `accept` admits (null: any), or -1.
  // Ties go to the lowest index, so the answer does not depend on the tree's layout. The radius
  // bounds the search from the start: the cost is that of the points within reach, however
  // selective the predicate (NearestIf's unbounded search visits every rejected point closer
  // than the answer).
  int NearestWithinIf(const Point& query, double radius, const std::function<bool(int)>& accept,
                      double* squared_distance = nullptr) const;
  // Up to k nearest indices, closest first.
  std::vector<int> KNearest(const Point& query, int k) const;
  // Every index within `radius` (inclusive) of the query, in no particular order.
  std::vector<int> WithinRadius(const Point& query, double radius) const;

 private:
  struct Node {
    int begin = 0, end = 0;  // range in order_ (leaves) or the whole subtree
    int left = -1, right = -1;
    int axis = -1;  // -1 for a leaf
    double split = 0;
  };
  struct Entry {
    Point point;
    int index;
  };
  int Build(int begin, int end, std::vector<Entry>& entries);
  // The one traversal behind every query: depth-first, nearer child first. The visitor says
  // whether a subtree whose half-space lies at squared distance d2 can still matter
  // (`Reaches(d2)`) and sees each point of the leaves reached (`Visit(index, d2)`).
  template <typename Visitor>
  void Traverse(const Point& query, Visitor& visitor) const;

  std::vector<Point> points_;
  std::vector<int> order_;  // point indices, permuted so each node owns a contiguous range
  std::vector<Point> ordered_points_;  // points_[order_[i]]: a leaf reads contiguous memory
  std::vector<Node> nodes_;
};

using PointIndex2 = PointIndex<2>;
using PointIndex3 = PointIndex<3>;

extern template class PointIndex<2>;
extern template class PointIndex<3>;

}  // namespace tryon::geometry
