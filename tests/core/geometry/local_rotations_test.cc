#include "core/geometry/local_rotations.h"

#include <gtest/gtest.h>

#include "core/geometry/primitives.h"
#include "core/geometry/vertex_adjacency.h"

namespace tryon::geometry {
namespace {

TEST(LocalRotationsTest, ARigidMotionGivesItsRotationAtEveryVertex) {
  const mesh::TriMesh mesh = MakeTorus(24, 12, 100, 30);
  const Eigen::Matrix3d r =
      Eigen::AngleAxisd(2.0, Eigen::Vector3d(1, -1, 3).normalized()).toRotationMatrix();
  const mesh::Positions moved =
      (mesh.positions * r.transpose()).rowwise() + Eigen::RowVector3d(5, 6, 7);
  for (const Eigen::Matrix3d& q : LocalRotations(mesh.faces, mesh.positions, moved)) {
    EXPECT_LT((q - r).cwiseAbs().maxCoeff(), 1e-12);
  }
}

// Asked for some vertices only, those get the same rotation as from the full call, the others
// the identity.
TEST(LocalRotationsTest, OnlyTheFlaggedVertices) {
  const mesh::TriMesh mesh = MakeTorus(24, 12, 100, 30);
  const Eigen::Matrix3d r = Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const mesh::Positions moved = mesh.positions * r.transpose();
  const VertexAdjacency adjacency = BuildVertexAdjacency(mesh.num_vertices(), mesh.faces);
  std::vector<uint8_t> only(mesh.num_vertices(), 0);
  for (int v = 0; v < mesh.num_vertices(); v += 3) only[v] = 1;
  const auto some = LocalRotations(adjacency, mesh.faces, mesh.positions, moved, &only);
  const auto all = LocalRotations(adjacency, mesh.faces, mesh.positions, moved);
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    const Eigen::Matrix3d& want = only[v] ? all[v] : Eigen::Matrix3d::Identity();
    EXPECT_EQ(some[v], want) << "vertex " << v;
  }
}

TEST(LocalRotationsTest, AUniformScaleIsNoTurn) {
  // Scaling commutes with every ring's covariance, so its polar part is the identity. (An
  // anisotropic stretch is not: on a ring that is not isotropic it reads as a small turn.)
  const mesh::TriMesh grid = MakeGrid(6, 6, 100, 100);
  const mesh::Positions scaled = 1.3 * grid.positions;
  for (const Eigen::Matrix3d& q : LocalRotations(grid.faces, grid.positions, scaled)) {
    EXPECT_LT((q - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
  }
}

TEST(LocalRotationsTest, NearestRotationNeverReflects) {
  const Eigen::Matrix3d mirror = Eigen::Vector3d(1, 1, -1).asDiagonal();
  const Eigen::Matrix3d q = NearestRotation(mirror);
  EXPECT_NEAR(q.determinant(), 1.0, 1e-12);
  EXPECT_LT((q * q.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
}

}  // namespace
}  // namespace tryon::geometry
