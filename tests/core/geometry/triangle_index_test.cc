#include "core/geometry/triangle_index.h"

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "core/geometry/primitives.h"
#include "core/util/parallel_for.h"

namespace tryon::geometry {
namespace {

// Brute force: the closest point over all faces by dense barycentric sampling is too coarse, so
// compare against the index's own per-face routine through single-face indices instead.
double BruteForceSquaredDistance(const mesh::TriMesh& m, const Eigen::Vector3d& q) {
  double best = std::numeric_limits<double>::infinity();
  for (int f = 0; f < m.num_faces(); ++f) {
    mesh::Triangles one(1, 3);
    one.row(0) = m.faces.row(f);
    best = std::min(best, TriangleIndex(m.positions, one).Closest(q).squared_distance);
  }
  return best;
}

TEST(TriangleIndexTest, ClosestPointOnOneTriangleByRegion) {
  mesh::Positions p(3, 3);
  p << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  mesh::Triangles f(1, 3);
  f << 0, 1, 2;
  const TriangleIndex index(p, f);
  // Above the interior: the foot of the perpendicular.
  auto h = index.Closest({0.25, 0.25, 2});
  EXPECT_EQ(h.face, 0);
  EXPECT_NEAR(h.squared_distance, 4, 1e-12);
  EXPECT_NEAR(h.barycentric[1], 0.25, 1e-12);
  EXPECT_NEAR(h.barycentric[2], 0.25, 1e-12);
  // Beyond a corner and beyond an edge.
  h = index.Closest({-1, -1, 0});
  EXPECT_TRUE(h.point.isApprox(Eigen::Vector3d::Zero()));
  EXPECT_NEAR(h.barycentric[0], 1, 1e-12);
  h = index.Closest({0.5, -3, 0});
  EXPECT_TRUE(h.point.isApprox(Eigen::Vector3d(0.5, 0, 0)));
  EXPECT_NEAR(h.barycentric[2], 0, 1e-12);
}

TEST(TriangleIndexTest, ClosestMatchesBruteForceOnATorus) {
  const mesh::TriMesh torus = MakeTorus(24, 12, 3, 1);
  const TriangleIndex index(torus.positions, torus.faces);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-5, 5);
  for (int i = 0; i < 50; ++i) {
    const Eigen::Vector3d q(u(rng), u(rng), u(rng));
    const auto h = index.Closest(q);
    ASSERT_GE(h.face, 0);
    EXPECT_NEAR(h.squared_distance, BruteForceSquaredDistance(torus, q), 1e-9);
    EXPECT_NEAR((h.point - q).squaredNorm(), h.squared_distance, 1e-9);
  }
}

TEST(TriangleIndexTest, SignedDistanceIsNegativeInsideASphere) {
  const mesh::TriMesh sphere = MakeSubdividedIcosphere(3, 1.0);
  const TriangleIndex index(sphere.positions, sphere.faces);
  // Points on rays through vertices, edges and face centres: each feature type of the sign rule.
  const Eigen::Vector3d vertex = sphere.positions.row(0).transpose();
  const Eigen::Vector3d edge_mid =
      0.5 * (sphere.positions.row(sphere.faces(0, 0)) + sphere.positions.row(sphere.faces(0, 1)))
                .transpose();
  const Eigen::Vector3d centre =
      (sphere.positions.row(sphere.faces(5, 0)) + sphere.positions.row(sphere.faces(5, 1)) +
       sphere.positions.row(sphere.faces(5, 2)))
          .transpose() /
      3.0;
  for (const Eigen::Vector3d& dir : {vertex, edge_mid, centre}) {
    const Eigen::Vector3d on = dir;
    EXPECT_LT(index.SignedDistance(on * 0.9), 0);
    EXPECT_GT(index.SignedDistance(on * 1.1), 0);
  }
  EXPECT_NEAR(index.SignedDistance(Eigen::Vector3d::Zero()), -1.0, 0.02);  // inscribed radius
  EXPECT_NEAR(index.SignedDistance(Eigen::Vector3d(0, 3, 0)), 2.0, 0.02);
}

TEST(TriangleIndexTest, ClosestIfHonoursThePredicate) {
  const mesh::TriMesh sphere = MakeSubdividedIcosphere(2, 1.0);
  const TriangleIndex index(sphere.positions, sphere.faces);
  // Only faces whose normal points down: a query above the sphere must land on the lower half.
  const auto h = index.ClosestIf({0, 2, 0}, [&](int f) { return index.face_normal(f).y() < 0; });
  ASSERT_GE(h.face, 0);
  EXPECT_LT(index.face_normal(h.face).y(), 0);
  EXPECT_EQ(index.ClosestIf({0, 2, 0}, [](int) { return false; }).face, -1);
}

// The FaceFilter prunes subtrees by their groups (one, or a set) and normal ranges, and stops at
// its max_distance; it must give the same face distance as the plain predicate it stands for
// (nothing past max_distance), hint or not, on a surface where
// every normal direction and several groups occur (a torus, faces grouped by angular sector, one
// sector -1).
TEST(TriangleIndexTest, FaceFilterMatchesTheEquivalentPredicate) {
  const mesh::TriMesh torus = MakeTorus(32, 16, 3, 1);
  std::vector<int> groups(torus.num_faces());
  for (int f = 0; f < torus.num_faces(); ++f) {
    const Eigen::Vector3d c =
        (torus.positions.row(torus.faces(f, 0)) + torus.positions.row(torus.faces(f, 1)) +
         torus.positions.row(torus.faces(f, 2)))
            .transpose() /
        3.0;
    const int sector = static_cast<int>(std::floor((std::atan2(c.y(), c.x()) + M_PI) / (M_PI / 3)));
    groups[f] = sector == 5 ? -1 : sector;
  }
  const TriangleIndex index(torus.positions, torus.faces, groups);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-5, 5);
  int found = 0, none = 0;
  for (int i = 0; i < 300; ++i) {
    const Eigen::Vector3d q(u(rng), u(rng), u(rng));
    TriangleIndex::FaceFilter filter;
    filter.facing = Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();
    filter.min_cosine = i % 3 == 0 ? 0.9 : i % 3 == 1 ? 0.0 : -0.5;
    filter.group = i % 7 - 1;  // -1 (any) .. 5 (no face has it: only the group -1 sector)
    if (i % 5 == 0) filter.group_set = (i / 5) % 32;  // sets of sectors 0-4 (0: unused)
    if (i % 11 == 0) filter.facing.setZero();
    if (i % 4 == 1) filter.max_distance = 0.5 + 0.01 * i;  // 0.5 .. 3.5 on a torus of radius 3
    auto accept = [&](int f) {
      if (filter.group_set != 0) {
        if (groups[f] >= 0 && ((filter.group_set >> groups[f]) & 1) == 0) return false;
      } else if (filter.group >= 0 && groups[f] >= 0 && groups[f] != filter.group) {
        return false;
      }
      return filter.facing.isZero() || index.face_normal(f).dot(filter.facing) > filter.min_cosine;
    };
    auto want = index.ClosestIf(q, accept);
    // Beyond max_distance nothing is admitted.
    if (want.face >= 0 && want.squared_distance > filter.max_distance * filter.max_distance) {
      want.face = -1;
    }
    const int hint = i % 2 == 0 && want.face >= 0 ? want.face : i % torus.num_faces();
    for (const auto& got : {index.ClosestIf(q, filter), index.ClosestIf(q, filter, hint)}) {
      ASSERT_EQ(got.face < 0, want.face < 0) << "query " << i;
      if (want.face < 0) continue;
      EXPECT_TRUE(accept(got.face));
      EXPECT_NEAR(got.squared_distance, want.squared_distance, 1e-12) << "query " << i;
      EXPECT_NEAR((got.point - q).squaredNorm(), got.squared_distance, 1e-9);
    }
    (want.face < 0 ? none : found) += 1;
  }
  // Both outcomes occur (a narrow normal cone on one sector admits nothing at times).
  EXPECT_GT(found, 100);
  EXPECT_GT(none, 0);
}

