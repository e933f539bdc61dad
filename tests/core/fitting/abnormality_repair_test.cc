#include "core/fitting/abnormality_repair.h"

#include <random>

#include <gtest/gtest.h>

#include "core/fitting/fit_quality.h"
#include "core/geometry/primitives.h"

namespace tryon::fitting {
namespace {

// A 20 x 20 grid of 10 mm cells in the z = 0 plane, and a body far below it (nothing collides).
struct Sheet {
  mesh::TriMesh rest = geometry::MakeGrid(20, 20, 200.0, 200.0);
  mesh::TriMesh body = geometry::MakeSubdividedIcosphere(2, 10.0);
  Sheet() {
    rest.name = "sheet";
    body.positions.col(2).array() -= 1000.0;
  }
  int VertexAt(double x, double y) const {
    for (int v = 0; v < rest.num_vertices(); ++v) {
      if (std::abs(rest.positions(v, 0) - x) < 1e-9 && std::abs(rest.positions(v, 1) - y) < 1e-9) {
        return v;
      }
    }
    return -1;
  }
};

double WorstStretch(const mesh::TriMesh& rest, const mesh::Positions& p) {
  auto q = MeasureFitQuality(rest, p, p, nullptr);
  return q.ok() ? std::max(q->stretch_max, 1.0 / q->stretch_min) : 1e9;
}

TEST(AbnormalityRepairTest, FlagsATearWithItsRings) {
  const Sheet sheet;
  mesh::Positions p = sheet.rest.positions;
  EXPECT_EQ(AbnormalVertices(sheet.rest, p)[0], 0);
  const int spike = sheet.VertexAt(100, 100);
  p(spike, 2) = 40;  // its edges: 10 mm -> 41 mm
  AbnormalityRepairOptions options;
  options.rings = 1;
  const std::vector<uint8_t> flagged = AbnormalVertices(sheet.rest, p, options);
  int count = 0;
  for (uint8_t f : flagged) count += f;
  // The spike and its 6 neighbours (torn edges), grown by one ring: the neighbours' rings.
  EXPECT_TRUE(flagged[spike]);
  EXPECT_TRUE(flagged[sheet.VertexAt(120, 100)]);  // two rings out along x: the grown ring
  EXPECT_FALSE(flagged[sheet.VertexAt(140, 100)]);
  EXPECT_GT(count, 7);
}

// A crumpled patch in the middle of a flat sheet (a 5 x 5 block of vertices thrown +-15 mm in
// every direction: flipped triangles and edges torn to 3x and shrunk to 0.1x) is laid flat again
// from its sound surroundings: no flipped triangle, every edge within 1.5x, and nothing outside
// the flagged patch moved.
TEST(AbnormalityRepairTest, LaysACrumpledPatchFlatAgain) {
  const Sheet sheet;
  mesh::Positions p = sheet.rest.positions;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jitter(-15, 15);
  for (int v = 0; v < sheet.rest.num_vertices(); ++v) {
    const double x = sheet.rest.positions(v, 0), y = sheet.rest.positions(v, 1);
    if (std::abs(x - 100) <= 20 && std::abs(y - 100) <= 20) {
      p.row(v) += Eigen::RowVector3d(jitter(rng), jitter(rng), jitter(rng));
    }
  }
  auto before = MeasureFitQuality(sheet.rest, p, p, nullptr);
  ASSERT_TRUE(before.ok());
  ASSERT_GT(before->flipped, 0);
  ASSERT_GT(WorstStretch(sheet.rest, p), 2.0);
  const std::vector<uint8_t> flagged = AbnormalVertices(sheet.rest, p);
  const geometry::TriangleIndex body(sheet.body.positions, sheet.body.faces);
  mesh::Positions repaired = p;
  auto report = RepairAbnormalities(sheet.rest, repaired, body, {});
  ASSERT_TRUE(report.ok()) << report.status();
  auto after = MeasureFitQuality(sheet.rest, repaired, repaired, nullptr);
  ASSERT_TRUE(after.ok());
  EXPECT_EQ(after->flipped, 0);
  EXPECT_LT(WorstStretch(sheet.rest, repaired), 1.5);
  EXPECT_EQ(report->seeds_after, 0);
  EXPECT_GE(report->kept, 1);
  for (int v = 0; v < sheet.rest.num_vertices(); ++v) {
    if (!flagged[v]) {
      EXPECT_EQ(repaired.row(v), p.row(v)) << "vertex " << v;
    }
  }
  // Back in the plane it came from (the sound border is flat): within 1 mm.
  EXPECT_LT(repaired.col(2).cwiseAbs().maxCoeff(), 1.0);
}

TEST(AbnormalityRepairTest, LeavesASoundGarmentAloneAndRejectsBadInput) {
  const Sheet sheet;
  const geometry::TriangleIndex body(sheet.body.positions, sheet.body.faces);
  mesh::Positions p = 1.05 * sheet.rest.positions;  // 5% stretch is not abnormal
  auto report = RepairAbnormalities(sheet.rest, p, body, {});
  ASSERT_TRUE(report.ok());
  EXPECT_EQ(report->seeds_before, 0);
  EXPECT_EQ(report->rounds, 0);
  EXPECT_EQ(p, 1.05 * sheet.rest.positions);
  mesh::Positions wrong = p.topRows(3);
  EXPECT_EQ(RepairAbnormalities(sheet.rest, wrong, body, {}).status().code(),
            absl::StatusCode::kInvalidArgument);
  AbnormalityRepairOptions bad;
  bad.max_stretch = 1.0;
  EXPECT_EQ(RepairAbnormalities(sheet.rest, p, body, {}, bad).status().code(),
            absl::StatusCode::kInvalidArgument);
  bad = {};
  bad.widen_rings = -1;
  EXPECT_EQ(RepairAbnormalities(sheet.rest, p, body, {}, bad).status().code(),
            absl::StatusCode::kInvalidArgument);
  mesh::TriMesh broken = sheet.rest;
  broken.faces(3, 1) = broken.num_vertices();  // one past the last vertex
  EXPECT_EQ(RepairAbnormalities(broken, p, body, {}).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace tryon::fitting
