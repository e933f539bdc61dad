#include "core/geometry/local_rotations.h"

#include <gtest/gtest.h>

#include "core/geometry/primitives.h"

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
