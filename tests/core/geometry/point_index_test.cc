#include "core/geometry/point_index.h"

#include <algorithm>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace tryon::geometry {
namespace {

template <int D>
typename PointIndex<D>::Points RandomPoints(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  typename PointIndex<D>::Points p(n, D);
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < D; ++k) p(i, k) = u(rng);
  return p;
}

// Brute-force squared distances from q to every point, for the reference answers.
template <int D>
std::vector<double> SquaredDistances(const typename PointIndex<D>::Points& p,
                                     const typename PointIndex<D>::Point& q) {
  std::vector<double> d(p.rows());
  for (int i = 0; i < p.rows(); ++i) d[i] = (p.row(i).transpose() - q).squaredNorm();
  return d;
}

TEST(PointIndexTest, EmptyIndexAnswersNothing) {
  PointIndex3 index;
  double d2 = 0;
  EXPECT_EQ(index.Nearest(Eigen::Vector3d::Zero(), &d2), -1);
  EXPECT_EQ(d2, std::numeric_limits<double>::infinity());
  EXPECT_TRUE(index.KNearest(Eigen::Vector3d::Zero(), 3).empty());
  EXPECT_TRUE(index.WithinRadius(Eigen::Vector3d::Zero(), 1).empty());
}

TEST(PointIndexTest, NearestMatchesBruteForce3D) {
  const auto points = RandomPoints<3>(2000, 1);
  const PointIndex3 index(points);
  const auto queries = RandomPoints<3>(200, 2);
  for (int q = 0; q < queries.rows(); ++q) {
    const Eigen::Vector3d query = queries.row(q).transpose() * 1.3;
    const auto d = SquaredDistances<3>(points, query);
    double d2 = -1;
    const int got = index.Nearest(query, &d2);
    ASSERT_GE(got, 0);
    EXPECT_DOUBLE_EQ(d2, *std::min_element(d.begin(), d.end()));
    EXPECT_DOUBLE_EQ(d[got], d2);
  }
}

TEST(PointIndexTest, KNearestAndRadiusMatchBruteForce2D) {
  const auto points = RandomPoints<2>(1500, 3);
  const PointIndex2 index(points);
  const Eigen::Vector2d query(0.1, -0.2);
  const auto d = SquaredDistances<2>(points, query);
  std::vector<int> order(points.rows());
  for (int i = 0; i < points.rows(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](int a, int b) { return d[a] < d[b]; });
  const std::vector<int> knn = index.KNearest(query, 10);
  ASSERT_EQ(knn.size(), 10u);
  for (int i = 0; i < 10; ++i) EXPECT_DOUBLE_EQ(d[knn[i]], d[order[i]]) << i;

  std::vector<int> within = index.WithinRadius(query, 0.2);
  std::sort(within.begin(), within.end());
  std::vector<int> expected;
  for (int i = 0; i < points.rows(); ++i)
    if (d[i] <= 0.04) expected.push_back(i);
  EXPECT_EQ(within, expected);
}

TEST(PointIndexTest, NearestIfSkipsRejectedPoints) {
  const auto points = RandomPoints<3>(500, 4);
  const PointIndex3 index(points);
  const Eigen::Vector3d query(0.3, 0.3, 0.3);
  const auto d = SquaredDistances<3>(points, query);
  auto even = [](int i) { return i % 2 == 0; };
  double best = std::numeric_limits<double>::infinity();
  for (int i = 0; i < points.rows(); i += 2) best = std::min(best, d[i]);
  double d2 = 0;
  const int got = index.NearestIf(query, even, &d2);
  EXPECT_EQ(got % 2, 0);
  EXPECT_DOUBLE_EQ(d2, best);
  EXPECT_EQ(index.NearestIf(query, [](int) { return false; }), -1);
}

// Against the brute force "nearest admitted point within r, ties to the lowest index", on an
// integer grid with every point given twice, so that exact ties are everywhere.
TEST(PointIndexTest, NearestWithinIfBreaksTiesByLowestIndex) {
  PointIndex3::Points points(2 * 6 * 6 * 6, 3);
  int n = 0;
  for (int copy = 0; copy < 2; ++copy)
    for (int x = 0; x < 6; ++x)
      for (int y = 0; y < 6; ++y)
        for (int z = 0; z < 6; ++z) points.row(n++) << z, y, x;  // copies: i and i + 216
  const PointIndex3 index(points);
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> half(-2, 12);  // half-integer coordinates: many ties
  int found = 0;
  for (int q = 0; q < 300; ++q) {
    const Eigen::Vector3d query(0.5 * half(rng), 0.5 * half(rng), 0.5 * half(rng));
    const double radius = q % 4 == 0 ? 0.0 : 0.5 * (q % 5);
    auto accept = [&](int i) { return q % 3 != 0 || (i / 3) % 2 == 0; };
    const auto d = SquaredDistances<3>(points, query);
    int want = -1;
    for (int i = 0; i < points.rows(); ++i) {
      if (d[i] <= radius * radius && accept(i) && (want < 0 || d[i] < d[want])) want = i;
    }
    double d2 = -1;
    EXPECT_EQ(index.NearestWithinIf(query, radius, accept, &d2), want) << "query " << q;
    if (want >= 0) {
      EXPECT_EQ(d2, d[want]);
      ++found;
    } else {
      EXPECT_EQ(d2, std::numeric_limits<double>::infinity());
    }
  }
  EXPECT_GT(found, 100);
  EXPECT_EQ(index.NearestWithinIf(Eigen::Vector3d::Zero(), -1.0, nullptr), -1);
  EXPECT_EQ(index.NearestWithinIf(Eigen::Vector3d::Zero(), 0.0, nullptr), 0);
  EXPECT_EQ(PointIndex3().NearestWithinIf(Eigen::Vector3d::Zero(), 1.0, nullptr), -1);
}

TEST(PointIndexTest, CoincidentPointsDoNotRecurseForever) {
  PointIndex3::Points points = PointIndex3::Points::Ones(100, 3);
  const PointIndex3 index(points);
  EXPECT_EQ(index.KNearest(Eigen::Vector3d::Zero(), 100).size(), 100u);
  EXPECT_EQ(index.WithinRadius(Eigen::Vector3d::Ones(), 0).size(), 100u);
}

}  // namespace
}  // namespace tryon::geometry
