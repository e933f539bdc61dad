#include "core/correspondence/correspondence_transfer.h"

#include <algorithm>
#include <cmath>
#include <iostream>
#include <vector>

#include <gtest/gtest.h>

#include "core/correspondence/nonrigid_icp.h"
#include "core/correspondence/triangle_correspondence.h"
#include "core/geometry/primitives.h"
#include "tests/core/correspondence/test_meshes.h"

namespace tryon::correspondence {
namespace {

using testing::BentTubes;
using testing::MakeBentTubes;
using testing::MakeCube;
using testing::NearestVertex;

mesh::Positions Transform(const mesh::Positions& p, const Eigen::Matrix3d& a,
                          const Eigen::RowVector3d& t) {
  return (p * a.transpose()).rowwise() + t;
}

double MaxRowDistance(const mesh::Positions& a, const mesh::Positions& b) {
  return (a - b).rowwise().norm().maxCoeff();
}

TEST(TriangleCorrespondenceTest, IdenticalMeshesPairFacesWithThemselves) {
  const mesh::TriMesh cube = MakeCube(3);
  absl::StatusOr<TriangleCorrespondence> c = BuildTriangleCorrespondence(cube, cube);
  ASSERT_TRUE(c.ok()) << c.status();
  ASSERT_EQ(c->pairs.size(), static_cast<size_t>(cube.num_faces()));
  for (int f = 0; f < cube.num_faces(); ++f) {
    EXPECT_EQ(c->pairs[f], (TrianglePair{f, f}));
  }
  EXPECT_EQ(c->unmatched_source_faces, 0);
  EXPECT_EQ(c->unmatched_target_faces, 0);
}

TEST(TriangleCorrespondenceTest, NormalsAndDistanceDecideCompatibility) {
  const mesh::TriMesh cube = MakeCube(2);
  mesh::TriMesh flipped = cube;
  flipped.name = "inside out";
  for (int f = 0; f < flipped.num_faces(); ++f) std::swap(flipped.faces(f, 1), flipped.faces(f, 2));
  TriangleCorrespondenceOptions near;
  near.max_centroid_distance = 1.0;  // < 2, the distance between opposite sides
  absl::StatusOr<TriangleCorrespondence> c = BuildTriangleCorrespondence(cube, flipped, near);
  ASSERT_TRUE(c.ok()) << c.status();
  // Every face of the flipped cube points opposite its twin and at 90 degrees from the faces of
  // the neighbouring sides; only the opposite side is compatible, and it is out of reach.
  EXPECT_TRUE(c->pairs.empty());
  EXPECT_EQ(c->unmatched_target_faces, flipped.num_faces());
  // Far apart: nothing within the (automatic) distance.
  mesh::TriMesh moved = cube;
  moved.positions.col(0).array() += 10.0;
  c = BuildTriangleCorrespondence(cube, moved);
  ASSERT_TRUE(c.ok());
  EXPECT_TRUE(c->pairs.empty());
  // All within a radius: more pairs than nearest-only.
  TriangleCorrespondenceOptions all;
  all.all_within_distance = true;
  c = BuildTriangleCorrespondence(cube, cube, all);
  ASSERT_TRUE(c.ok());
  EXPECT_GT(c->pairs.size(), static_cast<size_t>(cube.num_faces()));
  // Bad input.
  mesh::TriMesh empty;
  EXPECT_EQ(BuildTriangleCorrespondence(cube, empty).status().code(),
            absl::StatusCode::kInvalidArgument);
  TriangleCorrespondenceOptions bad;
  bad.max_normal_angle_degrees = 0.0;
  EXPECT_EQ(BuildTriangleCorrespondence(cube, cube, bad).status().code(),
            absl::StatusCode::kInvalidArgument);
}

// The whole chain on a cube and a stretched box of other topology: a rotation times an
// anisotropic scale applied to the cube arrives on the box as the same map. Exact here because
// after the ICP every matched target triangle lies in the plane of its source triangles (the
// box's faces are flat), which is where the transfer reproduces a general affine map.
TEST(CorrespondenceTransferTest, CubeDeformationReachesStretchedBox) {
  const mesh::TriMesh source = MakeCube(4, "cube");
  mesh::TriMesh target = MakeCube(5, "box");
  const Eigen::RowVector3d scale(2.0, 1.0, 0.5);
  for (int v = 0; v < target.num_vertices(); ++v) {
    target.positions.row(v) = target.positions.row(v).cwiseProduct(scale);
  }
  std::vector<Marker> markers;
  for (int corner = 0; corner < 8; ++corner) {
    const Eigen::RowVector3d p(corner & 1 ? 1 : -1, corner & 2 ? 1 : -1, corner & 4 ? 1 : -1);
    markers.push_back({NearestVertex(source, p), NearestVertex(target, p.cwiseProduct(scale))});
  }
  // Sumner's free fourth vertices: that ICP lands exactly on the box's faces (the lagged mode stays
  // ~1e-3 off at the box's edges, where a tilted source triangle then matches both sides).
  NonRigidIcpOptions options;
  options.fourth_vertices = FourthVertices::kUnknowns;
  absl::StatusOr<NonRigidIcpResult> icp = NonRigidIcp(source, target, markers, options);
  ASSERT_TRUE(icp.ok()) << icp.status();
  mesh::TriMesh deformed = source;
  deformed.positions = icp->deformed;
  absl::StatusOr<TriangleCorrespondence> c = BuildTriangleCorrespondence(deformed, target);
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->unmatched_target_faces, 0);
  EXPECT_EQ(c->unmatched_source_faces, 0);
  absl::StatusOr<std::shared_ptr<const CorrespondenceTransfer>> transfer =
      CorrespondenceTransfer::Prepare(target, source.faces, source.num_vertices(), *c);
  ASSERT_TRUE(transfer.ok()) << transfer.status();
  EXPECT_GT((*transfer)->memory_bytes(), 0u);

