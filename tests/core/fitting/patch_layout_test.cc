#include "core/fitting/patch_layout.h"

#include <cmath>

#include <gtest/gtest.h>

#include "core/fitting/fit_quality.h"
#include "core/geometry/primitives.h"

namespace tryon::fitting {
namespace {

// Tens of millimetres in every direction, enough to fold the patch through itself.
Eigen::RowVector3d Crumple(int v) {
  return Eigen::RowVector3d(std::sin(v) * 30, std::cos(3.0 * v) * 25, (v % 7) * 9.0);
}

FitQuality Measure(const mesh::TriMesh& rest, const mesh::Positions& p) {
  auto q = MeasureFitQuality(rest, p, p, nullptr);
  EXPECT_TRUE(q.ok()) << q.status();
  return q.ok() ? *q : FitQuality{};
}

// A 20 x 20 grid of 10 mm cells, turned by 40 degrees about a tilted axis and moved: every
// one-ring's rotation from the rest grid is that same rotation.
struct TurnedSheet {
  mesh::TriMesh rest = geometry::MakeGrid(20, 20, 200.0, 200.0);
  mesh::Positions turned;
  std::vector<uint8_t> patch;  // the 5 x 5 block of vertices around (100, 100)
  TurnedSheet() {
    rest.name = "sheet";
    const Eigen::Matrix3d r = Eigen::AngleAxisd(40.0 * 3.14159265358979323846 / 180.0,
                                                Eigen::Vector3d(1, 2, 3).normalized())
                                  .toRotationMatrix();
    turned = (rest.positions * r.transpose()).rowwise() + Eigen::RowVector3d(5, -7, 300);
    patch.assign(rest.num_vertices(), 0);
    for (int v = 0; v < rest.num_vertices(); ++v) {
      patch[v] =
          std::abs(rest.positions(v, 0) - 100) <= 20 && std::abs(rest.positions(v, 1) - 100) <= 20;
    }
  }
};

// Crumpling inside the patch, its outer layer where the turned sheet has it: the border's ring
// rotations are exactly the sheet's turn, they interpolate to it everywhere, and C_R's edges
// turned by it fit with no residual. The crumpled vertices come back exactly.
TEST(PatchLayoutTest, LaysACrumpledInteriorOutExactlyAsItsBorderTurns) {
  const TurnedSheet sheet;
  mesh::Positions p = sheet.turned;
  for (int v = 0; v < sheet.rest.num_vertices(); ++v) {
    const double x = sheet.rest.positions(v, 0), y = sheet.rest.positions(v, 1);
    if (std::abs(x - 100) <= 10 && std::abs(y - 100) <= 10) p.row(v) += Crumple(v);
  }
  const auto adjacency =
      geometry::BuildVertexAdjacency(sheet.rest.num_vertices(), sheet.rest.faces);
  ASSERT_TRUE(LayOutFromBorder(sheet.rest, adjacency, sheet.patch, p).ok());
  EXPECT_LT((p - sheet.turned).cwiseAbs().maxCoeff(), 1e-9);
}

// The whole patch crumpled: its outer layer's positions leak into the border's ring rotations
// (each is fitted to the vertex's whole ring), so the layout is not exact, but it is a sheet
// again: no flipped triangle, no edge over 1.5x, none under half its rest length (measured
// 0.56..1.33: the relaxation that follows in the repair evens that out), and far closer to the
// turned sheet than the crumpled input (measured 12.3 mm at most, from 58 mm).
TEST(PatchLayoutTest, LaysAWhollyCrumpledPatchOutSound) {
  const TurnedSheet sheet;
  mesh::Positions p = sheet.turned;
  for (int v = 0; v < sheet.rest.num_vertices(); ++v) {
    if (sheet.patch[v]) p.row(v) += Crumple(v);
  }
  const double before = (p - sheet.turned).rowwise().norm().maxCoeff();
  ASSERT_GT(Measure(sheet.rest, p).flipped, 0);
  const auto adjacency =
      geometry::BuildVertexAdjacency(sheet.rest.num_vertices(), sheet.rest.faces);
  ASSERT_TRUE(LayOutFromBorder(sheet.rest, adjacency, sheet.patch, p).ok());
  const FitQuality after = Measure(sheet.rest, p);
  EXPECT_EQ(after.flipped, 0);
  EXPECT_LE(after.stretch_max, 1.5);
  EXPECT_GE(after.stretch_min, 0.5);
  EXPECT_LT((p - sheet.turned).rowwise().norm().maxCoeff(), before / 3);
}

// Nothing sound to start from (every vertex flagged): left as it is. Nothing flagged: the same.
TEST(PatchLayoutTest, LeavesAGroupWithoutASoundBorderAlone) {
  const TurnedSheet sheet;
  const auto adjacency =
      geometry::BuildVertexAdjacency(sheet.rest.num_vertices(), sheet.rest.faces);
  mesh::Positions p = sheet.turned;
  p(0, 2) += 50;
  const mesh::Positions before = p;
  ASSERT_TRUE(LayOutFromBorder(sheet.rest, adjacency, std::vector<uint8_t>(p.rows(), 1), p).ok());
  EXPECT_EQ(p, before);
  ASSERT_TRUE(LayOutFromBorder(sheet.rest, adjacency, std::vector<uint8_t>(p.rows(), 0), p).ok());
  EXPECT_EQ(p, before);
}

}  // namespace
}  // namespace tryon::fitting