// The plain search's answer, unchanged by the plane bound and the per-slot corner copies:
// against the brute force over single-face indices on a rumpled sphere.
TEST(TriangleIndexTest, ClosestIfWithPredicateMatchesBruteForce) {
  mesh::TriMesh sphere = MakeSubdividedIcosphere(2, 1.0);
  for (int v = 0; v < sphere.num_vertices(); ++v) {
    sphere.positions.row(v) *= 1.0 + 0.2 * std::sin(7.0 * v);
  }
  const TriangleIndex index(sphere.positions, sphere.faces);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-2, 2);
  for (int i = 0; i < 40; ++i) {
    const Eigen::Vector3d q(u(rng), u(rng), u(rng));
    const auto plain = index.Closest(q);
    EXPECT_NEAR(plain.squared_distance, BruteForceSquaredDistance(sphere, q), 1e-12);
    const auto all = index.ClosestIf(
        q, [](int) { return true; }, i);
    EXPECT_NEAR(all.squared_distance, plain.squared_distance, 1e-12);
  }
}

// The pseudo-normals are computed on the first SignedDistance: from several threads at once,
// and through a copy made before any call, the signs are those of the original.
TEST(TriangleIndexTest, LazyPseudoNormalsAreSharedAndThreadSafe) {
  const mesh::TriMesh sphere = MakeSubdividedIcosphere(3, 1.0);
  const TriangleIndex index(sphere.positions, sphere.faces);
  const TriangleIndex copy = index;
  std::vector<double> inside(64), outside(64);
  util::ParallelFor(64, 4, [&](int i) {
    const Eigen::Vector3d dir = sphere.positions.row(i % sphere.num_vertices()).transpose();
    const TriangleIndex& which = i % 2 == 0 ? index : copy;
    inside[i] = which.SignedDistance(0.9 * dir);
    outside[i] = which.SignedDistance(1.1 * dir);
  });
  for (int i = 0; i < 64; ++i) {
    EXPECT_LT(inside[i], 0) << i;
    EXPECT_GT(outside[i], 0) << i;
  }
}

TEST(TriangleIndexTest, EmptyAndOutOfRangeFacesAreHarmless) {
  mesh::Positions p(3, 3);
  p << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  mesh::Triangles f(1, 3);
  f << 0, 1, 7;
  const TriangleIndex index(p, f);
  EXPECT_EQ(index.num_faces(), 0);
  EXPECT_EQ(index.Closest({0, 0, 0}).face, -1);
  EXPECT_EQ(index.SignedDistance({0, 0, 0}), std::numeric_limits<double>::infinity());
}

}  // namespace
}  // namespace tryon::geometry
