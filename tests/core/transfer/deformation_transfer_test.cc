#include "core/transfer/deformation_transfer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <random>
#include <string>
#include <thread>

#include <Eigen/Geometry>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/body/morph_target.h"
#include "core/geometry/primitives.h"
#include "core/mesh/obj_io.h"
#include "tests/test_data.h"

namespace tryon::transfer {
namespace {

using ::testing::HasSubstr;

// Largest vertex distance between `actual` and `expected`, relative to the bounding-box diagonal
// of `expected`.
double RelativeError(const mesh::Positions& actual, const mesh::Positions& expected) {
  const double diagonal = (expected.colwise().maxCoeff() - expected.colwise().minCoeff()).norm();
  return (actual - expected).rowwise().norm().maxCoeff() / diagonal;
}

// A smooth, strongly non-linear deformation: bend about the Z axis plus a twist about Y.
mesh::Positions BendAndTwist(const mesh::Positions& p, double bend, double twist) {
  mesh::Positions out(p.rows(), 3);
  for (Eigen::Index v = 0; v < p.rows(); ++v) {
    const double x = p(v, 0), y = p(v, 1), z = p(v, 2);
    const double a = twist * y;
    const double xt = x * std::cos(a) - z * std::sin(a);
    const double zt = x * std::sin(a) + z * std::cos(a);
    const double radius = 1.0 / bend;
    const double angle = y * bend;
    out.row(v) << (radius - xt) * -std::cos(angle) + radius, (radius - xt) * std::sin(angle), zt;
  }
  return out;
}

// Concatenates meshes (vertex indices shifted), keeping them as separate components.
mesh::TriMesh Concatenate(const std::vector<mesh::TriMesh>& parts) {
  mesh::TriMesh all;
  all.name = "combined";
  int vertices = 0, faces = 0;
  for (const auto& m : parts) {
    vertices += m.num_vertices();
    faces += m.num_faces();
  }
  all.positions.resize(vertices, 3);
  all.faces.resize(faces, 3);
  int v0 = 0, f0 = 0;
  for (const auto& m : parts) {
    all.positions.middleRows(v0, m.num_vertices()) = m.positions;
    all.faces.middleRows(f0, m.num_faces()) = m.faces.array() + v0;
    v0 += m.num_vertices();
    f0 += m.num_faces();
  }
  return all;
}

mesh::Positions Transform(const mesh::Positions& p, const Eigen::Matrix3d& a,
                          const Eigen::RowVector3d& t) {
  return (p * a.transpose()).rowwise() + t;
}

std::shared_ptr<const DeformationTransfer> PrepareOrDie(const mesh::TriMesh& target,
                                                        DeformationTransferOptions options = {},
                                                        const std::vector<double>& weights = {}) {
  auto prepared = DeformationTransfer::Prepare(target, weights, options);
  EXPECT_TRUE(prepared.ok()) << prepared.status();
  return prepared.ok() ? *prepared : nullptr;
}

TEST(DeformationTransferTest, IdentityReproducesTheDeformedSource) {
  mesh::TriMesh tube = geometry::MakeTube(48, 40, 0.2, 2.0);
  tube.name = "tube";
  const mesh::Positions deformed = BendAndTwist(tube.positions, 0.8, 1.2);
  for (bool eliminate : {true, false}) {
    const auto dt = PrepareOrDie(tube, {.eliminate_fourth_vertices = eliminate});
    ASSERT_NE(dt, nullptr);
    EXPECT_EQ(dt->num_components(), 1);
    EXPECT_EQ(dt->num_unknowns(), tube.num_vertices() - 1 + (eliminate ? 0 : tube.num_faces()));
    const auto result = dt->ApplySameTopology(tube.positions, deformed);
    ASSERT_TRUE(result.ok()) << result.status();
    const double error = RelativeError(*result, deformed);
    std::cout << "identity, tube " << tube.num_faces() << " faces, eliminate=" << eliminate
              << ": relative error " << error << "\n";
    EXPECT_LT(error, 1e-9);
  }
}

TEST(DeformationTransferTest, IdentityWithSeveralComponentsAndAnIsolatedVertex) {
  const mesh::TriMesh tube = geometry::MakeTube(24, 20, 0.2, 2.0);
  mesh::TriMesh sphere = geometry::MakeSubdividedIcosphere(3, 0.5);
  sphere.positions.rowwise() += Eigen::RowVector3d(3.0, 0.0, 0.0);
  mesh::TriMesh grid = geometry::MakeGrid(10, 6, 1.0, 0.6);
  grid.positions.rowwise() += Eigen::RowVector3d(-3.0, 1.0, 0.5);
  mesh::TriMesh point;
  point.positions = mesh::Positions(1, 3);
  point.positions << 0.0, 5.0, 0.0;
  mesh::TriMesh all = Concatenate({tube, sphere, grid, point});

  // Each component its own motion: bend, rotate + stretch, shear, translate.
  mesh::Positions deformed = all.positions;
  int v0 = 0;
  deformed.middleRows(v0, tube.num_vertices()) = BendAndTwist(tube.positions, 1.0, 0.5);
  v0 += tube.num_vertices();
  const Eigen::Matrix3d rotation =
      Eigen::AngleAxisd(0.9, Eigen::Vector3d(0, 1, 1).normalized()).toRotationMatrix();
  deformed.middleRows(v0, sphere.num_vertices()) =
      Transform(sphere.positions, rotation * Eigen::Vector3d(1.3, 0.8, 1.0).asDiagonal(),
                Eigen::RowVector3d(0.5, 2.0, -1.0));
  v0 += sphere.num_vertices();
  Eigen::Matrix3d shear = Eigen::Matrix3d::Identity();
  shear(0, 1) = 0.4;
  shear(2, 0) = 0.3;
  deformed.middleRows(v0, grid.num_vertices()) =
      Transform(grid.positions, shear, Eigen::RowVector3d(0, 0, 1));
  v0 += grid.num_vertices();
  deformed.row(v0) << 1.0, 6.0, -2.0;

  for (bool eliminate : {true, false}) {
    const auto dt = PrepareOrDie(all, {.eliminate_fourth_vertices = eliminate});
    ASSERT_NE(dt, nullptr);
    EXPECT_EQ(dt->num_components(), 4);
    EXPECT_EQ(dt->vertex_component().back(), 3);
    const auto result = dt->ApplySameTopology(all.positions, deformed);
    ASSERT_TRUE(result.ok()) << result.status();
    EXPECT_LT(RelativeError(*result, deformed), 1e-9) << "eliminate=" << eliminate;
    EXPECT_EQ(result->row(v0), deformed.row(v0));
  }
}

// A similarity (rotation, uniform scale, translation) has the same gradient on every triangle
// whatever its orientation, so transferred onto any target of the same topology it must
// reproduce the similarity of that target exactly. (A general affine map does not: Sumner's
// fourth vertex follows the deformed triangle's normal, which an anisotropic map does not
// send to A n, so S_j agrees with A only in the source triangle's plane; see the next test.)
TEST(DeformationTransferTest, SimilarityReproducedOnADifferentCurvedTarget) {
  const mesh::TriMesh source = geometry::MakeSubdividedIcosphere(4, 1.0);
  mesh::TriMesh target = source;
  target.name = "bumpy ellipsoid";
  for (int v = 0; v < target.num_vertices(); ++v) {
    const Eigen::Vector3d p = source.positions.row(v);
    const double bump = 1.0 + 0.15 * std::sin(3.0 * p.x()) * std::cos(2.0 * p.y());
    target.positions.row(v) = (bump * Eigen::Vector3d(1.6, 0.7, 1.1).cwiseProduct(p)).transpose();
  }
  target.positions.rowwise() += Eigen::RowVector3d(2.0, -1.0, 0.5);
  const Eigen::Matrix3d a =
      1.7 * Eigen::AngleAxisd(1.1, Eigen::Vector3d(1, -2, 0.5).normalized()).toRotationMatrix();
  const Eigen::RowVector3d t(0.3, 4.0, -2.0);
  const mesh::Positions deformed = Transform(source.positions, a, t);

  const Eigen::RowVector3d source_motion =
      deformed.colwise().mean() - source.positions.colwise().mean();
  const Eigen::RowVector3d target_centroid = target.positions.colwise().mean();
  const mesh::Positions expected =
      Transform(target.positions.rowwise() - target_centroid, a, target_centroid + source_motion);
  for (bool eliminate : {true, false}) {
    const auto dt = PrepareOrDie(target, {.eliminate_fourth_vertices = eliminate});
    ASSERT_NE(dt, nullptr);
    const auto result = dt->ApplySameTopology(source.positions, deformed);
    ASSERT_TRUE(result.ok()) << result.status();
    const double error = RelativeError(*result, expected);
    std::cout << "similarity on a different target (" << target.num_faces()
              << " faces): relative error " << error << "\n";
    EXPECT_LT(error, 1e-6);
  }
}

// Any affine map A x + t (shear, anisotropic scale) is reproduced on a different target whose
// triangles lie in the source triangles' planes: here two planar patches in different planes
// (two components), the target's vertices moved non-uniformly within each plane.
TEST(DeformationTransferTest, AffineMapReproducedOnADifferentTargetOfTheSameTopology) {
  mesh::TriMesh floor = geometry::MakeGrid(30, 20, 3.0, 2.0);  // z = 0
  mesh::TriMesh wall = geometry::MakeGrid(25, 25, 2.0, 2.0);   // moved to the plane x = 5
  const Eigen::Matrix3d to_wall =
      Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  wall.positions = Transform(wall.positions, to_wall, Eigen::RowVector3d(5.0, 0.0, 1.0));
  const mesh::TriMesh source = Concatenate({floor, wall});

  // In-plane warps: the floor in (x, y), the wall in (y, z).
  mesh::TriMesh target = source;
  target.name = "warped patches";
  for (int v = 0; v < floor.num_vertices(); ++v) {
    const double x = source.positions(v, 0), y = source.positions(v, 1);
    target.positions(v, 0) = 1.3 * x + 0.15 * std::sin(2.0 * y);
    target.positions(v, 1) = 0.8 * y + 0.05 * x * x;
  }
  for (int v = floor.num_vertices(); v < source.num_vertices(); ++v) {
    const double y = source.positions(v, 1), z = source.positions(v, 2);
    target.positions(v, 1) = y + 0.2 * std::sin(z);
    target.positions(v, 2) = 1.5 * z + 0.1 * y * y;
  }

  Eigen::Matrix3d a;
  a << 1.4, 0.3, -0.2, 0.1, 0.7, 0.5, -0.3, 0.2, 1.9;  // det > 0, anisotropic, sheared
  const Eigen::RowVector3d t(1.0, -2.0, 3.0);
  const mesh::Positions deformed = Transform(source.positions, a, t);

  const auto dt = PrepareOrDie(target);
  ASSERT_NE(dt, nullptr);
  ASSERT_EQ(dt->num_components(), 2);
  const auto result = dt->ApplySameTopology(source.positions, deformed);
  ASSERT_TRUE(result.ok()) << result.status();
  // Per component: A about the target's centroid, moved by the source component's mean motion.
  mesh::Positions expected(target.num_vertices(), 3);
  for (auto [v0, n] :
       {std::pair{0, floor.num_vertices()}, std::pair{floor.num_vertices(), wall.num_vertices()}}) {
    const Eigen::RowVector3d motion = deformed.middleRows(v0, n).colwise().mean() -
                                      source.positions.middleRows(v0, n).colwise().mean();
    const Eigen::RowVector3d centroid = target.positions.middleRows(v0, n).colwise().mean();
    expected.middleRows(v0, n) =
        Transform(target.positions.middleRows(v0, n).rowwise() - centroid, a, centroid + motion);
  }
  const double error = RelativeError(*result, expected);
  std::cout << "general affine on an in-plane-warped target: relative error " << error << "\n";
  EXPECT_LT(error, 1e-6);
}

// The same holds on a closed curved surface when the target's triangles are parallel to the
// source's: here a scaled and moved copy of the source sphere, and a general affine map.
TEST(DeformationTransferTest, AffineMapReproducedOnAScaledCurvedTarget) {
  const mesh::TriMesh source = geometry::MakeSubdividedIcosphere(4, 1.0);
  mesh::TriMesh target = source;
  target.name = "scaled sphere";
  target.positions = (1.3 * source.positions).rowwise() + Eigen::RowVector3d(-2, 1, 0);
  Eigen::Matrix3d a;
  a << 1.4, 0.3, -0.2, 0.1, 0.7, 0.5, -0.3, 0.2, 1.9;
  const Eigen::RowVector3d t(1.0, -2.0, 3.0);
  const mesh::Positions deformed = Transform(source.positions, a, t);
  const auto dt = PrepareOrDie(target);
  ASSERT_NE(dt, nullptr);
  const auto result = dt->ApplySameTopology(source.positions, deformed);
  ASSERT_TRUE(result.ok()) << result.status();
  const Eigen::RowVector3d motion = deformed.colwise().mean() - source.positions.colwise().mean();
  const Eigen::RowVector3d centroid = target.positions.colwise().mean();
  const mesh::Positions expected =
      Transform(target.positions.rowwise() - centroid, a, centroid + motion);
  EXPECT_LT(RelativeError(*result, expected), 1e-6);
}

TEST(DeformationTransferTest, EliminatedAndFullSystemsGiveTheSameMinimiser) {
  // A target that is not the source, so the fit is a genuine least-squares compromise.
  const mesh::TriMesh source = geometry::MakeTube(32, 24, 0.3, 2.0);
  mesh::TriMesh target = source;
  target.name = "flared tube";
  for (int v = 0; v < target.num_vertices(); ++v) {
    const double y = target.positions(v, 1);
    target.positions(v, 0) *= 1.0 + 0.4 * y;
    target.positions(v, 2) *= 1.0 + 0.1 * std::sin(3.0 * y);
  }
  const mesh::Positions deformed = BendAndTwist(source.positions, 0.9, 0.7);
  std::vector<double> weights(target.num_faces());
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> uniform(0.2, 3.0);
  for (double& w : weights) w = uniform(rng);
  const auto reduced = PrepareOrDie(target, {.eliminate_fourth_vertices = true}, weights);
  const auto full = PrepareOrDie(target, {.eliminate_fourth_vertices = false}, weights);
  ASSERT_NE(reduced, nullptr);
  ASSERT_NE(full, nullptr);
  const auto a = reduced->ApplySameTopology(source.positions, deformed);
  const auto b = full->ApplySameTopology(source.positions, deformed);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_LT(RelativeError(*a, *b), 1e-9);
  EXPECT_LT(reduced->memory_bytes(), full->memory_bytes());
}

TEST(DeformationTransferTest, FaceWeightsIncludingZerosKeepAnExactSolution) {
  mesh::TriMesh tube = geometry::MakeTube(32, 24, 0.3, 2.0);
  const mesh::Positions deformed = BendAndTwist(tube.positions, 0.9, 0.7);
  std::vector<double> weights(tube.num_faces());
  for (int f = 0; f < tube.num_faces(); ++f) weights[f] = f % 7 == 0 ? 0.0 : 1.0 + (f % 5);
  const auto dt = PrepareOrDie(tube, {}, weights);
  ASSERT_NE(dt, nullptr);
  const auto result = dt->ApplySameTopology(tube.positions, deformed);
  ASSERT_TRUE(result.ok());
  EXPECT_LT(RelativeError(*result, deformed), 1e-8);
}

TEST(DeformationTransferTest, ComponentOffsetsPlaceEachComponentsCentroid) {
  mesh::TriMesh a = geometry::MakeSubdividedIcosphere(2, 1.0);
  mesh::TriMesh b = geometry::MakeTube(12, 6, 0.5, 1.0);
  b.positions.rowwise() += Eigen::RowVector3d(4, 0, 0);
  const mesh::TriMesh all = Concatenate({a, b});
  const auto dt = PrepareOrDie(all);
  ASSERT_NE(dt, nullptr);
  const DeformationGradients identity(all.num_faces(), Eigen::Matrix3d::Identity());
  const std::vector<Eigen::Vector3d> offsets = {{1, 2, 3}, {-1, 0, 0.5}};
  const auto result = dt->Apply(identity, offsets);
  ASSERT_TRUE(result.ok());
  const int na = a.num_vertices();
  EXPECT_LT((result->topRows(na).rowwise() - Eigen::RowVector3d(1, 2, 3) - a.positions)
                .cwiseAbs()
                .maxCoeff(),
            1e-10);
  EXPECT_LT((result->bottomRows(b.num_vertices()).rowwise() - Eigen::RowVector3d(-1, 0, 0.5) -
             b.positions)
                .cwiseAbs()
                .maxCoeff(),
            1e-10);
  // No offsets: the reference stays where it is.
  const auto still = dt->Apply(identity);
  ASSERT_TRUE(still.ok());
  EXPECT_LT((*still - all.positions).cwiseAbs().maxCoeff(), 1e-10);
}

TEST(DeformationTransferTest, PrepareRejectsBadTargets) {
  mesh::TriMesh grid = geometry::MakeGrid(4, 4, 1.0, 1.0);
  grid.name = "target";
  // Move vertex 6 onto the segment 0-12 -> face 10 (0, 6, 12)? Make a collinear face instead:
  mesh::TriMesh degenerate = grid;
  const int f = 9;
  const int a = degenerate.faces(f, 0), b = degenerate.faces(f, 1), c = degenerate.faces(f, 2);
  degenerate.positions.row(c) = 0.5 * (degenerate.positions.row(a) + degenerate.positions.row(b));
  auto status = DeformationTransfer::Prepare(degenerate).status();
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(status.message(), HasSubstr("mesh 'target'"));
  EXPECT_THAT(status.message(), HasSubstr("degenerate"));
  EXPECT_THAT(status.message(), HasSubstr("face "));

  mesh::TriMesh repeated = grid;
  repeated.faces.row(3) << 5, 5, 6;
  status = DeformationTransfer::Prepare(repeated).status();
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(status.message(), HasSubstr("face 3 (vertices 5, 5, 6) is degenerate"));

  mesh::TriMesh out_of_range = grid;
  out_of_range.faces(2, 1) = 1000;
  status = DeformationTransfer::Prepare(out_of_range).status();
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(status.message(), HasSubstr("face 2 has vertex index 1000 out of range"));

  mesh::TriMesh nan = grid;
  nan.positions(7, 1) = std::nan("");
  EXPECT_THAT(DeformationTransfer::Prepare(nan).status().message(),
              HasSubstr("vertex 7 has a non-finite coordinate"));

  mesh::TriMesh empty;
  empty.name = "empty";
  EXPECT_EQ(DeformationTransfer::Prepare(empty).status().code(),
            absl::StatusCode::kInvalidArgument);

  EXPECT_THAT(DeformationTransfer::Prepare(grid, {1.0, 2.0}).status().message(),
              HasSubstr("2 face weights given for 32 faces"));
  std::vector<double> weights(grid.num_faces(), 1.0);
  weights[4] = -1.0;
  EXPECT_THAT(DeformationTransfer::Prepare(grid, weights).status().message(),
              HasSubstr("face 4 has weight -1"));
  EXPECT_THAT(DeformationTransfer::Prepare(grid, std::vector<double>(grid.num_faces(), 0.0))
                  .status()
                  .message(),
              HasSubstr("all face weights are zero"));
}

TEST(DeformationTransferTest, ApplyRejectsBadInputs) {
  const mesh::TriMesh sphere = geometry::MakeSubdividedIcosphere(1, 1.0);
  const auto dt = PrepareOrDie(sphere);
  ASSERT_NE(dt, nullptr);
  DeformationGradients gradients(sphere.num_faces(), Eigen::Matrix3d::Identity());
  EXPECT_THAT(dt->Apply(DeformationGradients(3)).status().message(),
              HasSubstr("3 gradients given for 80 faces"));
  EXPECT_THAT(dt->Apply(gradients, {{0, 0, 0}, {1, 1, 1}}).status().message(),
              HasSubstr("2 component offsets given for 1 components"));
  gradients[17](1, 2) = std::nan("");
  EXPECT_THAT(dt->Apply(gradients).status().message(),
              HasSubstr("gradient of face 17 is not finite"));
  EXPECT_EQ(dt->ApplySameTopology(sphere.positions, sphere.positions.topRows(10)).status().code(),
            absl::StatusCode::kInvalidArgument);

  mesh::Positions collapsed = sphere.positions;
  collapsed.row(sphere.faces(5, 0)) = collapsed.row(sphere.faces(5, 1));
  const auto bad = ComputeDeformationGradients(collapsed, sphere.positions, sphere.faces);
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(bad.status().message(), HasSubstr("degenerate"));
  // A deformed triangle may collapse: its gradient stays finite.
  const auto collapsing = ComputeDeformationGradients(sphere.positions, collapsed, sphere.faces);
  ASSERT_TRUE(collapsing.ok());
  for (const auto& g : *collapsing) EXPECT_TRUE(g.allFinite());
}

TEST(DeformationTransferTest, HonoursCancellationAndDeadlines) {
  const mesh::TriMesh sphere = geometry::MakeSubdividedIcosphere(3, 1.0);
  util::CancelToken cancelled;
  cancelled.Cancel();
  EXPECT_EQ(DeformationTransfer::Prepare(sphere, {}, cancelled).status().code(),
            absl::StatusCode::kCancelled);
  const util::CancelToken expired(util::CancelToken::Clock::now() - std::chrono::seconds(1));
  EXPECT_EQ(DeformationTransfer::Prepare(sphere, {}, expired).status().code(),
            absl::StatusCode::kDeadlineExceeded);
  const auto dt = PrepareOrDie(sphere);
  ASSERT_NE(dt, nullptr);
  const DeformationGradients identity(sphere.num_faces(), Eigen::Matrix3d::Identity());
  EXPECT_EQ(dt->Apply(identity, {}, cancelled).status().code(), absl::StatusCode::kCancelled);
  EXPECT_EQ(dt->ApplySameTopology(sphere.positions, sphere.positions, cancelled).status().code(),
            absl::StatusCode::kCancelled);
}

TEST(DeformationTransferTest, ConcurrentAppliesOnOneSharedTarget) {
  const mesh::TriMesh tube = geometry::MakeTube(64, 48, 0.3, 2.0);
  const auto dt = PrepareOrDie(tube);
  ASSERT_NE(dt, nullptr);
  constexpr int kPoses = 8;
  std::vector<mesh::Positions> poses, expected;
  for (int k = 0; k < kPoses; ++k) {
    poses.push_back(BendAndTwist(tube.positions, 0.2 + 0.1 * k, 0.1 * k));
    auto result = dt->ApplySameTopology(tube.positions, poses.back());
    ASSERT_TRUE(result.ok());
    expected.push_back(*result);
  }
  std::vector<int> mismatches(4, 0);
  std::vector<std::thread> workers;
  for (int w = 0; w < 4; ++w) {
    workers.emplace_back([&, w] {
      for (int round = 0; round < 3; ++round) {
        for (int k = 0; k < kPoses; ++k) {
          const int pose = (k + w) % kPoses;
          auto result = dt->ApplySameTopology(tube.positions, poses[pose]);
          if (!result.ok() || *result != expected[pose]) ++mismatches[w];
        }
      }
    });
  }
  for (auto& worker : workers) worker.join();
  EXPECT_EQ(mismatches, std::vector<int>(4, 0));
}

TEST(DeformationTransferTest, MemoryEstimateIsDominatedByTheFactor) {
  const auto small = PrepareOrDie(geometry::MakeMeshWithTriangles(2000));
  const auto large = PrepareOrDie(geometry::MakeMeshWithTriangles(20000));
  ASSERT_NE(small, nullptr);
  ASSERT_NE(large, nullptr);
  EXPECT_GE(large->memory_bytes(), static_cast<size_t>(large->factor_nonzeros()) * 12);
  EXPECT_GT(large->memory_bytes(), 5 * small->memory_bytes());
  // Not wildly more than the factor plus ~150 bytes of per-face data.
  EXPECT_LT(large->memory_bytes(),
            static_cast<size_t>(large->factor_nonzeros()) * 12 + 200 * 20000 + 100000);
}

// Real data: MakeHuman's base body. Source reference = base, source deformed = base + the
// waist-circumference target, target = base + the young caucasian female target. The reference
// answer is "female + the waist offsets": MakeHuman's own way of combining targets.
TEST(DeformationTransferTest, MakeHumanWaistOntoFemaleBody) {
  TRYON_REQUIRE_DATA("makehuman/base.obj");
  TRYON_REQUIRE_DATA("makehuman/targets/measure/measure-waist-circ-incr.target");
  TRYON_REQUIRE_DATA("makehuman/targets/macrodetails/caucasian-female-young.target");
  // base.obj and its targets are in decimetres; tryon works in millimetres.
  constexpr double kDecimetresToMillimetres = 100.0;

  auto base = mesh::ReadObj(tryon::testing::DataPath("makehuman/base.obj"));
  ASSERT_TRUE(base.ok()) << base.status();
  const int num_vertices = base->num_vertices();
  auto waist = body::ReadMorphTarget(
      tryon::testing::DataPath("makehuman/targets/measure/measure-waist-circ-incr.target"),
      num_vertices);
  auto female = body::ReadMorphTarget(
      tryon::testing::DataPath("makehuman/targets/macrodetails/caucasian-female-young.target"),
      num_vertices);
  ASSERT_TRUE(waist.ok()) << waist.status();
  ASSERT_TRUE(female.ok()) << female.status();

  mesh::Positions source_deformed = base->positions;
  mesh::Positions target_positions = base->positions;
  ASSERT_TRUE(body::ApplyMorphTarget(*waist, 1.0, source_deformed).ok());
  ASSERT_TRUE(body::ApplyMorphTarget(*female, 1.0, target_positions).ok());
  mesh::Positions expected = target_positions;
  ASSERT_TRUE(body::ApplyMorphTarget(*waist, 1.0, expected).ok());
  const mesh::Positions source_reference = base->positions * kDecimetresToMillimetres;
  source_deformed *= kDecimetresToMillimetres;
  expected *= kDecimetresToMillimetres;
  mesh::TriMesh target = *base;
  target.name = "makehuman female";
  target.positions = target_positions * kDecimetresToMillimetres;

  const auto t0 = std::chrono::steady_clock::now();
  auto dt = DeformationTransfer::Prepare(target);
  ASSERT_TRUE(dt.ok()) << dt.status();
  const auto t1 = std::chrono::steady_clock::now();
  auto result = (*dt)->ApplySameTopology(source_reference, source_deformed);
  ASSERT_TRUE(result.ok()) << result.status();
  const auto t2 = std::chrono::steady_clock::now();

  // The body group ("body", the skin) against everything else (helpers, joint cubes).
  std::vector<bool> in_body(num_vertices, false);
  const auto body_label = std::find(base->label_names.begin(), base->label_names.end(), "body") -
                          base->label_names.begin();
  ASSERT_LT(body_label, static_cast<long>(base->label_names.size()));
  for (int f = 0; f < base->num_faces(); ++f) {
    if (base->face_labels[f] != body_label) continue;
    for (int k = 0; k < 3; ++k) in_body[base->faces(f, k)] = true;
  }
  const Eigen::VectorXd error = (*result - expected).rowwise().norm();
  const Eigen::VectorXd offset = (source_deformed - source_reference).rowwise().norm();
  double body_sum = 0, body_max = 0, moved_offset_sum = 0, moved_error_sum = 0;
  int body_count = 0, moved = 0;
  for (int v = 0; v < num_vertices; ++v) {
    if (in_body[v]) {
      body_sum += error[v];
      body_max = std::max(body_max, error[v]);
      ++body_count;
    }
    if (offset[v] > 0) {
      moved_offset_sum += offset[v];
      moved_error_sum += error[v];
      ++moved;
    }
  }
  // Components the waist target leaves alone must stay exactly where the target has them.
  const std::vector<int>& component = (*dt)->vertex_component();
  std::vector<bool> component_moves((*dt)->num_components(), false);
  for (int v = 0; v < num_vertices; ++v) {
    if (offset[v] > 0) component_moves[component[v]] = true;
  }
  double still_max = 0;
  int still_components = 0;
  for (int c = 0; c < (*dt)->num_components(); ++c) still_components += !component_moves[c];
  for (int v = 0; v < num_vertices; ++v) {
    if (!component_moves[component[v]]) still_max = std::max(still_max, error[v]);
  }

  const double mean_all = error.mean(), max_all = error.maxCoeff();
  const double mean_body = body_sum / body_count;
  const double mean_offset = moved_offset_sum / moved;
  std::cout << "MakeHuman waist -> female: " << num_vertices << " vertices, " << base->num_faces()
            << " triangles, " << (*dt)->num_components() << " components (" << still_components
            << " not moved by the waist target)\n"
            << "  prepare " << std::chrono::duration<double, std::milli>(t1 - t0).count()
            << " ms, apply " << std::chrono::duration<double, std::milli>(t2 - t1).count()
            << " ms\n"
            << "  waist offsets: " << moved << " vertices, mean " << mean_offset << " mm, max "
            << offset.maxCoeff() << " mm (the female target itself moves vertices by "
            << (target.positions - source_reference).rowwise().norm().mean() << " mm on average)\n"
            << "  error all: mean " << mean_all << " mm, max " << max_all << " mm\n"
            << "  error on the moved vertices: mean " << moved_error_sum / moved << " mm\n"
            << "  error body (" << body_count << " vertices): mean " << mean_body << " mm, max "
            << body_max << " mm\n"
            << "  error on unmoved components: max " << still_max << " mm\n";
  RecordProperty("mean_error_mm", std::to_string(mean_all));
  RecordProperty("max_error_mm", std::to_string(max_all));
  RecordProperty("body_mean_error_mm", std::to_string(mean_body));
  RecordProperty("body_max_error_mm", std::to_string(body_max));

  // base.obj: 172 groups, 154 connected components (some groups share vertices); each is pinned
  // and translated on its own. The 151 the waist target does not touch get identity gradients
  // and zero offsets, so they must come back exactly as the target has them.
  EXPECT_GE((*dt)->num_components(), 140);
  EXPECT_LE((*dt)->num_components(), 180);
  EXPECT_LT(still_max, 1e-6);
  // The bounds. Deformation transfer moves gradients, not offsets: the waist target's gradients
  // were authored on the base body, and the female body's waist has other triangle shapes and
  // orientations (the female target moves vertices by ~57 mm on average), so applying them there
  // is not the same as adding the offsets; the gradient mismatch also integrates into a small
  // low-frequency drift over the whole component (the head and feet move slightly, the centroid
  // is kept). Measured (Release, both formulations alike): all vertices mean 0.69 / max 3.68 mm
  // (max on helper-tights), body mean 0.68 / max 2.87 mm, against waist offsets of mean 10.5 /
  // max 32.3 mm. Bounds are ~1.5x the measurement: a regression in the method (wrong frames,
  // anchoring, component offsets, weights) shows up as errors of the size of the offsets
  // themselves (10-30 mm) or of the female target (~57 mm), far outside them.
  EXPECT_LT(mean_all, 1.0);
  EXPECT_LT(max_all, 5.5);
  EXPECT_LT(mean_body, 1.0);
  EXPECT_LT(body_max, 4.5);
  // Sumner's V + F formulation gives the same minimiser on real data.
  auto full = DeformationTransfer::Prepare(target, {}, {.eliminate_fourth_vertices = false});
  ASSERT_TRUE(full.ok()) << full.status();
  auto full_result = (*full)->ApplySameTopology(source_reference, source_deformed);
  ASSERT_TRUE(full_result.ok());
  EXPECT_LT((*full_result - *result).rowwise().norm().maxCoeff(), 1e-6);
  // And relative to what is transferred: the error is a small part of the waist change.
  EXPECT_LT(moved_error_sum / moved, 0.2 * mean_offset);
  EXPECT_LT(max_all, 0.2 * offset.maxCoeff());
}

}  // namespace
}  // namespace tryon::transfer
