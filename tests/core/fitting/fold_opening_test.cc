#include "core/fitting/fold_opening.h"

#include <cmath>

#include <gtest/gtest.h>

#include "core/fitting/fit_quality.h"
#include "core/geometry/primitives.h"
#include "core/geometry/vertex_adjacency.h"

namespace tryon::fitting {
namespace {

// A 20 x 20 grid of 10 mm cells in the z = 0 plane.
struct Sheet {
  mesh::TriMesh rest = geometry::MakeGrid(20, 20, 200.0, 200.0);
  Sheet() { rest.name = "sheet"; }
  int VertexAt(double x, double y) const {
    for (int v = 0; v < rest.num_vertices(); ++v) {
      if (std::abs(rest.positions(v, 0) - x) < 1e-9 && std::abs(rest.positions(v, 1) - y) < 1e-9) {
        return v;
      }
    }
    return -1;
  }
};

FitQuality Measure(const mesh::TriMesh& rest, const mesh::Positions& p,
                   const geometry::TriangleIndex* body = nullptr) {
  auto q = MeasureFitQuality(rest, p, p, body);
  EXPECT_TRUE(q.ok()) << q.status();
  return q.ok() ? *q : FitQuality{};
}

// Ring distance of every vertex from `from` (breadth-first over mesh edges).
std::vector<int> Rings(const mesh::TriMesh& mesh, int from) {
  const geometry::VertexAdjacency adjacency =
      geometry::BuildVertexAdjacency(mesh.num_vertices(), mesh.faces);
  std::vector<int> ring(mesh.num_vertices(), -1), queue = {from};
  ring[from] = 0;
  for (size_t k = 0; k < queue.size(); ++k) {
    const int v = queue[k];
    for (int i = adjacency.offsets[v]; i < adjacency.offsets[v + 1]; ++i) {
      const int w = adjacency.neighbors[i];
      if (ring[w] < 0) ring[w] = ring[v] + 1, queue.push_back(w);
    }
  }
  return ring;
}

// One vertex pushed 15 mm across its neighbours, in the sheet's plane: the triangles on that side
// turn over (their normals point down against their neighbours'), and its edges tear to 2.5x
// and shrink to 0.5x. Opened: no flipped triangle, every edge back within 10% of its rest length,
// and nothing beyond the largest region (the vertex's max_rings + 1 rings) moved.
TEST(FoldOpeningTest, OpensATriangleTurnedOverInThePlane) {
  const Sheet sheet;
  const int v = sheet.VertexAt(100, 100);
  mesh::Positions p = sheet.rest.positions;
  p(v, 0) += 15.0;
  const FitQuality before = Measure(sheet.rest, p);
  ASSERT_GT(before.flipped, 0);
  ASSERT_GT(before.stretch_max, 2.0);
  mesh::Positions opened = p;
  auto report = OpenFolds(sheet.rest, opened, nullptr);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(report->flipped_before, before.flipped);
  EXPECT_EQ(report->flipped_after, 0);
  EXPECT_GE(report->kept, 1);
  const FitQuality after = Measure(sheet.rest, opened);
  EXPECT_EQ(after.flipped, 0);
  EXPECT_GE(after.stretch_min, 0.9);
  EXPECT_LE(after.stretch_max, 1.1);
  const std::vector<int> ring = Rings(sheet.rest, v);
  const int reach = FoldOpeningOptions().max_rings + 1;  // the flipped faces' corners, grown
  for (int w = 0; w < sheet.rest.num_vertices(); ++w) {
    if (ring[w] > reach) {
      EXPECT_EQ(opened.row(w), p.row(w)) << "vertex " << w;
    }
  }
}

// Out of the plane: one vertex folded over the grid line x = 100 by 170 degrees (it lies above
// its left neighbours' cells, its triangles turned over, its right edges torn). Opened without a
// tear left.
TEST(FoldOpeningTest, OpensAVertexFoldedOverAGridLine) {
  const Sheet sheet;
  mesh::Positions p = sheet.rest.positions;
  const double angle = 170.0 * 3.14159265358979323846 / 180.0;
  const int tip = sheet.VertexAt(110, 100);
  p(tip, 0) = 100.0 + 10.0 * std::cos(angle);
  p(tip, 2) = 10.0 * std::sin(angle);
  const FitQuality before = Measure(sheet.rest, p);
  ASSERT_GT(before.flipped, 0);
  mesh::Positions opened = p;
  auto report = OpenFolds(sheet.rest, opened, nullptr);
  ASSERT_TRUE(report.ok()) << report.status();
  const FitQuality after = Measure(sheet.rest, opened);
  EXPECT_EQ(after.flipped, 0);
  EXPECT_LE(after.stretch_max, 1.5);
  EXPECT_GE(after.stretch_min, 1 / 1.5);
}

// Over a body: a bump (a sphere of radius 30 mm whose top pokes 13 mm through the sheet's
// plane) under the sheet's middle, the sheet over it lifted clear of its skin, and the vertex on
// its top turned over along it. Opening the fold pulls the sheet's edges back to
// their rest lengths, which alone would draw the lifted vertices down into the bump; the skin's
// planes keep them out, so the fold opens and nothing is inside.
TEST(FoldOpeningTest, KeepsTheOpenedRegionOutOfTheBody) {
  const Sheet sheet;
  mesh::TriMesh sphere = geometry::MakeSubdividedIcosphere(4, 30.0);
  sphere.positions.rowwise() += Eigen::RowVector3d(100, 100, -17);
  const geometry::TriangleIndex body(sphere.positions, sphere.faces);
  mesh::Positions p = sheet.rest.positions;
  for (int w = 0; w < sheet.rest.num_vertices(); ++w) {
    const Eigen::Vector2d offset(p(w, 0) - 100, p(w, 1) - 100);
    if (offset.norm() < 30) p(w, 2) = std::sqrt(900 - offset.squaredNorm()) - 17 + 2.5;
  }
  p(sheet.VertexAt(100, 100), 0) += 15.0;
  const FitQuality before = Measure(sheet.rest, p, &body);
  ASSERT_GT(before.flipped, 0);
  ASSERT_EQ(before.inside, 0);
  mesh::Positions opened = p;
  auto report = OpenFolds(sheet.rest, opened, &body);
  ASSERT_TRUE(report.ok()) << report.status();
  const FitQuality after = Measure(sheet.rest, opened, &body);
  EXPECT_EQ(after.flipped, 0);
  EXPECT_EQ(after.inside, 0);
}

// Nothing is made worse: a whole flap folded flat back over the sheet (the strip x > 150 turned
// 180 degrees about x = 150, 1 mm above) is a fold no small region can open. Whatever is kept,
// the flips do not grow and no tear appears.
TEST(FoldOpeningTest, NeverLeavesMoreFlipsOrTears) {
  const Sheet sheet;
  mesh::Positions p = sheet.rest.positions;
  for (int v = 0; v < sheet.rest.num_vertices(); ++v) {
    if (p(v, 0) > 150) {
      p(v, 0) = 300.0 - p(v, 0);
      p(v, 2) = 1.0;
    }
  }
  const FitQuality before = Measure(sheet.rest, p);
  ASSERT_GT(before.flipped, 0);
  mesh::Positions opened = p;
  auto report = OpenFolds(sheet.rest, opened, nullptr);
  ASSERT_TRUE(report.ok()) << report.status();
  const FitQuality after = Measure(sheet.rest, opened);
  EXPECT_LE(after.flipped, before.flipped);
  EXPECT_EQ(report->flipped_after, after.flipped);
  EXPECT_LE(after.stretch_max, std::max(before.stretch_max, 1.5));
  EXPECT_GE(after.stretch_min, std::min(before.stretch_min, 1 / 1.5));
}

TEST(FoldOpeningTest, AGarmentWithoutFoldsIsLeftAlone) {
  const Sheet sheet;
  mesh::Positions p = sheet.rest.positions * 1.05;  // stretched, but nothing turned over
  const mesh::Positions original = p;
  auto report = OpenFolds(sheet.rest, p, nullptr);
  ASSERT_TRUE(report.ok());
  EXPECT_EQ(report->flipped_before, 0);
  EXPECT_EQ(report->rounds, 0);
  EXPECT_EQ(p, original);
}

TEST(FoldOpeningTest, BadInputsAreInvalidArgumentAndCancelStops) {
  const Sheet sheet;
  mesh::Positions wrong(3, 3);
  wrong.setZero();
  EXPECT_EQ(OpenFolds(sheet.rest, wrong, nullptr).status().code(),
            absl::StatusCode::kInvalidArgument);
  mesh::Positions p = sheet.rest.positions;
  p(0, 0) = std::nan("");
  EXPECT_EQ(OpenFolds(sheet.rest, p, nullptr).status().code(), absl::StatusCode::kInvalidArgument);
  p = sheet.rest.positions;
  for (auto bad : {+[](FoldOpeningOptions& o) { o.min_hinge_degrees = 180; },
                   +[](FoldOpeningOptions& o) { o.min_area_share = -0.1; },
                   +[](FoldOpeningOptions& o) { o.max_rings = 0; },
                   +[](FoldOpeningOptions& o) { o.max_stretch = 1.0; },
                   +[](FoldOpeningOptions& o) { o.clearance = -1; }}) {
    FoldOpeningOptions options;
    bad(options);
    EXPECT_EQ(OpenFolds(sheet.rest, p, nullptr, options).status().code(),
              absl::StatusCode::kInvalidArgument);
  }
  p(sheet.VertexAt(100, 100), 0) += 15.0;
  mesh::TriMesh broken = sheet.rest;
  broken.faces(3, 1) = broken.num_vertices();  // one past the last vertex
  EXPECT_EQ(OpenFolds(broken, p, nullptr).status().code(), absl::StatusCode::kInvalidArgument);
  util::CancelToken cancelled;
  cancelled.Cancel();
  EXPECT_EQ(OpenFolds(sheet.rest, p, nullptr, {}, cancelled).status().code(),
            absl::StatusCode::kCancelled);
}

}  // namespace
}  // namespace tryon::fitting
