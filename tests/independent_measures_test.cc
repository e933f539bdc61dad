// The tests' own measures on shapes whose answers are known in closed form.

#include "tests/independent_measures.h"

#include <cmath>

#include <gtest/gtest.h>

#include "core/geometry/primitives.h"

namespace tryon::testing {
namespace {

TEST(IndependentMeasuresTest, QuantileAndMean) {
  EXPECT_EQ(Quantile({}, 0.5), 0);
  EXPECT_DOUBLE_EQ(Quantile({3, 1, 2, 4}, 0.0), 1);
  EXPECT_DOUBLE_EQ(Quantile({3, 1, 2, 4}, 1.0), 4);
  EXPECT_DOUBLE_EQ(Quantile({3, 1, 2, 4}, 0.5), 2.5);
  EXPECT_DOUBLE_EQ(Mean({1, 2, 6}), 3);
}

TEST(IndependentMeasuresTest, NearestFacingHonoursTheNormalRuleAndTheReach) {
  // Sphere of radius 100 (outward normals). From (60, 0, 0) the nearest point is near (100, 0, 0)
  // on the near side, 40 away; facing -x within cos 0.99 (8 degrees) only the cap round
  // (-100, 0, 0) qualifies, about 160 away.
  const mesh::TriMesh sphere = geometry::MakeSubdividedIcosphere(3, 100.0);
  const SurfaceProbe probe(sphere.positions, sphere.faces);
  const Eigen::Vector3d p(60, 0, 0);
  const SurfaceProbe::Nearest near = probe.NearestFacing(p, Eigen::Vector3d::UnitX(), 0.5, 1e9);
  ASSERT_GE(near.face, 0);
  EXPECT_NEAR(near.distance, 40.0, 1.0);
  EXPECT_GT(near.point.x(), 99.0);
  const SurfaceProbe::Nearest far = probe.NearestFacing(p, -Eigen::Vector3d::UnitX(), 0.99, 1e9);
  ASSERT_GE(far.face, 0);
  EXPECT_NEAR(far.distance, 160.0, 1.0);
  EXPECT_LT(far.point.x(), -98.0);  // within 8 degrees of the -x pole
  EXPECT_NEAR((far.point - p).norm(), far.distance, 1e-9);
  // Out of reach: nothing.
  EXPECT_EQ(probe.NearestFacing(p, -Eigen::Vector3d::UnitX(), 0.99, 100.0).face, -1);
  // No facing rule: the plain nearest point.
  EXPECT_NEAR(probe.NearestFacing(p, Eigen::Vector3d::Zero(), 0.0, 1e9).distance, probe.Distance(p),
              1e-12);
}

TEST(IndependentMeasuresTest, DistanceAndInsideOfASphere) {
  // A geodesic sphere of radius 100: its faces lie between the inradius and 100 from the centre.
  const mesh::TriMesh sphere = geometry::MakeSubdividedIcosphere(3, 100.0);
  const SurfaceProbe probe(sphere.positions, sphere.faces);
  const double centre = probe.Distance(Eigen::Vector3d::Zero());
  EXPECT_GT(centre, 99.0);
  EXPECT_LE(centre, 100.0);
  EXPECT_TRUE(probe.Inside(Eigen::Vector3d::Zero()));
  EXPECT_TRUE(probe.Inside(Eigen::Vector3d(60, -30, 20)));
  // Far outside the grid (a garment a metre away): the distance still counts every cell on the
  // way, and the point is outside.
  EXPECT_NEAR(probe.Distance(Eigen::Vector3d(0, 1000, 0)), 900.0, 1.0);
  EXPECT_NEAR(probe.Distance(Eigen::Vector3d(150, 0, 0)), 50.0, 1.0);
  EXPECT_FALSE(probe.Inside(Eigen::Vector3d(150, 0, 0)));
  EXPECT_FALSE(probe.Inside(Eigen::Vector3d(0, 1000, 0)));
  // A vertex is on the surface.
  EXPECT_NEAR(probe.Distance(sphere.positions.row(7).transpose()), 0.0, 1e-9);

  mesh::Positions points(2, 3);
  points << 0, 0, 0, 0, 300, 0;
  const DistanceSummary s = MeasureAgainstSurface(points, probe);
  EXPECT_EQ(s.count, 2);
  EXPECT_DOUBLE_EQ(s.inside_share, 0.5);
  EXPECT_NEAR(s.max, 200.0, 1.0);
}

TEST(IndependentMeasuresTest, StretchAndFolds) {
  const mesh::TriMesh grid = geometry::MakeGrid(4, 4, 4.0, 4.0);
  mesh::Positions stretched = grid.positions;
  stretched.col(0) *= 1.2;  // every x edge 20% longer, y edges unchanged, diagonals between
  const StretchSummary s = MeasureStretch(grid.positions, stretched, grid.faces);
  EXPECT_EQ(s.edges, 4 * 5 * 2 + 16);
  EXPECT_DOUBLE_EQ(s.max, 1.2);
  EXPECT_DOUBLE_EQ(s.min, 1.0);
  EXPECT_DOUBLE_EQ(s.within_10pct_share, 20.0 / 56.0);  // the y edges only
  EXPECT_EQ(MeasureFolds(grid.positions, grid.faces, 1e-9).folded_faces, 0);
  // One vertex pushed through the sheet's far side: the faces round it turn over.
  mesh::Positions folded = grid.positions;
  folded(6, 0) += 2.0;  // vertex (1, 1) moved past its right neighbour
  const FoldSummary f = MeasureFolds(folded, grid.faces, 1e-9);
  EXPECT_GT(f.folded_faces, 0);
  mesh::Positions flat = grid.positions;
  flat.row(6) = flat.row(7);  // two vertices on one point: degenerate faces
  EXPECT_GT(MeasureFolds(flat, grid.faces, 1e-9).degenerate, 0);
}

TEST(IndependentMeasuresTest, TapeRoundATubeAndTwoLegs) {
  // A 64-gon tube of radius 50: the tape reads the polygon's perimeter at any height.
  const mesh::TriMesh tube = geometry::MakeTube(64, 10, 50.0, 200.0);
  const double polygon = 64 * 2 * 50.0 * std::sin(M_PI / 64);
  const std::vector<TapeLoop> loops = HorizontalSection(tube.positions, tube.faces, 105.0);
  ASSERT_EQ(loops.size(), 1u);
  EXPECT_NEAR(loops[0].perimeter, polygon, 1e-6);
  EXPECT_NEAR(loops[0].centroid.norm(), 0.0, 1e-9);
  EXPECT_NEAR(GirthAround(loops, Eigen::Vector2d::Zero()), polygon, 1e-6);
  EXPECT_EQ(GirthAround(loops, Eigen::Vector2d(80, 0)), 0.0);
  // Two tubes side by side (two legs): two loops, each found round its own centre.
  mesh::TriMesh legs = tube;
  const int n = static_cast<int>(tube.positions.rows());
  legs.positions.conservativeResize(2 * n, 3);
  legs.positions.bottomRows(n) = tube.positions;
  legs.positions.bottomRows(n).col(0).array() += 150.0;
  legs.positions.bottomRows(n).col(1) *= 0.5;  // the second one shorter
  legs.faces.conservativeResize(2 * tube.faces.rows(), 3);
  legs.faces.bottomRows(tube.faces.rows()) = tube.faces.array() + n;
  const std::vector<TapeLoop> both = HorizontalSection(legs.positions, legs.faces, 50.0);
  ASSERT_EQ(both.size(), 2u);
  EXPECT_NEAR(GirthAround(both, Eigen::Vector2d(150, 0)), polygon, 1e-6);
  EXPECT_EQ(HorizontalSection(legs.positions, legs.faces, 150.0).size(), 1u);
  // A tilted plane through the tube's axis at 60 degrees to it: an ellipse whose long axis is
  // 100 / sin(60 deg); the section is the tube's polygon stretched along it.
  const Eigen::Vector3d normal(0, std::cos(M_PI / 6), std::sin(M_PI / 6));
  const std::vector<TapeLoop> tilted =
      PlaneSection(tube.positions, tube.faces, Eigen::Vector3d(0, 100, 0), normal);
  ASSERT_EQ(tilted.size(), 1u);
  const double a = 50.0 / std::cos(M_PI / 6), b = 50.0;
  const double ellipse = M_PI * (3 * (a + b) - std::sqrt((3 * a + b) * (a + 3 * b)));
  EXPECT_NEAR(tilted[0].perimeter, ellipse, 0.01 * ellipse);
  EXPECT_GT(GirthAround(tilted, Eigen::Vector2d::Zero()), 0.0);
}

}  // namespace
}  // namespace tryon::testing
