#include "core/correspondence/nonrigid_icp.h"

#include <algorithm>
#include <cmath>
#include <iostream>
#include <vector>

#include <gtest/gtest.h>

#include "core/geometry/primitives.h"
#include "core/geometry/triangle_index.h"
#include "tests/core/correspondence/test_meshes.h"

namespace tryon::correspondence {
namespace {

using testing::BentTubes;
using testing::MakeBentTubes;
using testing::MakeCube;
using testing::NearestVertex;

double MaxDistanceToSurface(const mesh::Positions& points, const mesh::TriMesh& surface) {
  const geometry::TriangleIndex index(surface.positions, surface.faces);
  double worst = 0.0;
  for (Eigen::Index v = 0; v < points.rows(); ++v) {
    worst = std::max(worst, std::sqrt(index.Closest(points.row(v).transpose()).squared_distance));
  }
  return worst;
}

std::vector<Marker> CornerMarkers(const mesh::TriMesh& source, const mesh::TriMesh& target,
                                  const Eigen::RowVector3d& target_scale) {
  std::vector<Marker> markers;
  for (int corner = 0; corner < 8; ++corner) {
    const Eigen::RowVector3d p(corner & 1 ? 1 : -1, corner & 2 ? 1 : -1, corner & 4 ? 1 : -1);
    markers.push_back(
        {NearestVertex(source, p), NearestVertex(target, p.cwiseProduct(target_scale))});
  }
  return markers;
}

// A 4x4-subdivided cube onto a 5x5-subdivided box stretched to 2 x 1 x 0.5 times the cube
// (different vertex count and triangulation), with its 8 corners as markers.
TEST(NonRigidIcpTest, CubeLandsOnStretchedBox) {
  const mesh::TriMesh source = MakeCube(4, "cube");
  mesh::TriMesh target = MakeCube(5, "box");
  const Eigen::RowVector3d scale(2.0, 1.0, 0.5);
  for (int v = 0; v < target.num_vertices(); ++v) {
    target.positions.row(v) = target.positions.row(v).cwiseProduct(scale);
  }
  const std::vector<Marker> markers = CornerMarkers(source, target, scale);
  for (FourthVertices mode : {FourthVertices::kUnknowns, FourthVertices::kFromPositions}) {
    SCOPED_TRACE(static_cast<int>(mode));
    NonRigidIcpOptions options;
    options.fourth_vertices = mode;
    absl::StatusOr<NonRigidIcpResult> result = NonRigidIcp(source, target, markers, options);
    ASSERT_TRUE(result.ok()) << result.status();
    EXPECT_EQ(result->iterations, 12);
    // Automatic solves: Sumner's unknowns are factored once per step, the lagged mode factors at
    // most the markers-only system and solves the steps by CG.
    if (mode == FourthVertices::kUnknowns) {
      EXPECT_EQ(result->factorizations, 5);
    } else {
      EXPECT_LE(result->factorizations, 1);
      EXPECT_GT(result->cg_iterations, 0);
    }
    ASSERT_EQ(result->mean_distance.size(), 13u);
    // Markers are exact.
    for (const Marker& m : markers) {
      EXPECT_EQ(result->deformed.row(m.source), target.positions.row(m.target));
    }
    // The markers-only solve already finds most of the stretch (a constant gradient has no
    // smoothness energy, and the identity term is weak), leaving ~1e-3 between the cube's faces and
    // the box's (measured 6.9e-4); the closest-point steps remove the rest: at wc = 5000 (per
    // squared mean edge length, 0.43) the solve is exact to ~1e-6 (measured max 1.4e-6), so 1e-4
    // (1e-4 of the box's smallest side) is a comfortable bound.
    const double final_max = MaxDistanceToSurface(result->deformed, target);
    std::cout << "mode " << static_cast<int>(mode) << " cube -> box: mean distance "
              << result->mean_distance.front() << " -> " << result->mean_distance.back() << ", max "
              << final_max << "\n";
    if (mode == FourthVertices::kUnknowns) {
      EXPECT_GT(result->mean_distance.front(), 1e-4);
      EXPECT_LT(result->mean_distance.back(), 1e-5);
      EXPECT_LT(final_max, 1e-4);
    } else {
      // Lagged fourth vertices are the triangles' own scaled normals, which the stretch makes
      // differ across the box's 90-degree edges; that fixed point stays off the box there
      // (measured 3.1e-4 mean, 3.1e-3 max, at the edges): bounded at 1e-3 and 1e-2.
      EXPECT_LT(result->mean_distance.back(), 1e-3);
      EXPECT_LT(final_max, 1e-2);
    }
    EXPECT_TRUE(result->unmatched_vertices.empty());
  }
}

// The conjugate-gradient steps reach the same result as one factorisation per step.
TEST(NonRigidIcpTest, IterativeStepsMatchDirectSolves) {
  const BentTubes tubes = MakeBentTubes();
  const mesh::TriMesh& source = tubes.thin;
  const mesh::TriMesh& target = tubes.thick;
  const std::vector<Marker> markers = {{0, 0}, {8, 12}, {24 * 16 + 4, 30 * 24 + 6}};
  for (FourthVertices mode : {FourthVertices::kUnknowns, FourthVertices::kFromPositions}) {
    NonRigidIcpOptions options;
    options.fourth_vertices = mode;
    options.solves = IcpSolves::kConjugateGradients;
    absl::StatusOr<NonRigidIcpResult> iterative = NonRigidIcp(source, target, markers, options);
    options.solves = IcpSolves::kFactor;
    absl::StatusOr<NonRigidIcpResult> direct = NonRigidIcp(source, target, markers, options);
    ASSERT_TRUE(iterative.ok() && direct.ok());
    EXPECT_EQ(direct->factorizations, 5);
    EXPECT_LE(iterative->factorizations, 1);
    EXPECT_LT((iterative->deformed - direct->deformed).rowwise().norm().maxCoeff(), 1e-7);
  }
}

// The markers-only solve is factored or solved by CG, whichever the symbolic analysis predicts
// to be cheaper. Dense markers (every other vertex of a tube): the free vertices have almost no
// fill, the factor wins. 100 markers on a 10k-vertex torus (a grid closed both ways, where the
// factor fills in): the decision follows the prediction (with CHOLMOD's nested dissection the
// factor is predicted cheaper here too; with Eigen's AMD it was 1.7x the CG budget), and when
// both paths are forced they agree. Either way the result is that of one factorisation per step.
TEST(NonRigidIcpTest, MarkersOnlySolveFactorsOrIteratesByPredictedCost) {
  {
    const mesh::TriMesh source = geometry::MakeTube(16, 24, 1.0, 10.0);
    const mesh::TriMesh target = geometry::MakeTube(16, 24, 1.3, 10.0);
    std::vector<Marker> markers;
    for (int v = 0; v < source.num_vertices(); v += 2) markers.push_back({v, v});
    NonRigidIcpOptions options;
    options.fourth_vertices = FourthVertices::kFromPositions;  // the CG path
    absl::StatusOr<NonRigidIcpResult> iterative = NonRigidIcp(source, target, markers, options);
    options.solves = IcpSolves::kFactor;
    absl::StatusOr<NonRigidIcpResult> direct = NonRigidIcp(source, target, markers, options);
    ASSERT_TRUE(iterative.ok() && direct.ok());
    EXPECT_LT(iterative->markers_only_factor_flops, iterative->markers_only_cg_flops);
    EXPECT_EQ(iterative->factorizations, 1);
    EXPECT_LT((iterative->deformed - direct->deformed).rowwise().norm().maxCoeff(), 1e-7);
  }
  {
    const mesh::TriMesh source = geometry::MakeTorus(140, 70, 3.0, 1.0);
    mesh::TriMesh target = source;
    target.positions.col(2) *= 1.2;  // a thicker torus, the same vertex order
    std::vector<Marker> markers;
    for (int v = 0; v < source.num_vertices(); v += 97) markers.push_back({v, v});
    NonRigidIcpOptions options;
    options.fourth_vertices = FourthVertices::kFromPositions;  // the CG path
    options.closest_weight_steps = 2;  // enough to exercise the CG steps; keeps the test short
    options.iterations_per_step = 2;
    absl::StatusOr<NonRigidIcpResult> iterative = NonRigidIcp(source, target, markers, options);
    options.solves = IcpSolves::kFactor;
    absl::StatusOr<NonRigidIcpResult> direct = NonRigidIcp(source, target, markers, options);
    ASSERT_TRUE(iterative.ok() && direct.ok());
    ASSERT_GT(iterative->markers_only_factor_flops, 0);
    ASSERT_GT(iterative->markers_only_cg_flops, 0);
    const bool factor_cheaper =
        iterative->markers_only_factor_flops < iterative->markers_only_cg_flops;
    std::cout << "torus markers-only solve: factor " << iterative->markers_only_factor_flops
              << " against CG " << iterative->markers_only_cg_flops << " multiply-adds\n";
    EXPECT_EQ(iterative->factorizations, factor_cheaper ? 1 : 0);
    // Relative to the torus' minor radius 1, as the tube test above.
    EXPECT_LT((iterative->deformed - direct->deformed).rowwise().norm().maxCoeff(), 1e-7);
  }
}

// kAutomatic: Sumner's unknowns are factored once per step (CG would need thousands of
// iterations), lagged fourth vertices go by CG.
TEST(NonRigidIcpTest, AutomaticSolvesFactorTheUnknownsAndIterateTheLaggedMode) {
  const BentTubes tubes = MakeBentTubes();
  const std::vector<Marker> markers = {{0, 0}, {8, 12}, {24 * 16 + 4, 30 * 24 + 6}};
  NonRigidIcpOptions options;
  ASSERT_EQ(options.fourth_vertices, FourthVertices::kUnknowns);
  ASSERT_EQ(options.solves, IcpSolves::kAutomatic);
  absl::StatusOr<NonRigidIcpResult> unknowns =
      NonRigidIcp(tubes.thin, tubes.thick, markers, options);
  ASSERT_TRUE(unknowns.ok()) << unknowns.status();
  EXPECT_EQ(unknowns->factorizations, 1 + options.closest_weight_steps);
  EXPECT_EQ(unknowns->cg_iterations, 0);
  options.fourth_vertices = FourthVertices::kFromPositions;
  absl::StatusOr<NonRigidIcpResult> lagged = NonRigidIcp(tubes.thin, tubes.thick, markers, options);
  ASSERT_TRUE(lagged.ok()) << lagged.status();
  EXPECT_LE(lagged->factorizations, 1);
  EXPECT_GT(lagged->cg_iterations, 0);
}

// A bent thin tube onto a bent thicker tube of another resolution, markers at both end rings.
TEST(NonRigidIcpTest, BentTubeLandsOnThickerTube) {
  const BentTubes tubes = MakeBentTubes();
  const mesh::TriMesh& source = tubes.thin;
  const mesh::TriMesh& target = tubes.thick;
  const std::vector<Marker>& markers = tubes.end_rings;
  for (FourthVertices mode : {FourthVertices::kUnknowns, FourthVertices::kFromPositions}) {
    SCOPED_TRACE(static_cast<int>(mode));
    NonRigidIcpOptions options;
    options.fourth_vertices = mode;
    absl::StatusOr<NonRigidIcpResult> result = NonRigidIcp(source, target, markers, options);
    ASSERT_TRUE(result.ok()) << result.status();
    const double final_max = MaxDistanceToSurface(result->deformed, target);
    std::cout << "mode " << static_cast<int>(mode) << " tube -> thicker tube: mean distance "
              << result->mean_distance.front() << " -> " << result->mean_distance.back() << ", max "
              << final_max << "\n";
    // The radii differ by 0.4; after the markers-only solve (the identity term keeps the
    // tube's width) the mean distance is 0.16; the closest-point steps end within 1e-5 on average
    // and 3e-5 at worst (measured 8.9e-6, 3.0e-5): bounded at 1e-4 / 1e-3 of the radius 1.4.
    EXPECT_GT(result->mean_distance.front(), 0.1);
    EXPECT_LT(result->mean_distance.back(), 1.4e-4);
    EXPECT_LT(final_max, 1.4e-3);
  }
}

// Several components (each with a marker), a hole, a non-manifold fin: runs and lands.
TEST(NonRigidIcpTest, ToleratesComponentsHolesAndNonManifoldEdges) {
  mesh::TriMesh one = MakeCube(3);
  mesh::TriMesh source;
  source.name = "two cubes";
  const int nv = one.num_vertices();
  source.positions.resize(2 * nv + 1, 3);
  source.positions.topRows(nv) = one.positions;
  source.positions.middleRows(nv, nv) = one.positions.rowwise() + Eigen::RowVector3d(5, 0, 0);
  source.positions.row(2 * nv) << 0.0, 0.0, 3.0;  // the fin's apex
  // Drop two faces of the first cube (a hole), keep the rest, add a fin on an edge of face 0.
  std::vector<Eigen::RowVector3i> tris;
  for (int f = 2; f < one.num_faces(); ++f) tris.push_back(one.faces.row(f));
  for (int f = 0; f < one.num_faces(); ++f) {
    tris.push_back(one.faces.row(f) + Eigen::RowVector3i::Constant(nv));
  }
  tris.emplace_back(one.faces(5, 0), one.faces(5, 1), 2 * nv);
  source.faces.resize(tris.size(), 3);
  for (size_t f = 0; f < tris.size(); ++f) source.faces.row(f) = tris[f];
  mesh::TriMesh target = source;
  target.name = "two cubes, moved";
  target.positions.array() *= 1.1;
  std::vector<Marker> markers = {{0, 0}, {nv, nv}, {nv + 7, nv + 7}};
  absl::StatusOr<NonRigidIcpResult> result = NonRigidIcp(source, target, markers);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_TRUE(result->deformed.allFinite());
  EXPECT_LT(result->mean_distance.back(), 0.01);
}

TEST(NonRigidIcpTest, RejectsBadMarkers) {
  const mesh::TriMesh source = MakeCube(2, "src");
  const mesh::TriMesh target = MakeCube(3, "dst");
  auto message = [&](const std::vector<Marker>& markers) {
    absl::StatusOr<NonRigidIcpResult> r = NonRigidIcp(source, target, markers);
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
    return std::string(r.status().message());
  };
  EXPECT_NE(message({{0, 0}, {1000, 1}}).find("marker 1: source vertex 1000 is out of range"),
            std::string::npos);
  EXPECT_NE(message({{0, -1}}).find("marker 0: target vertex -1 is out of range"),
            std::string::npos);
  EXPECT_NE(message({{0, -1}}).find("'dst'"), std::string::npos);
  EXPECT_NE(message({{3, 4}, {5, 6}, {3, 4}}).find("marker 2 duplicates marker 0"),
            std::string::npos);
  EXPECT_NE(message({{3, 4}, {3, 6}}).find("marker 1 contradicts marker 0"), std::string::npos);
  EXPECT_NE(message({}).find("has no marker"), std::string::npos);
}

TEST(NonRigidIcpTest, RejectsComponentWithoutMarker) {
  const mesh::TriMesh one = MakeCube(2);
  mesh::TriMesh source;
  source.name = "pair";
  const int nv = one.num_vertices();
  source.positions.resize(2 * nv, 3);
  source.positions.topRows(nv) = one.positions;
  source.positions.bottomRows(nv) = one.positions.rowwise() + Eigen::RowVector3d(4, 0, 0);
  source.faces.resize(2 * one.num_faces(), 3);
  source.faces.topRows(one.num_faces()) = one.faces;
  source.faces.bottomRows(one.num_faces()) = one.faces.array() + nv;
  absl::StatusOr<NonRigidIcpResult> r = NonRigidIcp(source, source, {{0, 0}});
  ASSERT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("source mesh 'pair': connected component 1"),
            std::string::npos)
      << r.status();
  EXPECT_NE(r.status().message().find("including vertex " + std::to_string(nv)), std::string::npos)
      << r.status();
  // A vertex used by no face needs no marker and stays where it is.
  mesh::TriMesh with_loose = one;
  with_loose.positions.conservativeResize(nv + 1, 3);
  with_loose.positions.row(nv) << 9, 9, 9;
  absl::StatusOr<NonRigidIcpResult> ok = NonRigidIcp(with_loose, one, {{0, 0}});
  ASSERT_TRUE(ok.ok()) << ok.status();
  EXPECT_EQ(ok->deformed.row(nv), Eigen::RowVector3d(9, 9, 9));
}

TEST(NonRigidIcpTest, RejectsBadMeshesAndOptions) {
  const mesh::TriMesh cube = MakeCube(2, "c");
  mesh::TriMesh empty;
  empty.name = "nothing";
  EXPECT_EQ(NonRigidIcp(empty, cube, {}).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(NonRigidIcp(cube, empty, {{0, 0}}).status().code(), absl::StatusCode::kInvalidArgument);
  mesh::TriMesh degenerate = cube;
  degenerate.positions.row(degenerate.faces(3, 1)) =
      degenerate.positions.row(degenerate.faces(3, 0));
  absl::StatusOr<NonRigidIcpResult> r = NonRigidIcp(degenerate, cube, {{0, 0}});
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("degenerate"), std::string::npos) << r.status();
  mesh::TriMesh nan = cube;
  nan.positions(2, 1) = std::nan("");
  EXPECT_EQ(NonRigidIcp(cube, nan, {{0, 0}}).status().code(), absl::StatusCode::kInvalidArgument);
  mesh::TriMesh bad_index = cube;
  bad_index.faces(1, 2) = 999;
  EXPECT_EQ(NonRigidIcp(bad_index, cube, {{0, 0}}).status().code(),
            absl::StatusCode::kInvalidArgument);
  NonRigidIcpOptions options;
  options.iterations_per_step = 0;
  EXPECT_EQ(NonRigidIcp(cube, cube, {{0, 0}}, options).status().code(),
            absl::StatusCode::kInvalidArgument);
  options = {};
  options.closest_weight_end = 0.5;
  EXPECT_EQ(NonRigidIcp(cube, cube, {{0, 0}}, options).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(NonRigidIcpTest, HonoursCancellation) {
  const mesh::TriMesh cube = MakeCube(3);
  util::CancelToken token;
  token.Cancel();
  EXPECT_EQ(NonRigidIcp(cube, cube, {{0, 0}}, {}, token).status().code(),
            absl::StatusCode::kCancelled);
}

}  // namespace
}  // namespace tryon::correspondence
