#include "core/geometry/subdivision.h"

#include <gtest/gtest.h>

#include "core/geometry/primitives.h"
#include "core/mesh/validate.h"

namespace tryon::geometry {
namespace {

TEST(SubdivisionTest, OneTriangleBecomesFourOnTheSameSurface) {
  mesh::TriMesh m;
  m.positions.resize(3, 3);
  m.positions << 0, 0, 0, 2, 0, 0, 0, 2, 0;
  m.faces.resize(1, 3);
  m.faces << 0, 1, 2;
  const mesh::TriMesh s = SubdivideMidpoint(m);
  ASSERT_EQ(s.num_vertices(), 6);
  ASSERT_EQ(s.num_faces(), 4);
  EXPECT_TRUE(s.positions.topRows(3).isApprox(m.positions));
  EXPECT_TRUE(s.positions.row(3).isApprox(Eigen::RowVector3d(1, 0, 0)));  // edge 0-1
  // Every child keeps the parent's orientation (+Z) and a quarter of its area.
  for (int f = 0; f < 4; ++f) {
    const Eigen::Vector3d a = s.positions.row(s.faces(f, 0)), b = s.positions.row(s.faces(f, 1)),
                          c = s.positions.row(s.faces(f, 2));
    const Eigen::Vector3d n = (b - a).cross(c - a);
    EXPECT_NEAR(n.z(), 1.0, 1e-12) << f;  // twice the area: 2 * (2 / 4)
  }
}

TEST(SubdivisionTest, KeepsSeamsLabelsAndValidity) {
  const mesh::TriMesh tube = MakeTube(12, 6, 1.0, 3.0);  // a UV seam and two labels
  const mesh::TriMesh s = SubdivideMidpoint(tube);
  EXPECT_TRUE(mesh::ValidateMesh(s).ok());
  EXPECT_EQ(s.num_faces(), 4 * tube.num_faces());
  // V' = V + E; a tube has E = 3 around along + around (closed round, open ends).
  const int around = 12, along = 6;
  EXPECT_EQ(s.num_vertices(), tube.num_vertices() + 3 * around * along + around);
  // The seam: UV rows grow by the UV edges, which are more than the vertex edges there.
  EXPECT_GT(s.uvs.rows() - tube.uvs.rows(), s.num_vertices() - tube.num_vertices());
  ASSERT_EQ(s.face_labels.size(), static_cast<size_t>(s.num_faces()));
  for (int f = 0; f < tube.num_faces(); ++f)
    EXPECT_EQ(s.face_labels[4 * f + 3], tube.face_labels[f]);
  // Each new UV is the mean of its edge's UVs, so u stays in [0, 1] and no wedge crosses the seam.
  EXPECT_GE(s.uvs.col(0).minCoeff(), 0.0);
  EXPECT_LE(s.uvs.col(0).maxCoeff(), 1.0);
}

}  // namespace
}  // namespace tryon::geometry
