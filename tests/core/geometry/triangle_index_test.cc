#include "core/geometry/triangle_index.h"

#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>

#include "core/geometry/primitives.h"

namespace tryon::geometry {
namespace {

// Brute force: the closest point over all faces by dense barycentric sampling is too coarse, so
// compare against the index's own per-face routine through single-face indices instead.
double BruteForceSquaredDistance(const mesh::TriMesh& m, const Eigen::Vector3d& q) {
  double best = std::numeric_limits<double>::infinity();
  for (int f = 0; f < m.num_faces(); ++f) {
    mesh::Triangles one(1, 3);
    one.row(0) = m.faces.row(f);
    best = std::min(best, TriangleIndex(m.positions, one).Closest(q).squared_distance);
  }
  return best;
}

TEST(TriangleIndexTest, ClosestPointOnOneTriangleByRegion) {
  mesh::Positions p(3, 3);
  p << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  mesh::Triangles f(1, 3);
  f << 0, 1, 2;
  const TriangleIndex index(p, f);
  // Above the interior: the foot of the perpendicular.
  auto h = index.Closest({0.25, 0.25, 2});
  EXPECT_EQ(h.face, 0);
  EXPECT_NEAR(h.squared_distance, 4, 1e-12);
  EXPECT_NEAR(h.barycentric[1], 0.25, 1e-12);
  EXPECT_NEAR(h.barycentric[2], 0.25, 1e-12);
  // Beyond a corner and beyond an edge.
  h = index.Closest({-1, -1, 0});
  EXPECT_TRUE(h.point.isApprox(Eigen::Vector3d::Zero()));
  EXPECT_NEAR(h.barycentric[0], 1, 1e-12);
  h = index.Closest({0.5, -3, 0});
  EXPECT_TRUE(h.point.isApprox(Eigen::Vector3d(0.5, 0, 0)));
  EXPECT_NEAR(h.barycentric[2], 0, 1e-12);
}

TEST(TriangleIndexTest, ClosestMatchesBruteForceOnATorus) {
  const mesh::TriMesh torus = MakeTorus(24, 12, 3, 1);
  const TriangleIndex index(torus.positions, torus.faces);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-5, 5);
  for (int i = 0; i < 50; ++i) {
    const Eigen::Vector3d q(u(rng), u(rng), u(rng));
    const auto h = index.Closest(q);
    ASSERT_GE(h.face, 0);
    EXPECT_NEAR(h.squared_distance, BruteForceSquaredDistance(torus, q), 1e-9);
    EXPECT_NEAR((h.point - q).squaredNorm(), h.squared_distance, 1e-9);
  }
}

TEST(TriangleIndexTest, SignedDistanceIsNegativeInsideASphere) {
  const mesh::TriMesh sphere = MakeSubdividedIcosphere(3, 1.0);
  const TriangleIndex index(sphere.positions, sphere.faces);
  // Points on rays through vertices, edges and face centres: each feature type of the sign rule.
  const Eigen::Vector3d vertex = sphere.positions.row(0).transpose();
  const Eigen::Vector3d edge_mid =
      0.5 * (sphere.positions.row(sphere.faces(0, 0)) + sphere.positions.row(sphere.faces(0, 1)))
                .transpose();
  const Eigen::Vector3d centre =
      (sphere.positions.row(sphere.faces(5, 0)) + sphere.positions.row(sphere.faces(5, 1)) +
       sphere.positions.row(sphere.faces(5, 2)))
          .transpose() /
      3.0;
  for (const Eigen::Vector3d& dir : {vertex, edge_mid, centre}) {
    const Eigen::Vector3d on = dir;
    EXPECT_LT(index.SignedDistance(on * 0.9), 0);
    EXPECT_GT(index.SignedDistance(on * 1.1), 0);
  }
  EXPECT_NEAR(index.SignedDistance(Eigen::Vector3d::Zero()), -1.0, 0.02);  // inscribed radius
  EXPECT_NEAR(index.SignedDistance(Eigen::Vector3d(0, 3, 0)), 2.0, 0.02);
}

TEST(TriangleIndexTest, ClosestIfHonoursThePredicate) {
  const mesh::TriMesh sphere = MakeSubdividedIcosphere(2, 1.0);
  const TriangleIndex index(sphere.positions, sphere.faces);
  // Only faces whose normal points down: a query above the sphere must land on the lower half.
  const auto h = index.ClosestIf({0, 2, 0}, [&](int f) { return index.face_normal(f).y() < 0; });
  ASSERT_GE(h.face, 0);
  EXPECT_LT(index.face_normal(h.face).y(), 0);
  EXPECT_EQ(index.ClosestIf({0, 2, 0}, [](int) { return false; }).face, -1);
}

TEST(TriangleIndexTest, EmptyAndOutOfRangeFacesAreHarmless) {
  mesh::Positions p(3, 3);
  p << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  mesh::Triangles f(1, 3);
  f << 0, 1, 7;
  const TriangleIndex index(p, f);
  EXPECT_EQ(index.num_faces(), 0);
  EXPECT_EQ(index.Closest({0, 0, 0}).face, -1);
  EXPECT_EQ(index.SignedDistance({0, 0, 0}), std::numeric_limits<double>::infinity());
}

}  // namespace
}  // namespace tryon::geometry
