#include "core/geometry/mesh_normals.h"

#include <gtest/gtest.h>

#include "core/geometry/primitives.h"

namespace tryon::geometry {
namespace {

TEST(MeshNormalsTest, OneTriangleAndAnUnusedVertex) {
  mesh::Positions p(4, 3);
  p << 0, 0, 0, 3, 0, 0, 0, 3, 0, 9, 9, 9;
  mesh::Triangles f(1, 3);
  f << 0, 1, 2;
  EXPECT_TRUE(FaceCentroids(p, f).row(0).isApprox(Eigen::RowVector3d(1, 1, 0)));
  EXPECT_TRUE(FaceNormals(p, f).row(0).isApprox(Eigen::RowVector3d(0, 0, 1)));
  const mesh::Positions n = VertexNormals(p, f);
  for (int v = 0; v < 3; ++v) EXPECT_TRUE(n.row(v).isApprox(Eigen::RowVector3d(0, 0, 1)));
  EXPECT_EQ(n.row(3).norm(), 0.0);  // no face uses it
}

TEST(MeshNormalsTest, DegenerateAndOutOfRangeFacesGiveZeroAndAreSkipped) {
  mesh::Positions p(3, 3);
  p << 0, 0, 0, 1, 0, 0, 2, 0, 0;  // collinear
  mesh::Triangles f(2, 3);
  f << 0, 1, 2, 0, 1, 7;
  EXPECT_EQ(FaceNormals(p, f.topRows(1)).row(0).norm(), 0.0);
  EXPECT_EQ(VertexNormals(p, f).norm(), 0.0);
}

TEST(MeshNormalsTest, SphereVertexNormalsPointOutwards) {
  const mesh::TriMesh s = MakeSubdividedIcosphere(3, 2.0);
  const mesh::Positions n = VertexNormals(s.positions, s.faces);
  for (int v = 0; v < s.num_vertices(); ++v) {
    EXPECT_GT(n.row(v).dot(s.positions.row(v).normalized()), 0.999) << v;
  }
}

}  // namespace
}  // namespace tryon::geometry
