#include "core/fitting/penetration.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "core/geometry/primitives.h"
#include "core/geometry/triangle_index.h"

namespace tryon::fitting {
namespace {

TEST(PenetrationTest, SphereInsideSphereIsPushedToTheClearance) {
  const mesh::TriMesh body = geometry::MakeSubdividedIcosphere(3, 100.0);
  const geometry::TriangleIndex index(body.positions, body.faces);
  // Garment: a finer sphere of radius 95, entirely inside, rotated so vertices hit face interiors.
  const mesh::TriMesh garment = geometry::MakeSubdividedIcosphere(4, 95.0);
  const Eigen::Matrix3d r = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).matrix();
  mesh::Positions positions = garment.positions * r.transpose();
  const double kClearance = 2.0;
  auto report = PushOutOfBody(index, {}, positions, {.clearance = kClearance});
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(report->inside_before, garment.num_vertices());
  EXPECT_EQ(report->below_clearance_before, garment.num_vertices());
  EXPECT_EQ(report->moved, garment.num_vertices());
  EXPECT_EQ(report->inside_after, 0);
  // The polygonal body lies 95..100 mm from the centre, so the deepest vertex was ~5 mm inside.
  EXPECT_GT(report->max_depth_before, 0.0);
  EXPECT_LT(report->max_depth_before, 5.0 + 1e-9);
  for (int v = 0; v < positions.rows(); ++v) {
    EXPECT_NEAR(index.SignedDistance(positions.row(v).transpose()), kClearance, 1e-9) << v;
  }
}

TEST(PenetrationTest, VerticesBeyondTheClearanceStayPut) {
  const mesh::TriMesh body = geometry::MakeSubdividedIcosphere(3, 100.0);
  const geometry::TriangleIndex index(body.positions, body.faces);
  mesh::Positions positions(3, 3);
  positions << 0, 0, 110,  // 10 mm out: untouched
      0, 0, 99.0,          // inside (the face there is ~99.x mm out): pushed
      0, 101.0, 0;         // outside but within 3 mm: pushed to 3 mm
  const mesh::Positions before = positions;
  auto report = PushOutOfBody(index, {}, positions, {.clearance = 3.0});
  ASSERT_TRUE(report.ok());
  EXPECT_EQ(positions.row(0), before.row(0));
  EXPECT_EQ(report->moved, 2);
  EXPECT_EQ(report->inside_before, 1);
  EXPECT_EQ(report->below_clearance_before, 2);
  EXPECT_NEAR(index.SignedDistance(positions.row(1).transpose()), 3.0, 1e-9);
  EXPECT_NEAR(index.SignedDistance(positions.row(2).transpose()), 3.0, 1e-9);
  // The push follows the closest-point direction: inside a face that is the face's normal.
  geometry::TriangleIndex::Hit hit;
  index.SignedDistance(before.row(1).transpose(), &hit);
  const Eigen::Vector3d push = (positions.row(1) - before.row(1)).transpose();
  EXPECT_NEAR(push.normalized().dot(index.face_normal(hit.face)), 1.0, 1e-9);
}

TEST(PenetrationTest, MovableFlagsAndDepthLimitAreRespected) {
  const mesh::TriMesh body = geometry::MakeSubdividedIcosphere(3, 100.0);
  const geometry::TriangleIndex index(body.positions, body.faces);
  mesh::Positions positions(3, 3);
  positions << 0, 0, 98,  // inside, pinned
      0, 0, 20,           // ~80 mm deep: beyond max_depth
      0, 98, 0;           // inside, movable
  const mesh::Positions before = positions;
  auto report =
      PushOutOfBody(index, {}, positions, {.clearance = 1.0, .max_depth = 50.0}, {0, 1, 1});
  ASSERT_TRUE(report.ok());
  EXPECT_EQ(positions.row(0), before.row(0));
  EXPECT_EQ(positions.row(1), before.row(1));
  EXPECT_EQ(report->moved, 1);
  EXPECT_EQ(report->too_deep, 1);
  EXPECT_EQ(report->inside_before, 3);
  EXPECT_EQ(report->inside_after, 2);
}

// Two spheres of radius 100 mm centred at x = -105 and x = 105: a crease 10 mm wide at x = 0.
mesh::TriMesh TwoSpheresTenMillimetresApart() {
  const mesh::TriMesh a = geometry::MakeSubdividedIcosphere(4, 100.0);
  mesh::TriMesh body;
  body.positions.resize(2 * a.num_vertices(), 3);
  body.positions << (a.positions.rowwise() + Eigen::RowVector3d(-105, 0, 0)),
      (a.positions.rowwise() + Eigen::RowVector3d(105, 0, 0));
  body.faces.resize(2 * a.num_faces(), 3);
  body.faces << a.faces, (a.faces.array() + a.num_vertices()).matrix();
  return body;
}

TEST(PenetrationTest, CreaseVertexGoesToTheSkinItsGarmentFaces) {
  // Two spheres 10 mm apart (a crease): a vertex 1 mm inside the left one, on the side facing the
  // right one, whose garment normal says it belongs to the right sphere's garment (normal -x).
  const mesh::TriMesh body = TwoSpheresTenMillimetresApart();
  const geometry::TriangleIndex index(body.positions, body.faces);
  const Eigen::Vector3d q(-6.0, 0, 0);
  ASSERT_LT(index.SignedDistance(q), 0.0);
  Eigen::Vector3d plain, crease;
  const Eigen::Vector3d normal(-1, 0, 0);
  ASSERT_TRUE(ProjectOutside(index, q, 2.0, &plain));
  ASSERT_TRUE(ProjectOutside(index, q, 2.0, &crease, nullptr, &normal));
  EXPECT_LT(plain.x(), -2.0);  // plain: out of the left sphere (skin near x = -5), 2 mm off it
  EXPECT_NEAR(index.SignedDistance(plain), 2.0, 1e-6);
  EXPECT_GT(crease.x(), 2.0);  // crease rule: 2 mm off the right sphere's skin (near x = 5)
  // Lifted to 2 mm over the chosen face's plane: the sphere (edges ~8 mm, radius 100) falls
  // away from that plane by at most ~0.1 mm within the face's reach.
  EXPECT_GE(index.SignedDistance(crease), 2.0 - 1e-6);
  EXPECT_LT(index.SignedDistance(crease), 2.1);
  // A normal agreeing with the closest skin changes nothing.
  const Eigen::Vector3d agree(1, 0, 0);
  Eigen::Vector3d same;
  ASSERT_TRUE(ProjectOutside(index, q, 2.0, &same, nullptr, &agree));
  EXPECT_LT((same - plain).norm(), 1e-12);
}

// Without the crease rule each vertex goes to its plain closest skin, whatever its faces say
// (CreaseVertexGoesToTheSkinItsGarmentFaces shows where the rule sends one instead). In two
// spheres' crease, a garment of two sheets 1 mm inside the left sphere, the smaller one wound the
// other way round as a crumpled garment's folded part is: every vertex lands exactly where
// ProjectOutside without a normal puts it, 2 mm out of the left sphere.
TEST(PenetrationTest, WithoutTheCreaseRuleEachVertexTakesItsClosestSkin) {
  const mesh::TriMesh body = TwoSpheresTenMillimetresApart();
  const geometry::TriangleIndex index(body.positions, body.faces);
  // Grids in the plane x = -6: (y, z) from the grid's (x, y); the second one mirrored.
  auto sheet = [](int cells, double size, double z0, bool mirrored) {
    mesh::TriMesh grid = geometry::MakeGrid(cells, cells, size, size);
    for (int v = 0; v < grid.num_vertices(); ++v) {
      const double u = grid.positions(v, 0), w = grid.positions(v, 1);
      grid.positions.row(v) << -6, mirrored ? -u : u, z0 + w;
    }
    return grid;
  };
  const mesh::TriMesh big = sheet(4, 20.0, -10.0, false), small = sheet(2, 6.0, 11.0, true);
  mesh::TriMesh garment;
  garment.positions.resize(big.num_vertices() + small.num_vertices(), 3);
  garment.positions << big.positions, small.positions;
  garment.faces.resize(big.num_faces() + small.num_faces(), 3);
  garment.faces << big.faces, (small.faces.array() + big.num_vertices()).matrix();
  mesh::Positions plain = garment.positions;
  PenetrationOptions options;
  options.crease_rule = false;
  ASSERT_TRUE(PushOutOfBody(index, garment.faces, plain, options).ok());
  for (int v = 0; v < garment.num_vertices(); ++v) {
    Eigen::Vector3d expected;
    ASSERT_TRUE(ProjectOutside(index, garment.positions.row(v).transpose(), 2.0, &expected));
    EXPECT_LT((plain.row(v).transpose() - expected).norm(), 1e-12) << "vertex " << v;
    EXPECT_LT(plain(v, 0), 0.0) << "vertex " << v;
    EXPECT_NEAR(index.SignedDistance(plain.row(v).transpose()), 2.0, 0.1) << "vertex " << v;
  }
}

TEST(PenetrationTest, GarmentNormalsAreOrientedAwayFromTheBody) {
  const mesh::TriMesh body = geometry::MakeSubdividedIcosphere(3, 100.0);
  const geometry::TriangleIndex index(body.positions, body.faces);
  mesh::TriMesh garment = geometry::MakeSubdividedIcosphere(3, 105.0);
  mesh::Positions normals = OutwardGarmentNormals(index, garment.faces, garment.positions);
  EXPECT_GT((normals.array() * garment.positions.array()).rowwise().sum().minCoeff(), 0.0);
  garment.faces.col(1).swap(garment.faces.col(2));  // wound inside out: still outward
  normals = OutwardGarmentNormals(index, garment.faces, garment.positions);
  EXPECT_GT((normals.array() * garment.positions.array()).rowwise().sum().minCoeff(), 0.0);
}

TEST(PenetrationTest, RejectsBadOptions) {
  const mesh::TriMesh body = geometry::MakeSubdividedIcosphere(1, 1.0);
  const geometry::TriangleIndex index(body.positions, body.faces);
  mesh::Positions positions = Eigen::MatrixXd::Zero(2, 3);
  EXPECT_EQ(PushOutOfBody(index, {}, positions, {.clearance = -1}).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(PushOutOfBody(index, {}, positions, {}, {1}).status().code(),
            absl::StatusCode::kInvalidArgument);
  positions(0, 0) = INFINITY;
  EXPECT_EQ(PushOutOfBody(index, {}, positions).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace tryon::fitting
