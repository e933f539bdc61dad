#include "core/body/landmark_lift.h"

#include <gtest/gtest.h>

namespace tryon::body {
namespace {

TEST(HeightMapTest, PassesThroughItsKnotsAndIsLinearBetween) {
  const HeightMap map({{0.0, 0.0}, {100.0, 100.0}, {40.0, 60.0}}, 0.5);  // unsorted on purpose
  EXPECT_DOUBLE_EQ(map(0.0), 0.0);
  EXPECT_DOUBLE_EQ(map(40.0), 60.0);
  EXPECT_DOUBLE_EQ(map(100.0), 100.0);
  EXPECT_DOUBLE_EQ(map(20.0), 30.0);  // slope 1.5 below the inner knot
  EXPECT_DOUBLE_EQ(map(70.0), 80.0);  // slope 2/3 above it
  // Beyond the end knots: their shift (zero here).
  EXPECT_DOUBLE_EQ(map(-10.0), -10.0);
  EXPECT_DOUBLE_EQ(map(130.0), 130.0);
}

TEST(HeightMapTest, HoldsBackAKnotThatWouldSquashAnInterval) {
  // Asked 2 above the lower end: the interval [0, 40] may shrink to no less than 0.25 * 40 = 10.
  const HeightMap map({{0.0, 0.0}, {40.0, 2.0}, {100.0, 100.0}}, 0.25);
  EXPECT_DOUBLE_EQ(map(40.0), 10.0);
  EXPECT_DOUBLE_EQ(map.knots()[1].to, 10.0);
  // And from above: asked 99, the interval [40, 100] keeps at least 15.
  const HeightMap high({{0.0, 0.0}, {40.0, 99.0}, {100.0, 100.0}}, 0.25);
  EXPECT_DOUBLE_EQ(high(40.0), 85.0);
}

TEST(HeightMapTest, KnotsAskedOutOfOrderStayMonotone) {
  // Two inner knots asked in reverse order: the map must still increase everywhere.
  const HeightMap map({{0.0, 0.0}, {30.0, 70.0}, {60.0, 20.0}, {100.0, 100.0}}, 0.2);
  double previous = map(0.0);
  for (double y = 1.0; y <= 100.0; y += 1.0) {
    EXPECT_GT(map(y), previous) << y;
    previous = map(y);
  }
  EXPECT_DOUBLE_EQ(map(100.0), 100.0);
  EXPECT_DOUBLE_EQ(map(0.0), 0.0);
}

TEST(HeightMapTest, RepeatedKnotHeightsGiveTheIdentity) {
  const HeightMap map({{0.0, 0.0}, {50.0, 60.0}, {50.0, 40.0}}, 0.5);
  EXPECT_TRUE(map.knots().empty());
  EXPECT_DOUBLE_EQ(map(50.0), 50.0);
}

// A strip of quads along y: columns x = 0 (torso), x = 1 (torso), x = 2 and 3 (an arm joined to
// the torso at x = 1). The torso's heights follow the map; the arm moves rigidly with its root.
TEST(LandmarkLiftTest, MapsTheTorsoAndCarriesTheArm) {
  const int rows = 11, cols = 4;
  mesh::Positions p(rows * cols, 3);
  std::vector<BodyPart> parts(rows * cols);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      p.row(r * cols + c) << c, 10.0 * r, 0.0;
      parts[r * cols + c] = c < 2 ? BodyPart::kTorso : BodyPart::kLeftArm;
    }
  }
  std::vector<Eigen::Vector3i> tris;
  for (int r = 0; r + 1 < rows; ++r) {
    for (int c = 0; c + 1 < cols; ++c) {
      const int a = r * cols + c, b = a + 1, d = a + cols, e = d + 1;
      tris.emplace_back(a, b, e);
      tris.emplace_back(a, e, d);
    }
  }
  mesh::Triangles faces(tris.size(), 3);
  for (size_t i = 0; i < tris.size(); ++i) faces.row(i) = tris[i].transpose();

  const HeightMap map({{0.0, 0.0}, {50.0, 70.0}, {100.0, 100.0}}, 0.5);
  const LandmarkLift no_blend = LandmarkLift::Create(faces, parts, 0);
  const mesh::Positions q = no_blend.Apply(p, map);
  // The arm's root is its column x = 2 (next to the torso): mean height 50, lifted by 20.
  for (int r = 0; r < rows; ++r) {
    EXPECT_DOUBLE_EQ(q(r * cols + 0, 1), map(10.0 * r)) << r;
    EXPECT_DOUBLE_EQ(q(r * cols + 3, 1), 10.0 * r + 20.0) << r;
    EXPECT_DOUBLE_EQ(q(r * cols + 0, 0), 0.0);  // heights only
  }
  // With blending the shares stay a partition: a vertex in the middle moves between the two.
  const LandmarkLift blended = LandmarkLift::Create(faces, parts, 3);
  const mesh::Positions b = blended.Apply(p, map);
  const int v = 2 * cols + 1;  // torso, next to the arm, at y = 20
  const double own = map(20.0) - 20.0, carried = 20.0;
  EXPECT_GT(b(v, 1) - 20.0, std::min(own, carried) - 1e-9);
  EXPECT_LT(b(v, 1) - 20.0, std::max(own, carried) + 1e-9);
  EXPECT_NE(b(v, 1), q(v, 1));
}

}  // namespace
}  // namespace tryon::body
