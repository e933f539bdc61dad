#include "core/fitting/field_smoothing.h"

#include <cmath>
#include <random>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/geometry/primitives.h"
#include "core/geometry/vertex_adjacency.h"
#include "core/mesh/obj_io.h"
#include "tests/test_data.h"

namespace tryon::fitting {
namespace {

using ::testing::HasSubstr;

// A 10 x 10-cell grid, its vertices moved by the linear field d(x) = A x + b, and the vertices at
// least two rings from the border marked invalid and scrambled where `scramble(v)`.
struct LinearCase {
  mesh::TriMesh rest;
  mesh::Positions expected;
  mesh::Positions transferred;
  std::vector<uint8_t> valid;
};

LinearCase MakeLinearCase() {
  LinearCase c;
  c.rest = geometry::MakeGrid(10, 10, 10.0, 10.0);
  Eigen::Matrix3d a;
  a << 0.3, -0.2, 0.1, 0.05, 0.4, -0.3, 0.2, 0.1, 0.25;
  const Eigen::RowVector3d b(5.0, -3.0, 2.0);
  c.expected = (c.rest.positions + c.rest.positions * a.transpose()).rowwise() + b;
  c.transferred = c.expected;
  c.valid.assign(c.rest.num_vertices(), 1);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> noise(-30.0, 30.0);
  for (int v = 0; v < c.rest.num_vertices(); ++v) {
    const double x = c.rest.positions(v, 0), y = c.rest.positions(v, 1);
    if (x >= 2 && x <= 8 && y >= 2 && y <= 8 && (v % 3 != 0)) {  // interior, two thirds of them
      c.valid[v] = 0;
      c.transferred.row(v) += Eigen::RowVector3d(noise(rng), noise(rng), noise(rng));
    }
  }
  return c;
}

TEST(FieldSmoothingTest, HarmonicReproducesLinearFieldExactly) {
  // On a regular grid every interior vertex's neighbours come in opposite pairs, so a linear
  // field has zero uniform Laplacian: it is the harmonic interpolation of its own valid values.
  const LinearCase c = MakeLinearCase();
  auto smoothed = SmoothTranslationField(c.rest, c.transferred, c.valid);
  ASSERT_TRUE(smoothed.ok()) << smoothed.status();
  EXPECT_GT(smoothed->solved_vertices, 20);
  EXPECT_EQ(smoothed->kept_unconstrained, 0);
  EXPECT_LT((smoothed->positions - c.expected).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(FieldSmoothingTest, BiharmonicReproducesLinearFieldExactly) {
  // The invalid vertices are two rings inside the border, where L d = 0 for every row they touch.
  const LinearCase c = MakeLinearCase();
  auto smoothed = SmoothTranslationField(c.rest, c.transferred, c.valid,
                                         {.smoothness = FieldSmoothness::kBiharmonic});
  ASSERT_TRUE(smoothed.ok()) << smoothed.status();
  EXPECT_LT((smoothed->positions - c.expected).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(FieldSmoothingTest, HarmonicFieldHasTheMeanValuePropertyAtFreeVertices) {
  // A non-linear field: each re-solved translation is the mean of its neighbours' (Eq. 5's
  // optimality condition), and valid vertices keep theirs.
  mesh::TriMesh rest = geometry::MakeSubdividedIcosphere(2, 100.0);
  mesh::Positions transferred = rest.positions;
  std::vector<uint8_t> valid(rest.num_vertices(), 1);
  for (int v = 0; v < rest.num_vertices(); ++v) {
    transferred(v, 0) += 10 * std::sin(rest.positions(v, 1) / 30.0);
    if (rest.positions(v, 2) > 40) {
      valid[v] = 0;
      transferred.row(v).setConstant(1e4);  // garbage
    }
  }
  auto smoothed = SmoothTranslationField(rest, transferred, valid);
  ASSERT_TRUE(smoothed.ok()) << smoothed.status();
  const mesh::Positions d = smoothed->positions - rest.positions;
  const geometry::VertexAdjacency adjacency =
      geometry::BuildVertexAdjacency(rest.num_vertices(), rest.faces);
  for (int v = 0; v < rest.num_vertices(); ++v) {
    if (valid[v]) {
      EXPECT_EQ(smoothed->positions.row(v), transferred.row(v));
      continue;
    }
    Eigen::RowVector3d mean = Eigen::RowVector3d::Zero();
    for (int k = adjacency.offsets[v]; k < adjacency.offsets[v + 1]; ++k) {
      mean += d.row(adjacency.neighbors[k]);
    }
    mean /= adjacency.degree(v);
    EXPECT_LT((d.row(v) - mean).norm(), 1e-8) << "vertex " << v;
  }
}

TEST(FieldSmoothingTest, ComponentWithoutValidVertexIsKept) {
  // Two grids side by side; the second has no valid vertex and keeps its transferred positions.
  const mesh::TriMesh a = geometry::MakeGrid(3, 3, 3.0, 3.0);
  mesh::TriMesh rest;
  rest.name = "two grids";
  const int na = a.num_vertices();
  rest.positions.resize(2 * na, 3);
  rest.positions << a.positions, (a.positions.rowwise() + Eigen::RowVector3d(10, 0, 0));
  rest.faces.resize(2 * a.num_faces(), 3);
  rest.faces << a.faces, (a.faces.array() + na).matrix();
  mesh::Positions transferred = rest.positions.array() + 1.0;
  std::vector<uint8_t> valid(2 * na, 0);
  valid[0] = 1;  // the first grid: one valid vertex, everything follows its translation
  auto smoothed = SmoothTranslationField(rest, transferred, valid);
  ASSERT_TRUE(smoothed.ok()) << smoothed.status();
  EXPECT_EQ(smoothed->solved_vertices, na - 1);
  EXPECT_EQ(smoothed->kept_unconstrained, na);
  EXPECT_LT((smoothed->positions - transferred).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(FieldSmoothingTest, RejectsMismatchedInput) {
  const mesh::TriMesh rest = geometry::MakeGrid(2, 2, 1.0, 1.0);
  std::vector<uint8_t> valid(rest.num_vertices(), 1);
  mesh::Positions short_positions = rest.positions.topRows(3);
  auto bad_rows = SmoothTranslationField(rest, short_positions, valid);
  EXPECT_EQ(bad_rows.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(bad_rows.status().message(), HasSubstr("transferred positions have 3 rows"));
  valid.pop_back();
  auto bad_flags = SmoothTranslationField(rest, rest.positions, valid);
  EXPECT_EQ(bad_flags.status().code(), absl::StatusCode::kInvalidArgument);
  mesh::Positions nan = rest.positions;
  nan(0, 0) = std::nan("");
  valid.push_back(1);
  EXPECT_EQ(SmoothTranslationField(rest, nan, valid).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(TranslationRoughness(rest, short_positions).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(FieldSmoothingTest, RoughnessIsLargeAtAnOutlier) {
  const mesh::TriMesh rest = geometry::MakeGrid(4, 4, 4.0, 4.0);
  mesh::Positions transferred = rest.positions.array() + 2.0;  // rigid: roughness 0
  transferred(12, 2) += 5.0;                                   // one outlier (interior vertex)
  auto roughness = TranslationRoughness(rest, transferred);
  ASSERT_TRUE(roughness.ok());
  Eigen::Index worst;
  roughness->maxCoeff(&worst);
  EXPECT_EQ(worst, 12);
  EXPECT_DOUBLE_EQ((*roughness)[12], 6 * 25.0);  // six neighbours, |5|^2 each
  EXPECT_DOUBLE_EQ((*roughness)[0], 0.0);
}

// Real data: the MakeHuman suit (decimetres in the file; x100 to mm here) carried by a smooth
// displacement of the order of a body change (up to ~30 mm), with 5% of its vertices scrambled
// by 200 mm and marked invalid, as a failed mapping would leave them. The harmonic re-solve must
// bring those vertices back close to the smooth field.
TEST(FieldSmoothingTest, SuitRecoversSmoothFieldAtInvalidVertices) {
  const std::string kSuit = "makehuman/clothes/female_casualsuit01/female_casualsuit01.obj";
  TRYON_REQUIRE_DATA(kSuit);
  auto suit = mesh::ReadObj(tryon::testing::DataPath(kSuit));
  ASSERT_TRUE(suit.ok()) << suit.status();
  suit->positions *= 100.0;  // dm -> mm
  const int n = suit->num_vertices();
  mesh::Positions field(n, 3);
  for (int v = 0; v < n; ++v) {
    const Eigen::RowVector3d p = suit->positions.row(v);
    field.row(v) << 20 * std::sin(p.y() / 300), 10 * std::cos(p.x() / 200),
        15 * std::sin(p.z() / 250);
  }
  const mesh::Positions expected = suit->positions + field;
  mesh::Positions transferred = expected;
  std::vector<uint8_t> valid(n, 1);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> noise(-200, 200);
  int invalid = 0;
  for (int v = 0; v < n; ++v) {
    if (rng() % 20 == 0) {
      valid[v] = 0;
      ++invalid;
      transferred.row(v) += Eigen::RowVector3d(noise(rng), noise(rng), noise(rng));
    }
  }
  auto smoothed = SmoothTranslationField(*suit, transferred, valid);
  ASSERT_TRUE(smoothed.ok()) << smoothed.status();
  double worst = 0, sum = 0;
  for (int v = 0; v < n; ++v) {
    if (valid[v]) continue;
    const double e = (smoothed->positions.row(v) - expected.row(v)).norm();
    worst = std::max(worst, e);
    sum += e;
  }
  std::cout << "suit: " << invalid << " invalid of " << n << ", re-solved "
            << smoothed->solved_vertices << ", kept " << smoothed->kept_unconstrained
            << ", error mean " << sum / invalid << " mm, max " << worst << " mm\n";
  // The field's second derivative is at most 20 / 300^2 ~ 2e-4 per mm and the suit's edges are
  // 9-44 mm (median 21), so harmonic interpolation over a ring misses by ~h^2 f'' ~ 0.1-0.4 mm
  // (measured: 0.22 mm mean, 1.3 mm max where scrambled vertices cluster or touch a border).
  // 1 mm mean / 5 mm max leave room for that, while one 200 mm outlier left behind would fail.
  EXPECT_EQ(smoothed->kept_unconstrained, 0);
  EXPECT_LT(sum / invalid, 1.0);
  EXPECT_LT(worst, 5.0);
}

}  // namespace
}  // namespace tryon::fitting
