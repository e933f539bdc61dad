// Real data: the MakeHuman body (core/body/makehuman_template.h: base.obj's `body` group scaled
// from decimetres to millimetres) transferred to a remeshed copy of itself (other vertices, other
// triangles), with a walk pose from poses/walk1.bvh. The independent expectation is the same LBS
// pose applied to the remeshed body with the skin weights interpolated barycentrically.

#include <algorithm>
#include <cmath>
#include <iostream>
#include <map>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "core/body/bvh.h"
#include "core/body/makehuman_template.h"
#include "core/body/skinning.h"
#include "core/correspondence/correspondence_transfer.h"
#include "core/correspondence/nonrigid_icp.h"
#include "core/correspondence/triangle_correspondence.h"
#include "core/geometry/point_index.h"
#include "core/geometry/triangle_index.h"
#include "tests/shared_data_fixtures.h"
#include "tests/test_data.h"

namespace tryon::correspondence {
namespace {

struct Remeshed {
  mesh::TriMesh mesh;
  body::SkinWeights weights;
};

// 1-to-4 midpoint subdivision, then every vertex moved along the surface by a random tangential
// offset of up to 0.35 of its shortest edge and projected back onto the original surface; skin
// weights interpolated at the projected point.
Remeshed Remesh(const body::BodyTemplate& body) {
  const mesh::TriMesh& in = body.mesh;
  std::map<std::pair<int, int>, int> midpoint;
  std::vector<Eigen::RowVector3d> points;
  for (int v = 0; v < in.num_vertices(); ++v) points.push_back(in.positions.row(v));
  auto mid = [&](int a, int b) {
    auto [it, inserted] =
        midpoint.emplace(std::make_pair(std::min(a, b), std::max(a, b)), points.size());
    if (inserted) points.push_back(0.5 * (in.positions.row(a) + in.positions.row(b)));
    return it->second;
  };
  Remeshed out;
  out.mesh.name = "makehuman body, remeshed";
  out.mesh.faces.resize(4 * in.num_faces(), 3);
  for (int f = 0; f < in.num_faces(); ++f) {
    const int a = in.faces(f, 0), b = in.faces(f, 1), c = in.faces(f, 2);
    const int ab = mid(a, b), bc = mid(b, c), ca = mid(c, a);
    out.mesh.faces.row(4 * f) << a, ab, ca;
    out.mesh.faces.row(4 * f + 1) << ab, b, bc;
    out.mesh.faces.row(4 * f + 2) << ca, bc, c;
    out.mesh.faces.row(4 * f + 3) << ab, bc, ca;
  }
  const int n = static_cast<int>(points.size());
  mesh::Positions p(n, 3);
  for (int v = 0; v < n; ++v) p.row(v) = points[v];
  // Normals and shortest incident edge of the subdivided mesh.
  mesh::Positions normals = mesh::Positions::Zero(n, 3);
  std::vector<double> shortest(n, HUGE_VAL);
  for (int f = 0; f < out.mesh.num_faces(); ++f) {
    const Eigen::RowVector3i t = out.mesh.faces.row(f);
    const Eigen::RowVector3d nf = (p.row(t[1]) - p.row(t[0])).cross(p.row(t[2]) - p.row(t[0]));
    for (int k = 0; k < 3; ++k) {
      normals.row(t[k]) += nf;
      const double e = (p.row(t[k]) - p.row(t[(k + 1) % 3])).norm();
      shortest[t[k]] = std::min(shortest[t[k]], e);
      shortest[t[(k + 1) % 3]] = std::min(shortest[t[(k + 1) % 3]], e);
    }
  }
  const geometry::TriangleIndex original(in.positions, in.faces);
  std::mt19937 random(7);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  std::vector<body::VertexInfluences> influences(n);
  out.mesh.positions.resize(n, 3);
  for (int v = 0; v < n; ++v) {
    Eigen::Vector3d normal = normals.row(v).transpose().normalized();
    Eigen::Vector3d offset(uniform(random), uniform(random), uniform(random));
    offset -= offset.dot(normal) * normal;
    if (offset.norm() > 1.0) offset.normalize();
    const Eigen::Vector3d moved = p.row(v).transpose() + 0.35 * shortest[v] * offset;
    const geometry::TriangleIndex::Hit hit = original.Closest(moved);
    out.mesh.positions.row(v) = hit.point.transpose();
    for (int k = 0; k < 3; ++k) {
      const int corner = in.faces(hit.face, k);
      for (int j = 0; j < body.weights.max_influences(); ++j) {
        const int bone = body.weights.bones(corner, j);
        if (bone >= 0)
          influences[v].emplace_back(bone, hit.barycentric[k] * body.weights.weights(corner, j));
      }
    }
  }
  out.weights = *body::MakeSkinWeights(influences, body.skeleton.num_bones());
  return out;
}

// Up to a dozen markers: the source vertices farthest along fixed directions (head top, hands,
// feet, elbows' and knees' sides, front and back), each with the nearest remeshed vertex.
std::vector<Marker> ExtremityMarkers(const mesh::TriMesh& source, const mesh::TriMesh& target) {
  const std::vector<Eigen::RowVector3d> directions = {
      {0, 1, 0},       {1, 0, 0},        {-1, 0, 0},       {0.3, -1, 0.3}, {-0.3, -1, 0.3},
      {0.3, -1, -0.3}, {-0.3, -1, -0.3}, {1, 1, 0},        {-1, 1, 0},     {0, 0, 1},
      {0, 0, -1},      {0.5, -0.5, 0.5}, {-0.5, -0.5, 0.5}};
  const geometry::PointIndex3 index(target.positions);
  std::vector<Marker> markers;
  for (const Eigen::RowVector3d& d : directions) {
    int best = 0;
    for (int v = 1; v < source.num_vertices(); ++v) {
      if (source.positions.row(v).dot(d) > source.positions.row(best).dot(d)) best = v;
    }
    if (std::any_of(markers.begin(), markers.end(),
                    [&](const Marker& m) { return m.source == best; })) {
      continue;
    }
    markers.push_back({best, index.Nearest(source.positions.row(best).transpose())});
  }
  return markers;
}

struct Errors {
  double mean = 0, p95 = 0, max = 0;
};

Errors Compare(const mesh::Positions& a, const mesh::Positions& b) {
  std::vector<double> e(a.rows());
  for (Eigen::Index v = 0; v < a.rows(); ++v) e[v] = (a.row(v) - b.row(v)).norm();
  Errors out;
  for (double x : e) out.mean += x / e.size();
  std::sort(e.begin(), e.end());
  out.p95 = e[static_cast<size_t>(0.95 * (e.size() - 1))];
  out.max = e.back();
  return out;
}

// Measured (both fourth-vertex modes, walk1 frame 7, 13 markers): transfer error mean 0.47 / 0.37
// mm, 95th percentile 0.98 / 1.00 mm, max 3.2 / 2.8 mm, for a pose that moves vertices by 142 mm on
// average and 434 mm at most. LBS is not a deformation-gradient field, so the coarse source's
// per-triangle gradients averaged onto 4x finer triangles and integrated in least squares cannot
// reproduce it exactly; the error concentrates where the skinning field bends fastest (fingers,
// armpits). Bounds are about twice the measured values: 1 mm mean (0.7% of the mean motion), 2 mm
// 95th percentile, 6 mm max.
constexpr double kMeanBoundMm = 1.0, kP95BoundMm = 2.0, kMaxBoundMm = 6.0;

class MakeHumanRemeshTest : public ::testing::TestWithParam<FourthVertices> {};

TEST_P(MakeHumanRemeshTest, WalkPoseMatchesSkinningOfTheRemeshedBody) {
  TRYON_REQUIRE_DATA("makehuman/base.obj");
  TRYON_REQUIRE_DATA("makehuman/poses/walk1.bvh");
  const body::BodyTemplate* body = tryon::testing::SharedMakeHumanTemplate();
  ASSERT_NE(body, nullptr);
  const Remeshed remeshed = Remesh(*body);
  const std::vector<Marker> markers = ExtremityMarkers(body->mesh, remeshed.mesh);
  ASSERT_GE(markers.size(), 10u);

  NonRigidIcpOptions options;
  options.fourth_vertices = GetParam();
  absl::StatusOr<NonRigidIcpResult> icp = NonRigidIcp(body->mesh, remeshed.mesh, markers, options);
  ASSERT_TRUE(icp.ok()) << icp.status();
  mesh::TriMesh deformed = body->mesh;
  deformed.positions = icp->deformed;
  absl::StatusOr<TriangleCorrespondence> pairs =
      BuildTriangleCorrespondence(deformed, remeshed.mesh);
  ASSERT_TRUE(pairs.ok()) << pairs.status();
  absl::StatusOr<std::shared_ptr<const CorrespondenceTransfer>> transfer =
      CorrespondenceTransfer::Prepare(remeshed.mesh, body->mesh.faces, body->mesh.num_vertices(),
                                      *pairs);
  ASSERT_TRUE(transfer.ok()) << transfer.status();

  absl::StatusOr<body::Bvh> bvh =
      body::ReadBvh(tryon::testing::DataPath("makehuman/poses/walk1.bvh"));
  ASSERT_TRUE(bvh.ok()) << bvh.status();
  absl::StatusOr<body::BvhPoseResult> pose = body::PoseFromBvhFrame(*bvh, 7, body->skeleton);
  ASSERT_TRUE(pose.ok()) << pose.status();
  absl::StatusOr<body::BoneTransforms> bones =
      body::ComputeBoneTransforms(body->skeleton, pose->pose);
  ASSERT_TRUE(bones.ok());
  absl::StatusOr<mesh::Positions> source_posed =
      body::SkinPositions(body->mesh.positions, body->weights, *bones);
  absl::StatusOr<mesh::Positions> expected =
      body::SkinPositions(remeshed.mesh.positions, remeshed.weights, *bones);
  ASSERT_TRUE(source_posed.ok() && expected.ok());
  absl::StatusOr<mesh::Positions> out = (*transfer)->Apply(body->mesh.positions, *source_posed);
  ASSERT_TRUE(out.ok()) << out.status();

  const Errors rest = Compare(icp->deformed, body->mesh.positions);
  const Errors error = Compare(*out, *expected);
  const Errors motion = Compare(*expected, remeshed.mesh.positions);
  std::cout << "MakeHuman -> remeshed (" << remeshed.mesh.num_faces() << " triangles, "
            << markers.size() << " markers, mode " << static_cast<int>(GetParam())
            << "): ICP moved the body by mean " << rest.mean << " / max " << rest.max
            << " mm, final closest-point distance " << icp->mean_distance.back() << " mm; "
            << pairs->pairs.size() << " pairs, " << pairs->unmatched_target_faces
            << " target faces unmatched; pose motion mean " << motion.mean << " mm, max "
            << motion.max << " mm; transfer error mean " << error.mean << " mm, 95th " << error.p95
            << " mm, max " << error.max << " mm\n";
  // The remeshed body lies on the original surface, so the ICP should stay on it.
  EXPECT_LT(icp->mean_distance.back(), 0.5);
  // 7 of 107k target faces are left unmatched (sharp creases between fingers, where no source
  // centroid with a compatible normal is within reach); they follow their neighbours. Allow 0.1%.
  EXPECT_LT(pairs->unmatched_target_faces, remeshed.mesh.num_faces() / 1000);
  // Thresholds: see kMeanBoundMm.
  EXPECT_LT(error.mean, kMeanBoundMm);
  EXPECT_LT(error.p95, kP95BoundMm);
  EXPECT_LT(error.max, kMaxBoundMm);
}

INSTANTIATE_TEST_SUITE_P(Modes, MakeHumanRemeshTest,
                         ::testing::Values(FourthVertices::kUnknowns,
                                           FourthVertices::kFromPositions));

}  // namespace
}  // namespace tryon::correspondence