  const Eigen::Matrix3d a =
      Eigen::AngleAxisd(0.5, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix() *
      Eigen::Vector3d(1.3, 0.8, 1.1).asDiagonal();
  const Eigen::RowVector3d t(0.3, -2.0, 1.0);
  absl::StatusOr<mesh::Positions> out =
      (*transfer)->Apply(source.positions, Transform(source.positions, a, t));
  ASSERT_TRUE(out.ok()) << out.status();
  // Both meshes are symmetric about the origin, so the centroid motion is exact too.
  const double error = MaxRowDistance(*out, Transform(target.positions, a, t));
  std::cout << "cube -> box transfer: max error " << error << "\n";
  EXPECT_LT(error, 1e-4);  // solver round-off and the ICP's 1e-6 residual, amplified mildly
  // The rest pose transfers to the rest pose.
  out = (*transfer)->Apply(source.positions, source.positions);
  ASSERT_TRUE(out.ok());
  EXPECT_LT(MaxRowDistance(*out, target.positions), 1e-6);
}

// Thin bent tube -> thick bent tube: a similarity (rotation, scale, translation) is reproduced
// on any target (deformation_transfer.h): the shape comes out as the thick tube under the same
// map up to round-off. The placement is semantic (each target vertex moves with its
// corresponding source points, see correspondence_transfer.cc), so the centroid differs from the
// common-space image of the thick tube by (A - I) times the offset between the two tubes'
// centroids, which differ by the bend (r^2 / 2R): measured 0.053 on a length of 10.
TEST(CorrespondenceTransferTest, TubeSimilarityReachesThickerTube) {
  const BentTubes tubes = MakeBentTubes();
  const mesh::TriMesh& source = tubes.thin;
  const mesh::TriMesh& target = tubes.thick;
  const std::vector<Marker>& markers = tubes.end_rings;
  absl::StatusOr<NonRigidIcpResult> icp = NonRigidIcp(source, target, markers);
  ASSERT_TRUE(icp.ok()) << icp.status();
  mesh::TriMesh deformed = source;
  deformed.positions = icp->deformed;
  absl::StatusOr<TriangleCorrespondence> c = BuildTriangleCorrespondence(deformed, target);
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(c->unmatched_target_faces, 0);
  absl::StatusOr<std::shared_ptr<const CorrespondenceTransfer>> transfer =
      CorrespondenceTransfer::Prepare(target, source.faces, source.num_vertices(), *c);
  ASSERT_TRUE(transfer.ok()) << transfer.status();
  const Eigen::Matrix3d a =
      1.2 * Eigen::AngleAxisd(0.7, Eigen::Vector3d(0, 0, 1)).toRotationMatrix();
  const Eigen::RowVector3d t(1.0, 2.0, 3.0);
  absl::StatusOr<mesh::Positions> out =
      (*transfer)->Apply(source.positions, Transform(source.positions, a, t));
  ASSERT_TRUE(out.ok()) << out.status();
  const double error = MaxRowDistance(*out, Transform(target.positions, a, t));
  const mesh::Positions expected = Transform(target.positions, a, t);
  const Eigen::RowVector3d shift = (*out - expected).colwise().mean();
  const double shape_error = MaxRowDistance(out->rowwise() - shift, expected);
  std::cout << "tube -> thick tube similarity: max error " << error << ", centroid shift "
            << shift.norm() << ", shape error " << shape_error << "\n";
  EXPECT_LT(shape_error, 1e-9);
  EXPECT_LT(shift.norm(), 0.1);
}

TEST(CorrespondenceTransferTest, RejectsBadInput) {
  const mesh::TriMesh cube = MakeCube(2, "c");
  TriangleCorrespondence empty;
  EXPECT_EQ(
      CorrespondenceTransfer::Prepare(cube, cube.faces, cube.num_vertices(), empty).status().code(),
      absl::StatusCode::kInvalidArgument);
  TriangleCorrespondence bad;
  bad.pairs = {{0, 0}, {cube.num_faces(), 1}};
  absl::StatusOr<std::shared_ptr<const CorrespondenceTransfer>> r =
      CorrespondenceTransfer::Prepare(cube, cube.faces, cube.num_vertices(), bad);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("pair 1"), std::string::npos) << r.status();
  absl::StatusOr<TriangleCorrespondence> good = BuildTriangleCorrespondence(cube, cube);
  ASSERT_TRUE(good.ok());
  r = CorrespondenceTransfer::Prepare(cube, cube.faces, cube.num_vertices(), *good);
  ASSERT_TRUE(r.ok());
  mesh::Positions fewer = cube.positions.topRows(3);
  EXPECT_EQ((*r)->Apply(fewer, fewer).status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace tryon::correspondence
