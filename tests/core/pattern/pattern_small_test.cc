// Small exact cases for the sewing-pattern correspondence pieces.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/geometry/primitives.h"
#include "core/pattern/contour.h"
#include "core/pattern/corner_matching.h"
#include "core/pattern/corners.h"
#include "core/pattern/correspondence_obj.h"
#include "core/pattern/laplacian_2d.h"
#include "core/pattern/mutual_closest.h"
#include "core/pattern/panel_correspondence.h"
#include "core/pattern/panel_pairing.h"
#include "core/pattern/pattern.h"
#include "core/pattern/pattern_correspondence.h"
#include "core/pattern/vertex_labels.h"

namespace tryon::pattern {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::UnorderedElementsAre;

// A grid panel over [x0, x0 + w] x [y0, y0 + h]; garment vertex = panel vertex.
Panel GridPanel(const std::string& label, int nx, int ny, double w, double h, double x0 = 0,
                double y0 = 0) {
  const mesh::TriMesh grid = geometry::MakeGrid(nx, ny, w, h);
  Panel panel;
  panel.label = label;
  panel.positions = grid.positions.leftCols<2>();
  panel.positions.col(0).array() += x0;
  panel.positions.col(1).array() += y0;
  panel.faces = grid.faces;
  for (int v = 0; v < panel.num_vertices(); ++v) {
    panel.garment_vertex.push_back(v);
    panel.garment_uv.push_back(v);
  }
  return panel;
}

// A closed polygon sampled with `per_edge` points per edge (corners included once).
Points2 SamplePolygon(const std::vector<Eigen::Vector2d>& corners, int per_edge) {
  Points2 points(static_cast<Eigen::Index>(corners.size()) * per_edge, 2);
  int row = 0;
  for (size_t c = 0; c < corners.size(); ++c) {
    const Eigen::Vector2d a = corners[c], b = corners[(c + 1) % corners.size()];
    for (int k = 0; k < per_edge; ++k) {
      points.row(row++) = (a + (b - a) * (static_cast<double>(k) / per_edge)).transpose();
    }
  }
  return points;
}

std::vector<int> Iota(int n) {
  std::vector<int> v(n);
  for (int i = 0; i < n; ++i) v[i] = i;
  return v;
}

// ----- vertex labels -----

TEST(VertexLabelsTest, ParsesOneLabelPerLine) {
  auto labels = ParseVertexLabels("front\nback\r\n stitch \n", "test");
  ASSERT_TRUE(labels.ok()) << labels.status();
  EXPECT_THAT(*labels, ElementsAre("front", "back", "stitch"));
  EXPECT_EQ(ParseVertexLabels("a\n\nb\n", "test").status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(VertexLabelsTest, MajorityOfNonStitchCornersAndSeamFacesInherit) {
  // Faces: (0 1 2) two fronts + back -> front; (1 3 2) back + stitch + front: tie -> first
  // non-stitch corner (vertex 1: front); (3 4 5) all stitch -> neighbour (1 3 2)... no shared
  // edge, so it takes face (3 5 6)'s label through edge 3-5.
  const std::vector<std::string> labels = {"front",  "front",  "back", "stitch",
                                           "stitch", "stitch", "back"};
  mesh::Triangles faces(4, 3);
  faces << 0, 1, 2, 1, 3, 2, 3, 4, 5, 3, 5, 6;
  auto result = FaceLabelsFromVertexLabels(7, faces, labels);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_THAT(result->label_names, ElementsAre("front", "back"));
  EXPECT_THAT(result->face_labels, ElementsAre(0, 0, 1, 1));
  EXPECT_EQ(FaceLabelsFromVertexLabels(8, faces, labels).status().code(),
            absl::StatusCode::kInvalidArgument);
}

// A triangle strip 0-1-2, 2-1-3, 2-3-4, ... with `labels` on its vertices.
mesh::Triangles StripFaces(int num_vertices) {
  mesh::Triangles faces(std::max(0, num_vertices - 2), 3);
  for (int f = 0; f < faces.rows(); ++f) {
    if (f % 2 == 0) {
      faces.row(f) << f, f + 1, f + 2;
    } else {
      faces.row(f) << f + 1, f, f + 2;
    }
  }
  return faces;
}

// Found by tests/fuzz/fuzz_labels: seam faces were relabelled by rescanning every face once per
// front, quadratic along a long strip of seam faces (a 16k-vertex strip took 7 minutes).
TEST(VertexLabelsTest, SeamFacesInheritAlongALongStripQuickly) {
  const int n = 20000;
  std::vector<std::string> labels(n, "stitch");
  labels[0] = "front";
  const auto start = std::chrono::steady_clock::now();
  auto result = FaceLabelsFromVertexLabels(n, StripFaces(n), labels);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_THAT(result->label_names, ElementsAre("front"));
  EXPECT_EQ(std::count(result->face_labels.begin(), result->face_labels.end(), 0), n - 2);
  EXPECT_LT(seconds, 5.0);
}

// The fronts give what rescanning every face per front gave (the reference below), with two
// panels growing towards each other along a strip and meeting in a tie.
TEST(VertexLabelsTest, SeamFrontsMatchRescanningEveryFace) {
  for (int n : {7, 8, 31, 32}) {
    std::vector<std::string> labels(n, "stitch");
    labels[0] = "front";
    labels[n - 1] = "back";
    const mesh::Triangles faces = StripFaces(n);
    auto result = FaceLabelsFromVertexLabels(n, faces, labels);
    ASSERT_TRUE(result.ok()) << result.status();
    // Reference: every round, every unlabelled face takes its labelled edge neighbours' most
    // frequent label (the smallest on a tie). Labels: front 0, back 1.
    std::vector<int> expected(faces.rows(), -1);
    expected.front() = 0;
    expected.back() = 1;
    for (bool changed = true; changed;) {
      changed = false;
      std::vector<int> next = expected;
      for (int f = 0; f < faces.rows(); ++f) {
        if (expected[f] >= 0) continue;
        int counts[2] = {0, 0};
        for (int g : {f - 2, f - 1, f + 1, f + 2}) {  // strip faces sharing an edge with f
          if (g < 0 || g >= faces.rows() || expected[g] < 0) continue;
          int shared = 0;
          for (int k = 0; k < 3; ++k) {
            for (int j = 0; j < 3; ++j) shared += faces(f, k) == faces(g, j);
          }
          if (shared == 2) ++counts[expected[g]];
        }
        if (counts[0] + counts[1] > 0) next[f] = counts[1] > counts[0] ? 1 : 0, changed = true;
      }
      expected = next;
    }
    EXPECT_THAT(result->label_names, ElementsAre("front", "back")) << n;
    EXPECT_EQ(std::vector<int>(result->face_labels.begin(), result->face_labels.end()), expected)
        << n;
  }
}

// ----- contours and corners -----

TEST(ContourTest, GridHasOneCounterClockwiseLoop) {
  const Panel panel = GridPanel("p", 4, 3, 4, 3);
  const auto loops = BoundaryLoops(panel.positions, panel.faces);
  ASSERT_EQ(loops.size(), 1u);
  EXPECT_EQ(loops[0].size(), 14u);  // 2 (4 + 3)
  EXPECT_NEAR(LoopSignedArea(panel.positions, loops[0]), 12.0, 1e-12);
  EXPECT_NEAR(LoopArcLength(panel.positions, loops[0]).back(), 14.0, 1e-12);
}

TEST(CornerTest, SquareHasFourCornersAtItsCorners) {
  const Points2 square = SamplePolygon({{0, 0}, {1, 0}, {1, 1}, {0, 1}}, 25);
  const std::vector<int> corners = DetectCorners(square, Iota(100));
  EXPECT_THAT(corners, ElementsAre(0, 25, 50, 75));
}

TEST(CornerTest, LShapeHasSixCornersIncludingTheConcaveOne) {
  const Points2 l = SamplePolygon({{0, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 2}, {0, 2}}, 20);
  EXPECT_THAT(DetectCorners(l, Iota(120)), ElementsAre(0, 20, 40, 60, 80, 100));
}

TEST(CornerTest, CircleHasNone) {
  const int n = 200;
  Points2 circle(n, 2);
  for (int i = 0; i < n; ++i) {
    const double t = 2 * std::numbers::pi * i / n;
    circle.row(i) << std::cos(t), std::sin(t);
  }
  EXPECT_TRUE(DetectCorners(circle, Iota(n)).empty());
  // A coarse circle (16 points: 157.5 degrees between edges, cos = -0.92) has none either.
  Points2 coarse(16, 2);
  for (int i = 0; i < 16; ++i) {
    coarse.row(i) << std::cos(2 * std::numbers::pi * i / 16),
        std::sin(2 * std::numbers::pi * i / 16);
  }
  EXPECT_TRUE(DetectCorners(coarse, Iota(16)).empty());
}

TEST(CornerTest, NoiseMakesNoExtraCorners) {
  Points2 square = SamplePolygon({{0, 0}, {1, 0}, {1, 1}, {0, 1}}, 50);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jitter(-0.004, 0.004);  // 0.4% of the side, ~spacing/5
  for (int i = 0; i < square.rows(); ++i)
    square.row(i) += Eigen::RowVector2d(jitter(rng), jitter(rng));
  const std::vector<int> corners = DetectCorners(square, Iota(200));
  ASSERT_EQ(corners.size(), 4u);
  for (int k = 0; k < 4; ++k) EXPECT_LE(std::abs(corners[k] - 50 * k), 1);
  // Without the neighbourhood (plain next-vertex angles) the same noise makes spurious corners.
  EXPECT_GT(DetectCorners(square, Iota(200), {.neighbourhood = 0.0}).size(), 4u);
}

TEST(CornerTest, ContourLaplacianIsScaleFree) {
  const Points2 square = SamplePolygon({{0, 0}, {1, 0}, {1, 1}, {0, 1}}, 25);
  const Points2 big = square * 100.0;
  const Points2 a = ContourLaplacians(square, Iota(100), 0.02);
  const Points2 b = ContourLaplacians(big, Iota(100), 0.02);
  EXPECT_LT((a - b).norm(), 1e-9);
  // Corner (0, 0): points at r along both edges; midpoint (r/2, r/2); delta = -(1/2, 1/2).
  EXPECT_NEAR(a(0, 0), -0.5, 1e-9);
  EXPECT_NEAR(a(0, 1), -0.5, 1e-9);
  EXPECT_NEAR(a(10, 0), 0.0, 1e-9);  // straight run
}

// ----- corner matching -----

TEST(CornerMatchingTest, SquareCornersMatchTheScaledRectangleCorners) {
  // Source corners in the target frame after alignment, slightly off; target in another order.
  CornerSet source, target;
  source.positions.resize(4, 2);
  source.positions << 0.1, 0.05, 2.9, 0.0, 3.0, 1.4, 0.0, 1.5;
  source.laplacians.resize(4, 2);
  source.laplacians << -0.5, -0.5, 0.5, -0.5, 0.5, 0.5, -0.5, 0.5;
  target.positions.resize(4, 2);
  target.positions << 3, 1.5, 0, 0, 0, 1.5, 3, 0;
  target.laplacians.resize(4, 2);
  target.laplacians << 0.5, 0.5, -0.5, -0.5, -0.5, 0.5, 0.5, -0.5;
  const auto pairs = MatchCorners(source, target, std::hypot(3.0, 1.5));
  EXPECT_THAT(pairs,
              ElementsAre(std::pair(0, 1), std::pair(1, 3), std::pair(2, 0), std::pair(3, 2)));
  // Only mutual best: a lone target corner takes one partner, the other source corner stays.
  CornerSet lone;
  lone.positions = target.positions.topRows(1);
  lone.laplacians = target.laplacians.topRows(1);
  EXPECT_THAT(MatchCorners(source, lone, 3.35), ElementsAre(std::pair(2, 0)));
  // The Laplacian term prefers corners of the same kind: at equal distance, convex-outward
  // beats opposite orientation.
  EXPECT_LT(CornerEnergy({0, 0}, {-0.5, -0.5}, {0.1, 0}, {-0.5, -0.5}, 1, 1),
            CornerEnergy({0, 0}, {-0.5, -0.5}, {0.1, 0}, {0.5, 0.5}, 1, 1));
}

// ----- Laplacian deformation -----

TEST(Laplacian2dTest, ConstraintsAtRestKeepTheShapeAndATranslationMovesIt) {
  const Panel panel = GridPanel("p", 6, 6, 1, 1);
  const PointGraph graph = MeshGraph(panel.num_vertices(), panel.faces);
  const std::vector<int> constrained = {0, 6, 42, 48};  // the four corners
  Points2 targets(4, 2);
  for (int k = 0; k < 4; ++k) targets.row(k) = panel.positions.row(constrained[k]);
  auto same = DeformLaplacian2d(panel.positions, graph, constrained, targets);
  ASSERT_TRUE(same.ok()) << same.status();
  EXPECT_LT((*same - panel.positions).cwiseAbs().maxCoeff(), 1e-9);
  targets.rowwise() += Eigen::RowVector2d(2, -1);
  auto moved = DeformLaplacian2d(panel.positions, graph, constrained, targets);
  ASSERT_TRUE(moved.ok());
  // Not exact: the 1e-8 pull to the rest positions costs ~1e-6 against the weight-100 constraints.
  EXPECT_LT(
      ((*moved).rowwise() - Eigen::RowVector2d(2, -1) - panel.positions).cwiseAbs().maxCoeff(),
      1e-5);
  EXPECT_EQ(DeformLaplacian2d(panel.positions, graph, {0}, targets).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(Laplacian2dTest, LoopGraphLinksNeighbours) {
  const PointGraph g = LoopGraph(5, {{0, 1, 2, 3}});
  EXPECT_THAT(
      std::vector<int>(g.neighbors.begin() + g.offsets[0], g.neighbors.begin() + g.offsets[1]),
      ElementsAre(1, 3));
  EXPECT_EQ(g.offsets[5] - g.offsets[4], 0);
}

TEST(MutualClosestTest, OneToOne) {
  Points2 a(3, 2), b(2, 2);
  a << 0, 0, 0.1, 0, 5, 5;
  b << 0.08, 0.01, 5, 5.2;  // nearer a1 than a0
  EXPECT_THAT(MutualClosestPairs(a, b), UnorderedElementsAre(std::pair(1, 0), std::pair(2, 1)));
}

// ----- one panel pair -----

TEST(PanelCorrespondenceTest, SquareOntoScaledRectangle) {
  // Source: unit square 20 x 20 cells; target: 3 x 1.5 rectangle at (5, 2), 30 x 15 cells.
  const Panel source = GridPanel("p", 20, 20, 1, 1);
  const Panel target = GridPanel("p", 30, 15, 3, 1.5, 5, 2);
  auto match = MatchPanels(source, target);
  ASSERT_TRUE(match.ok()) << match.status();
  EXPECT_EQ(match->source_corners.size(), 4u);
  EXPECT_EQ(match->target_corners.size(), 4u);
  // Corners map to corners: source corner (i, j) -> target corner at the affine image.
  ASSERT_EQ(match->corner_pairs.size(), 4u);
  auto affine = [&](int v) {
    return Eigen::RowVector2d(5 + 3 * source.positions(v, 0), 2 + 1.5 * source.positions(v, 1));
  };
  for (const auto& [s, t] : match->corner_pairs) {
    EXPECT_LT((affine(s) - target.positions.row(t)).norm(), 1e-9);
  }
  // Interior: every dense pair lies within half a target cell diagonal of the affine image
  // (both grids sample the same rectangle after alignment; the nearest target vertex of a point
  // is never farther than that).
  const double half_cell = 0.5 * std::hypot(0.1, 0.1);
  ASSERT_GT(match->vertex_pairs.size(), 300u);  // 441 source vertices
  for (const auto& [s, t] : match->vertex_pairs) {
    EXPECT_LE((affine(s) - target.positions.row(t)).norm(), half_cell + 1e-9);
  }
}

TEST(PanelCorrespondenceTest, CancelledTokenStops) {
  util::CancelToken token;
  token.Cancel();
  EXPECT_EQ(MatchPanels(GridPanel("p", 4, 4, 1, 1), GridPanel("p", 4, 4, 1, 1), {}, token)
                .status()
                .code(),
            absl::StatusCode::kCancelled);
}

TEST(PanelCorrespondenceTest, RotationSearchUndoesATurnedLayout) {
  // An L-shaped panel (no symmetry to confuse the search) and the same panel turned by 12
  // degrees, as a UV layout might store it: the search finds -12 and all corners pair.
  mesh::TriMesh grid = geometry::MakeGrid(8, 8, 2, 2);
  Panel l;
  l.label = "l";
  std::vector<int> keep;
  for (int f = 0; f < grid.num_faces(); ++f) {
    Eigen::RowVector3d c = Eigen::RowVector3d::Zero();
    for (int k = 0; k < 3; ++k) c += grid.positions.row(grid.faces(f, k)) / 3;
    if (c.x() < 1 || c.y() < 1) keep.push_back(f);
  }
  l.positions = grid.positions.leftCols<2>();
  l.faces.resize(static_cast<Eigen::Index>(keep.size()), 3);
  for (size_t i = 0; i < keep.size(); ++i) l.faces.row(i) = grid.faces.row(keep[i]);
  for (int v = 0; v < l.num_vertices(); ++v)
    l.garment_vertex.push_back(v), l.garment_uv.push_back(v);
  // The cut-away quarter's inner grid vertices stay as points no face uses: no contour, no
  // corners, and the deformation leaves them where the alignment put them.
  Panel turned = l;
  const double a = 12.0 * std::numbers::pi / 180.0;
  for (int v = 0; v < l.num_vertices(); ++v) {
    const double x = l.positions(v, 0), y = l.positions(v, 1);
    turned.positions.row(v) << std::cos(a) * x - std::sin(a) * y, std::sin(a) * x + std::cos(a) * y;
  }
  auto match = MatchPanels(turned, l);
  ASSERT_TRUE(match.ok()) << match.status();
  EXPECT_EQ(match->rotation_degrees, -12.0);
  EXPECT_EQ(match->corner_pairs.size(), 6u);
  for (const auto& [s, t] : match->corner_pairs) EXPECT_EQ(s, t);
}

TEST(PanelCorrespondenceTest, DegeneratePanelIsInvalidArgument) {
  Panel flat = GridPanel("flat", 2, 2, 1, 1);
  flat.positions.col(1).setZero();  // all on a line
  auto match = MatchPanels(flat, GridPanel("p", 2, 2, 1, 1));
  ASSERT_EQ(match.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(match.status().message(), HasSubstr("flat"));
}

// ----- patterns from garments, merge, split, pairing -----

// A 4 x 2 grid garment whose left half (x < 2) and right half are separate UV charts
// ("left", "right"); the right chart is rotated by 90 degrees and moved, as a UV layout would.
mesh::TriMesh TwoChartGarment() {
  mesh::TriMesh garment = geometry::MakeGrid(4, 2, 4, 2);
  garment.name = "two_charts";
  const int nv = garment.num_vertices();
  garment.label_names = {"left", "right"};
  garment.uvs.resize(2 * nv, 2);
  for (int v = 0; v < nv; ++v) {
    const double x = garment.positions(v, 0), y = garment.positions(v, 1);
    garment.uvs.row(v) << x, y;
    garment.uvs.row(nv + v) << 10 - y, x;  // rotated 90 degrees, shifted
  }
  garment.uv_faces = garment.faces;
  for (int f = 0; f < garment.num_faces(); ++f) {
    double cx = 0;
    for (int k = 0; k < 3; ++k) cx += garment.positions(garment.faces(f, k), 0) / 3;
    const bool right = cx > 2;
    garment.face_labels.push_back(right ? 1 : 0);
    if (right) garment.uv_faces.row(f).array() += nv;
  }
  return garment;
}

TEST(PatternTest, UvChartsBecomeLabelledPanelsWithExactGarmentVertices) {
  const mesh::TriMesh garment = TwoChartGarment();
  auto pattern = PatternFromUvCharts(garment);
  ASSERT_TRUE(pattern.ok()) << pattern.status();
  ASSERT_EQ(pattern->panels.size(), 2u);
  EXPECT_TRUE(pattern->exact_uvs);
  for (const Panel& panel : pattern->panels) {
    EXPECT_EQ(panel.num_vertices(), 9);  // 3 columns x 3 rows each, the seam column in both
    EXPECT_EQ(panel.num_faces(), 8);
    for (int v = 0; v < panel.num_vertices(); ++v) {
      EXPECT_EQ(panel.positions.row(v), garment.uvs.row(panel.garment_uv[v]));
    }
  }
  mesh::TriMesh unlabelled = garment;
  unlabelled.face_labels.clear();
  EXPECT_EQ(PatternFromUvCharts(unlabelled).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(PanelPairingTest, MergeTwoHalvesAlongTheirSeamGivesTheWholePanel) {
  const mesh::TriMesh garment = TwoChartGarment();
  Pattern pattern = *PatternFromUvCharts(garment);
  ASSERT_TRUE(MergePanels({.members = {"left", "right"}, .merged_label = "whole"}, &pattern).ok());
  ASSERT_EQ(pattern.panels.size(), 1u);
  const Panel& whole = pattern.panels[0];
  EXPECT_EQ(whole.label, "whole");
  EXPECT_EQ(whole.num_vertices(), garment.num_vertices());  // seam welded: 15, not 18
  EXPECT_EQ(whole.num_faces(), garment.num_faces());
  // The merged panel is the flat grid up to a rigid motion: every pairwise distance matches the
  // garment's.
  for (int a = 0; a < whole.num_vertices(); ++a) {
    for (int b = 0; b < whole.num_vertices(); ++b) {
      const double d2 = (whole.positions.row(a) - whole.positions.row(b)).norm();
      const double d3 = (garment.positions.row(whole.garment_vertex[a]) -
                         garment.positions.row(whole.garment_vertex[b]))
                            .norm();
      EXPECT_NEAR(d2, d3, 1e-9);
    }
  }
  EXPECT_EQ(MergePanels({.members = {"whole", "nope"}, .merged_label = "x"}, &pattern).code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(PanelPairingTest, SplitCutsAPanelByALineInItsUnitFrame) {
  Pattern pattern;
  pattern.name = "p";
  pattern.panels.push_back(GridPanel("front", 4, 4, 2, 4));
  ASSERT_TRUE(SplitPanel({.label = "front",
                          .point = {0.5, 0.25},
                          .normal = {0, 1},
                          .positive_label = "top",
                          .negative_label = "bottom"},
                         &pattern)
                  .ok());
  ASSERT_EQ(pattern.panels.size(), 2u);
  EXPECT_EQ(pattern.panels[0].label, "top");
  EXPECT_EQ(pattern.panels[0].num_faces(), 24);  // 3 of 4 rows
  EXPECT_EQ(pattern.panels[1].num_faces(), 8);
  EXPECT_EQ(SplitPanel(
                {.label = "top", .point = {0.5, 2.0}, .positive_label = "a", .negative_label = "b"},
                &pattern)
                .code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(PanelPairingTest, PairsByLabelAndReportsTheRest) {
  Pattern a, b;
  a.name = "a";
  b.name = "b";
  a.panels = {GridPanel("front", 2, 2, 1, 1), GridPanel("cuff", 2, 2, 1, 1)};
  b.panels = {GridPanel("hood", 2, 2, 1, 1), GridPanel("front", 2, 2, 1, 1)};
  auto pairing = PairPanels(a, b);
  ASSERT_TRUE(pairing.ok()) << pairing.status();
  ASSERT_EQ(pairing->pairs.size(), 1u);
  EXPECT_EQ(pairing->pairs[0].source, 0);
  EXPECT_EQ(pairing->pairs[0].target, 1);
  EXPECT_THAT(pairing->unpaired_source, ElementsAre("cuff"));
  EXPECT_THAT(pairing->unpaired_target, ElementsAre("hood"));
  b.panels.pop_back();
  auto none = PairPanels(a, b);
  ASSERT_EQ(none.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(none.status().message(), HasSubstr("share no panel label"));
}

TEST(PatternTest, SeparatelySentPatternMapsByNearestUvWithinTolerance) {
  const mesh::TriMesh garment = TwoChartGarment();
  // The pattern as its own mesh: the left chart's UVs as positions, z = 0, shifted by 0.01.
  mesh::TriMesh sent;
  sent.name = "sent";
  const Panel left = PatternFromUvCharts(garment)->panels[0];
  sent.positions = mesh::Positions::Zero(left.num_vertices(), 3);
  sent.positions.leftCols<2>() = left.positions;
  sent.positions.col(0).array() += 0.01;
  sent.faces = left.faces;
  sent.face_labels.assign(left.num_faces(), 0);
  sent.label_names = {left.label};
  auto pattern = PatternFromMeshes({sent});
  ASSERT_TRUE(pattern.ok()) << pattern.status();
  ASSERT_TRUE(MapPatternToGarment(garment, 0.05, &*pattern).ok());
  EXPECT_EQ(pattern->uv_misses, 0);
  EXPECT_FALSE(pattern->exact_uvs);
  EXPECT_EQ(pattern->panels[0].garment_vertex, left.garment_vertex);
  ASSERT_TRUE(MapPatternToGarment(garment, 0.001, &*pattern).ok());
  EXPECT_EQ(pattern->uv_misses, left.num_vertices());
  EXPECT_EQ(pattern->uv_tolerance, 0.001);
}

TEST(PatternCorrespondenceTest, MarkersAreOneToOneAndTheObjDrawsThem) {
  // Source: the two-chart garment merged into one panel; target: the same grid as one chart.
  const mesh::TriMesh source_garment = TwoChartGarment();
  mesh::TriMesh target_garment = geometry::MakeGrid(8, 4, 4, 2);
  target_garment.name = "target";
  target_garment.label_names = {"whole"};
  target_garment.face_labels.assign(target_garment.num_faces(), 0);
  PatternCorrespondenceOptions options;
  options.pairing.source_merges = {{.members = {"left", "right"}, .merged_label = "whole"}};
  auto result = ComputeGarmentCorrespondence(source_garment, target_garment, options);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_EQ(result->panels.size(), 1u);
  EXPECT_EQ(result->panels[0].matched_corners, 4);
  // Every source vertex (15) has a mutual-closest target vertex on the twice finer grid.
  EXPECT_EQ(result->markers.size(), 15u);
  for (const auto& m : result->markers) {
    EXPECT_LT(
        (source_garment.positions.row(m.source) - target_garment.positions.row(m.target)).norm(),
        1e-6);
  }
  const std::string obj = FormatPatternCorrespondenceObj(*result, {.pair_stride = 1});
  EXPECT_THAT(obj, HasSubstr("g corner_pairs\n"));
  int lines = 0;
  for (size_t p = obj.find("\nl "); p != std::string::npos; p = obj.find("\nl ", p + 1)) ++lines;
  EXPECT_EQ(lines, 15 + 4);
}

}  // namespace
}  // namespace tryon::pattern
