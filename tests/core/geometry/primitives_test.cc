#include "core/geometry/primitives.h"

#include <cmath>
#include <map>
#include <numbers>
#include <utility>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

namespace tryon::geometry {
namespace {

// Signed volume by the divergence theorem (positive for outward-oriented closed meshes).
double SignedVolume(const mesh::TriMesh& m) {
  double volume = 0.0;
  for (int f = 0; f < m.num_faces(); ++f) {
    const Eigen::Vector3d a = m.positions.row(m.faces(f, 0));
    const Eigen::Vector3d b = m.positions.row(m.faces(f, 1));
    const Eigen::Vector3d c = m.positions.row(m.faces(f, 2));
    volume += a.dot(b.cross(c)) / 6.0;
  }
  return volume;
}

// Every directed edge appears once and its reverse once: closed and consistently oriented.
void ExpectClosedAndOriented(const mesh::TriMesh& m) {
  std::map<std::pair<int, int>, int> directed;
  for (int f = 0; f < m.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) ++directed[{m.faces(f, k), m.faces(f, (k + 1) % 3)}];
  }
  for (const auto& [edge, count] : directed) {
    EXPECT_EQ(count, 1) << edge.first << "->" << edge.second;
    EXPECT_EQ(directed.count({edge.second, edge.first}), 1u) << edge.first << "-" << edge.second;
  }
}

double MinDoubleArea(const mesh::TriMesh& m) {
  double min_area = 1e300;
  for (int f = 0; f < m.num_faces(); ++f) {
    const Eigen::Vector3d a = m.positions.row(m.faces(f, 0));
    const Eigen::Vector3d b = m.positions.row(m.faces(f, 1));
    const Eigen::Vector3d c = m.positions.row(m.faces(f, 2));
    min_area = std::min(min_area, (b - a).cross(c - a).norm());
  }
  return min_area;
}

TEST(PrimitivesTest, GridCountsUvsAndOrientation) {
  const mesh::TriMesh grid = MakeGrid(4, 3, 2.0, 1.5);
  EXPECT_EQ(grid.num_vertices(), 20);
  EXPECT_EQ(grid.num_faces(), 24);
  ASSERT_TRUE(grid.has_uvs());
  EXPECT_EQ(grid.uvs.rows(), 20);
  EXPECT_GE(grid.uvs.minCoeff(), 0.0);
  EXPECT_LE(grid.uvs.maxCoeff(), 1.0);
  EXPECT_DOUBLE_EQ(grid.positions.col(0).maxCoeff(), 2.0);
  EXPECT_DOUBLE_EQ(grid.positions.col(1).maxCoeff(), 1.5);
  EXPECT_DOUBLE_EQ(grid.positions.col(2).cwiseAbs().maxCoeff(), 0.0);
  for (int v = 0; v < grid.num_vertices(); ++v) {
    EXPECT_DOUBLE_EQ(grid.uvs(v, 0) * 2.0, grid.positions(v, 0));
    EXPECT_DOUBLE_EQ(grid.uvs(v, 1) * 1.5, grid.positions(v, 1));
  }
  for (int f = 0; f < grid.num_faces(); ++f) {
    const Eigen::Vector3d a = grid.positions.row(grid.faces(f, 0));
    const Eigen::Vector3d b = grid.positions.row(grid.faces(f, 1));
    const Eigen::Vector3d c = grid.positions.row(grid.faces(f, 2));
    EXPECT_GT((b - a).cross(c - a).z(), 0.0) << "face " << f;
  }
}

TEST(PrimitivesTest, TubeHasSeamUvsLabelsAndOutwardNormals) {
  const int around = 12, along = 4;
  const mesh::TriMesh tube = MakeTube(around, along, 0.5, 2.0);
  EXPECT_EQ(tube.num_vertices(), around * (along + 1));
  EXPECT_EQ(tube.num_faces(), 2 * around * along);
  ASSERT_TRUE(tube.has_uvs());
  EXPECT_EQ(tube.uvs.rows(), (around + 1) * (along + 1));  // the seam column is doubled
  EXPECT_GE(tube.uvs.minCoeff(), 0.0);
  EXPECT_LE(tube.uvs.maxCoeff(), 1.0);
  EXPECT_NEAR(tube.positions.col(1).minCoeff(), 0.0, 1e-15);
  EXPECT_NEAR(tube.positions.col(1).maxCoeff(), 2.0, 1e-15);
  for (int v = 0; v < tube.num_vertices(); ++v) {
    EXPECT_NEAR(std::hypot(tube.positions(v, 0), tube.positions(v, 2)), 0.5, 1e-14);
  }
  ASSERT_EQ(tube.label_names, (std::vector<std::string>{"front", "back"}));
  ASSERT_EQ(static_cast<int>(tube.face_labels.size()), tube.num_faces());
  int front = 0;
  bool seam_seen = false;
  for (int f = 0; f < tube.num_faces(); ++f) {
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    double u_min = 1, u_max = 0;
    for (int k = 0; k < 3; ++k) {
      centre += tube.positions.row(tube.faces(f, k)).transpose() / 3.0;
      u_min = std::min(u_min, tube.uvs(tube.uv_faces(f, k), 0));
      u_max = std::max(u_max, tube.uvs(tube.uv_faces(f, k), 0));
    }
    EXPECT_EQ(tube.face_labels[f], centre.z() > 0 ? 0 : 1) << "face " << f;
    front += tube.face_labels[f] == 0;
    // Per-wedge UVs: no face spans the whole [0, 1] range across the seam.
    EXPECT_LE(u_max - u_min, 1.0 / around + 1e-12);
    seam_seen = seam_seen || u_max == 1.0;
    // Outward: the face normal points away from the axis.
    const Eigen::Vector3d a = tube.positions.row(tube.faces(f, 0));
    const Eigen::Vector3d b = tube.positions.row(tube.faces(f, 1));
    const Eigen::Vector3d c = tube.positions.row(tube.faces(f, 2));
    const Eigen::Vector3d radial(centre.x(), 0.0, centre.z());
    EXPECT_GT((b - a).cross(c - a).dot(radial), 0.0) << "face " << f;
  }
  EXPECT_TRUE(seam_seen);
  EXPECT_EQ(front, tube.num_faces() / 2);
}

TEST(PrimitivesTest, IcosphereIsClosedOrientedAndOnTheSphere) {
  for (int s = 0; s <= 3; ++s) {
    const mesh::TriMesh sphere = MakeSubdividedIcosphere(s, 2.0);
    const int power = 1 << (2 * s);
    EXPECT_EQ(sphere.num_faces(), 20 * power);
    EXPECT_EQ(sphere.num_vertices(), 10 * power + 2);
    for (int v = 0; v < sphere.num_vertices(); ++v) {
      EXPECT_NEAR(sphere.positions.row(v).norm(), 2.0, 1e-12);
    }
    ExpectClosedAndOriented(sphere);
    EXPECT_GT(SignedVolume(sphere), 0.0);
  }
  // Fine enough, the inscribed polyhedron's volume approaches 4/3 pi r^3.
  const mesh::TriMesh fine = MakeSubdividedIcosphere(5, 1.0);
  EXPECT_NEAR(SignedVolume(fine), 4.0 / 3.0 * std::numbers::pi, 3e-3);
}

TEST(PrimitivesTest, TorusAndBenchmarkMeshAreClosed) {
  const mesh::TriMesh torus = MakeTorus(24, 12, 3.0, 1.0);
  EXPECT_EQ(torus.num_vertices(), 288);
  EXPECT_EQ(torus.num_faces(), 576);
  ExpectClosedAndOriented(torus);
  // Volume of a torus 2 pi^2 R r^2, approached from below by the inscribed polyhedron (the
  // 12-gon cross-section alone has 3/pi of the disc's area).
  const double exact = 2.0 * std::numbers::pi * std::numbers::pi * 3.0;
  EXPECT_GT(SignedVolume(torus), 0.9 * exact);
  EXPECT_LT(SignedVolume(torus), exact);
  for (int triangles : {1000, 100000, 400000}) {
    const mesh::TriMesh m = MakeMeshWithTriangles(triangles);
    EXPECT_NEAR(m.num_faces(), triangles, 0.03 * triangles) << triangles;
    EXPECT_GT(MinDoubleArea(m), 0.0);
    if (triangles == 1000) ExpectClosedAndOriented(m);
  }
}

}  // namespace
}  // namespace tryon::geometry
