#include "core/fitting/fit_quality.h"

#include <cmath>

#include <gtest/gtest.h>

#include "core/geometry/primitives.h"
#include "core/geometry/triangle_index.h"

namespace tryon::fitting {
namespace {

mesh::TriMesh RightTriangle() {
  mesh::TriMesh m;
  m.name = "triangle";
  m.positions.resize(3, 3);
  m.positions << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  m.faces.resize(1, 3);
  m.faces << 0, 1, 2;
  return m;
}

TEST(FitQualityTest, StretchStatisticsOfKnownEdges) {
  const mesh::TriMesh rest = RightTriangle();
  mesh::Positions fitted = rest.positions;
  fitted(1, 0) = 2.0;  // edges: 0-1 doubled, 0-2 kept, 1-2 from sqrt 2 to sqrt 5
  auto q = MeasureFitQuality(rest, fitted, rest.positions, nullptr);
  ASSERT_TRUE(q.ok()) << q.status();
  EXPECT_EQ(q->edges, 3);
  EXPECT_DOUBLE_EQ(q->stretch_min, 1.0);
  EXPECT_DOUBLE_EQ(q->stretch_max, 2.0);
  EXPECT_DOUBLE_EQ(q->stretch_p50, std::sqrt(5.0 / 2.0));
  EXPECT_NEAR(q->stretch_mean, (1.0 + 2.0 + std::sqrt(2.5)) / 3.0, 1e-12);
  EXPECT_DOUBLE_EQ(q->stretch_within_share, 1.0 / 3.0);
  EXPECT_EQ(q->flipped, 0);
  EXPECT_EQ(q->inside, 0);
}

TEST(FitQualityTest, FlippedTriangleIsDetected) {
  // A grid with one interior vertex pushed across its neighbours folds the triangles around it.
  const mesh::TriMesh rest = geometry::MakeGrid(4, 4, 4.0, 4.0);
  mesh::Positions fitted = rest.positions;
  auto q0 = MeasureFitQuality(rest, fitted, rest.positions, nullptr);
  ASSERT_TRUE(q0.ok());
  EXPECT_EQ(q0->flipped, 0);
  fitted.row(6) << 2.6, 1.0, 0.0;  // vertex (1, 1) moved past (2, 1)
  auto q1 = MeasureFitQuality(rest, fitted, rest.positions, nullptr);
  ASSERT_TRUE(q1.ok());
  EXPECT_GT(q1->flipped, 0);
  EXPECT_GT(q1->turned, 0);
  EXPECT_EQ(q1->degenerate, 0);
  // A rigid rotation by 180 degrees about X turns every normal: nothing is flipped against its
  // neighbours; measured against the rotated reference nothing turned, against the rest all did.
  const Eigen::Matrix3d r = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).matrix();
  const mesh::Positions rotated = rest.positions * r.transpose();
  auto q2 = MeasureFitQuality(rest, rotated, rotated, nullptr);
  auto q3 = MeasureFitQuality(rest, rotated, rest.positions, nullptr);
  ASSERT_TRUE(q2.ok() && q3.ok());
  EXPECT_EQ(q2->flipped, 0);
  EXPECT_EQ(q3->flipped, 0);
  EXPECT_EQ(q2->turned, 0);
  EXPECT_EQ(q3->turned, rest.num_faces());
}

// The grid folded about the line x = 2 by `degrees` (0: flat).
mesh::Positions FoldedGrid(const mesh::TriMesh& grid, double degrees) {
  mesh::Positions p = grid.positions;
  const double a = degrees * M_PI / 180.0;
  for (int v = 0; v < p.rows(); ++v) {
    const double d = p(v, 0) - 2.0;
    if (d > 0) p.row(v) << 2.0 + d * std::cos(a), p(v, 1), d * std::sin(a);
  }
  return p;
}

// A fold counts as flipped past 120 degrees (the faces on both sides of its 4 edges), not at 90;
// a fold already in the rest garment (a pressed pleat) never counts.
TEST(FitQualityTest, FlipsAreFoldsAgainstANeighbour) {
  const mesh::TriMesh rest = geometry::MakeGrid(4, 4, 4.0, 4.0);
  auto flipped = [&](const mesh::TriMesh& r, const mesh::Positions& fitted) {
    auto q = MeasureFitQuality(r, fitted, fitted, nullptr);
    EXPECT_TRUE(q.ok());
    return q.ok() ? q->flipped : -1;
  };
  EXPECT_EQ(flipped(rest, FoldedGrid(rest, 90)), 0);
  EXPECT_EQ(flipped(rest, FoldedGrid(rest, 170)), 8);
  int on_fold = 0;
  for (uint8_t f : FlippedFaces(rest, FoldedGrid(rest, 170))) on_fold += f;
  EXPECT_EQ(on_fold, 8);
  mesh::TriMesh pleat = rest;
  pleat.positions = FoldedGrid(rest, 170);
  EXPECT_EQ(flipped(pleat, FoldedGrid(rest, 175)), 0);
}

TEST(FitQualityTest, BodyDistanceAndInsideCount) {
  const mesh::TriMesh body = geometry::MakeSubdividedIcosphere(3, 100.0);
  const geometry::TriangleIndex index(body.positions, body.faces);
  mesh::TriMesh rest = RightTriangle();
  rest.positions << 0, 0, 110, 0, 0, 90, 0, 120, 0;  // ~10 out, ~10 in, 20 out
  auto q = MeasureFitQuality(rest, rest.positions, rest.positions, &index);
  ASSERT_TRUE(q.ok());
  EXPECT_EQ(q->inside, 1);
  EXPECT_NEAR(q->inside_share, 1.0 / 3.0, 1e-12);
  // Distances 10, 10 and 20 mm to the 100 mm sphere; the polygon (3 subdivisions) sags below the
  // sphere by well under 0.5 mm, which is the tolerance.
  EXPECT_NEAR(q->mean_body_distance, 40.0 / 3.0, 0.5);
  EXPECT_NEAR(q->max_body_distance, 20.0, 0.5);
}

TEST(FitQualityTest, RejectsMismatchedSizes) {
  const mesh::TriMesh rest = RightTriangle();
  const mesh::Positions two = rest.positions.topRows(2);
  EXPECT_EQ(MeasureFitQuality(rest, two, rest.positions, nullptr).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(MeasureFitQuality(rest, rest.positions, two, nullptr).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace tryon::fitting
