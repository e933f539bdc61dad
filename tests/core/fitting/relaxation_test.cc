#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "core/body/morph_target.h"
#include "core/fitting/cloth_relaxation.h"
#include "core/fitting/field_smoothing.h"
#include "core/fitting/fit_quality.h"
#include "core/fitting/penetration.h"
#include "core/geometry/primitives.h"
#include "core/geometry/triangle_index.h"
#include "core/mesh/obj_io.h"
#include "tests/independent_measures.h"
#include "tests/shared_data_fixtures.h"
#include "tests/test_data.h"

namespace tryon::fitting {
namespace {

// Largest |length / rest length - 1| over the edges.
double WorstStretch(const mesh::TriMesh& rest, const mesh::Positions& p) {
  auto q = MeasureFitQuality(rest, p, rest.positions, nullptr);
  EXPECT_TRUE(q.ok());
  return std::max(q->stretch_max - 1.0, 1.0 - q->stretch_min);
}

TEST(ClothRelaxationTest, UniformlyStretchedGridReturnsToRestLengths) {
  const mesh::TriMesh rest = geometry::MakeGrid(20, 20, 200.0, 200.0);
  const mesh::Positions stretched = rest.positions * 1.2;
  auto relaxed = RelaxCloth(rest, stretched, nullptr);
  ASSERT_TRUE(relaxed.ok()) << relaxed.status();
  EXPECT_EQ(relaxed->iterations, ClothRelaxationOptions{}.iterations);
  // The rest shape is reachable (zero energy), and the prefactored global step removes a global
  // scale misfit in a few iterations: 0.2% is far below any visible stretch (20% before).
  EXPECT_LT(WorstStretch(rest, relaxed->positions), 2e-3);
  EXPECT_NEAR(WorstStretch(rest, stretched), 0.2, 1e-9);
}

TEST(ClothRelaxationTest, ShapeTermAlsoReturnsToRest) {
  // The as-rigid-as-possible term is zero at the rest shape too, so it must not bias the result.
  const mesh::TriMesh rest = geometry::MakeGrid(20, 20, 200.0, 200.0);
  ClothRelaxationOptions options;
  options.shape_stiffness = 0.5;
  auto relaxed = RelaxCloth(rest, rest.positions * 1.2, nullptr, options);
  ASSERT_TRUE(relaxed.ok()) << relaxed.status();
  EXPECT_LT(WorstStretch(rest, relaxed->positions), 2e-3);
}

// One prepared relaxation shared by two jobs at once (the server's relaxation cache): Relax only
// reads it, so concurrent calls give what one call alone gives (and TSan sees no race).
TEST(ClothRelaxationTest, OnePreparedRelaxationServesConcurrentCalls) {
  const mesh::TriMesh rest = geometry::MakeTube(24, 12, 50.0, 300.0);
  const mesh::TriMesh sphere = geometry::MakeSubdividedIcosphere(3, 45.0);
  const geometry::TriangleIndex body(sphere.positions, sphere.faces);
  auto prepared = ClothRelaxation::Prepare(rest);
  ASSERT_TRUE(prepared.ok()) << prepared.status();
  const mesh::Positions starts[2] = {rest.positions * 0.9, rest.positions * 1.15};
  mesh::Positions alone[2], together[2];
  for (int i = 0; i < 2; ++i) {
    auto r = (*prepared)->Relax(starts[i], &body);
    ASSERT_TRUE(r.ok()) << r.status();
    alone[i] = r->positions;
  }
  std::thread threads[2];
  for (int i = 0; i < 2; ++i) {
    threads[i] = std::thread([&, i] {
      auto r = (*prepared)->Relax(starts[i], &body);
      if (r.ok()) together[i] = r->positions;
    });
  }
  for (std::thread& t : threads) t.join();
  for (int i = 0; i < 2; ++i) EXPECT_EQ(together[i], alone[i]) << "call " << i;
}

TEST(ClothRelaxationTest, GarmentAtRestStaysAtRest) {
  const mesh::TriMesh rest = geometry::MakeTube(32, 16, 100.0, 300.0);
  auto relaxed = RelaxCloth(rest, rest.positions, nullptr);
  ASSERT_TRUE(relaxed.ok());
  // A fixed point up to round-off: 2e-9 measured on a 100 mm tube (the shape term's weight,
  // 60 times the inertia's, scales the solve's rounding).
  EXPECT_LT((relaxed->positions - rest.positions).cwiseAbs().maxCoeff(), 1e-8);
}

// Pinned vertices stay where Relax finds them; the others still relax. A grid stretched 20% in x
// with its left column (x = 0) pinned: the column does not move (the pin weight is 1e6 times a
// spring's, so the springs' pull moves it by a micrometre at most), the free edges return to their
// rest lengths.
TEST(ClothRelaxationTest, PinnedVerticesStayPut) {
  const mesh::TriMesh rest = geometry::MakeGrid(10, 10, 100.0, 100.0);
  std::vector<uint8_t> pinned(rest.num_vertices(), 0);
  for (int v = 0; v < rest.num_vertices(); ++v) pinned[v] = rest.positions(v, 0) < 1e-9;
  mesh::Positions stretched = rest.positions;
  stretched.col(0) *= 1.2;  // across the columns only: the pinned column keeps its rest lengths
  ClothRelaxationOptions options;
  options.iterations = 100;
  auto prepared = ClothRelaxation::Prepare(rest, options, pinned);
  ASSERT_TRUE(prepared.ok()) << prepared.status();
  auto relaxed = (*prepared)->Relax(stretched, nullptr, options);
  ASSERT_TRUE(relaxed.ok());
  double pinned_moved = 0, free_edge_error = 0;
  for (int v = 0; v < rest.num_vertices(); ++v) {
    if (pinned[v]) {
      pinned_moved = std::max(pinned_moved, (relaxed->positions.row(v) - stretched.row(v)).norm());
    }
  }
  // The edge between the second and third columns, away from the pinned one.
  for (int v = 0; v < rest.num_vertices(); ++v) {
    if (std::abs(rest.positions(v, 0) - 20) > 1e-9) continue;
    for (int w = 0; w < rest.num_vertices(); ++w) {
      if (std::abs(rest.positions(w, 0) - 30) > 1e-9 ||
          std::abs(rest.positions(w, 1) - rest.positions(v, 1)) > 1e-9) {
        continue;
      }
      free_edge_error =
          std::max(free_edge_error,
                   std::abs((relaxed->positions.row(v) - relaxed->positions.row(w)).norm() - 10.0));
    }
  }
  EXPECT_LT(pinned_moved, 1e-3);
  EXPECT_LT(free_edge_error, 0.05);  // of 10 mm; stretched by 2 mm at the start
  EXPECT_EQ(ClothRelaxation::Prepare(rest, options, std::vector<uint8_t>(3, 1)).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(ClothRelaxationTest, TooSmallSphereIsStretchedOverTheBody) {
  // A garment sphere of radius 100 on a body sphere of radius 105: the garment must end outside
  // (clearance 2), stretched evenly by about (105 + 2) / 100 = 1.07 (polygon sag aside).
  const mesh::TriMesh body = geometry::MakeSubdividedIcosphere(4, 105.0);
  const geometry::TriangleIndex index(body.positions, body.faces);
  const mesh::TriMesh garment = geometry::MakeSubdividedIcosphere(3, 100.0);
  auto relaxed = RelaxCloth(garment, garment.positions, &index);
  ASSERT_TRUE(relaxed.ok()) << relaxed.status();
  auto q = MeasureFitQuality(garment, relaxed->positions, garment.positions, &index);
  ASSERT_TRUE(q.ok());
  EXPECT_EQ(q->inside, 0);
  EXPECT_EQ(q->flipped, 0);
  EXPECT_NEAR(q->stretch_p50, 1.07, 0.01);
  EXPECT_GT(q->stretch_min, 1.03);
  EXPECT_LT(q->stretch_max, 1.11);
  EXPECT_NEAR(q->mean_body_distance, 2.0, 0.1);
}

// Where the garment's normals agree with the skin under it (a sphere in a sphere), the crease
// rule chooses the closest skin anyway: the plain closest skin (crease_rule false) gives the
// same garment, and computes no normals for it.
TEST(ClothRelaxationTest, WithoutTheCreaseRuleAnAgreeingGarmentEndsTheSame) {
  const mesh::TriMesh body = geometry::MakeSubdividedIcosphere(4, 105.0);
  const geometry::TriangleIndex index(body.positions, body.faces);
  const mesh::TriMesh garment = geometry::MakeSubdividedIcosphere(3, 100.0);
  ClothRelaxationOptions plain;
  plain.crease_rule = false;
  auto with = RelaxCloth(garment, garment.positions, &index);
  auto without = RelaxCloth(garment, garment.positions, &index, plain);
  ASSERT_TRUE(with.ok() && without.ok());
  EXPECT_EQ(with->positions, without->positions);
  EXPECT_EQ(with->body_queries, without->body_queries);
}

// A 100 x 40 mm grid folded by 90 degrees along its middle (x = 50), as the rest garment too.
mesh::TriMesh FoldedGrid() {
  const mesh::TriMesh flat = geometry::MakeGrid(10, 4, 100.0, 40.0);
  mesh::TriMesh folded = flat;
  for (int v = 0; v < folded.num_vertices(); ++v) {
    const double x = flat.positions(v, 0);
    if (x > 50) folded.positions.row(v) << 50, flat.positions(v, 1), -(x - 50);
  }
  return folded;
}

TEST(ClothRelaxationTest, FlatBendingRestFlattensAFold) {
  // A grid folded by 90 degrees along its middle: with the paper's unfolded cross-spring lengths
  // the relaxation opens the fold (the far corners move apart); with kRestShape it stays.
  const mesh::TriMesh folded = FoldedGrid();
  ClothRelaxationOptions options;
  options.bending_stiffness = 1.0;
  options.iterations = 100;
  options.shape_stiffness = 0;  // the shape term would keep the fold too
  auto keep = RelaxCloth(folded, folded.positions, nullptr, options);
  options.bending_rest = BendingRest::kFlat;
  auto open = RelaxCloth(folded, folded.positions, nullptr, options);
  ASSERT_TRUE(keep.ok() && open.ok());
  const auto span = [](const mesh::Positions& p) { return (p.row(0) - p.row(10)).norm(); };
  EXPECT_NEAR(span(keep->positions), span(folded.positions), 1e-6);
  // The cross springs open it slowly (a soft mode): 100 iterations widen the span by a few mm.
  EXPECT_GT(span(open->positions), span(folded.positions) + 3.0);
}

// Weak cross springs act through the right-hand side with the previous iterate instead of the
// matrix (cloth_relaxation.cc: a splitting with the same fixed point, reached along another
// path). The folded grid with the paper's flat cross-spring lengths, where they alone open the
// fold: a bending weight just under the switch (lagged) and one just over it (in the matrix) must
// open it alike. Opening is a soft mode, still moving after 30000 iterations, so the paths are
// compared at 1000: measured 4.6 mm of opening and 0.18 mm (4%) between the two; 10% allowed. A
// wrong sign or a missing term in the lagged part keeps the fold shut or blows it up.
TEST(ClothRelaxationTest, LaggedCrossSpringsOpenAFoldLikeAssembledOnes) {
  const mesh::TriMesh folded = FoldedGrid();
  ClothRelaxationOptions options;
  options.bending_rest = BendingRest::kFlat;
  options.shape_stiffness = 0;
  options.iterations = 1000;
  options.bending_stiffness = 0.0625;  // 8 x 0.0625 = half the edge weight 1: lagged
  auto lagged = RelaxCloth(folded, folded.positions, nullptr, options);
  options.bending_stiffness = 0.0626;  // just over: in the matrix
  auto assembled = RelaxCloth(folded, folded.positions, nullptr, options);
  ASSERT_TRUE(lagged.ok() && assembled.ok());
  const double opened = (assembled->positions - folded.positions).rowwise().norm().maxCoeff();
  const double apart = (lagged->positions - assembled->positions).rowwise().norm().maxCoeff();
  std::printf("fold opened by up to %.2f mm; lagged vs assembled %.2f mm\n", opened, apart);
  EXPECT_GT(opened, 1.0);
  EXPECT_LT(apart, 0.1 * opened);
}

TEST(ClothRelaxationTest, RejectsBadInput) {
  const mesh::TriMesh rest = geometry::MakeGrid(2, 2, 1.0, 1.0);
  EXPECT_EQ(ClothRelaxation::Prepare(mesh::TriMesh{}).status().code(),
            absl::StatusCode::kInvalidArgument);
  ClothRelaxationOptions bad;
  bad.inertia = 0;
  EXPECT_EQ(ClothRelaxation::Prepare(rest, bad).status().code(),
            absl::StatusCode::kInvalidArgument);
  auto prepared = ClothRelaxation::Prepare(rest);
  ASSERT_TRUE(prepared.ok());
  EXPECT_EQ((*prepared)->Relax(rest.positions.topRows(2), nullptr).status().code(),
            absl::StatusCode::kInvalidArgument);
  ClothRelaxationOptions bad_damping;
  bad_damping.damping = 2;
  EXPECT_EQ((*prepared)->Relax(rest.positions, nullptr, bad_damping).status().code(),
            absl::StatusCode::kInvalidArgument);
  util::CancelToken cancelled;
  cancelled.Cancel();
  EXPECT_EQ((*prepared)->Relax(rest.positions, nullptr, {}, cancelled).status().code(),
            absl::StatusCode::kCancelled);
}

// Places a MakeHuman clothes OBJ on the base body with its .mhclo binding (test-only, minimal:
// the `x/y/z_scale a b s` lines and the `verts 0` block of `a b c wa wb wc ox oy oz` lines): vertex
// = sum_k w_k base[a_k] + offset * scale, scale per axis = |base[a].axis - base[b].axis| / s.
// `base` are ALL base.obj vertices (the suit binds to the helper-tights geometry), decimetres.
absl::StatusOr<mesh::Positions> RefitWithBinding(const std::string& mhclo_path,
                                                 const mesh::Positions& base, int num_vertices) {
  std::ifstream in(mhclo_path);
  if (!in) return absl::NotFoundError(mhclo_path);
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();
  mesh::Positions out(num_vertices, 3);
  int row = 0;
  bool in_verts = false;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream words(line);
    std::string key;
    if (!(words >> key)) continue;
    const int axis = key == "x_scale" ? 0 : key == "y_scale" ? 1 : key == "z_scale" ? 2 : -1;
    if (axis >= 0) {
      int a, b;
      double s;
      words >> a >> b >> s;
      scale[axis] = std::abs(base(a, axis) - base(b, axis)) / s;
      continue;
    }
    if (key == "verts") {
      in_verts = true;
      continue;
    }
    if (!in_verts) continue;
    std::istringstream all(line);
    int idx[3];
    double w[3], o[3];
    if (!(all >> idx[0] >> idx[1] >> idx[2] >> w[0] >> w[1] >> w[2] >> o[0] >> o[1] >> o[2])) {
      break;  // the block ended
    }
    if (row >= num_vertices) return absl::InvalidArgumentError("too many binding lines");
    Eigen::RowVector3d p = Eigen::RowVector3d::Zero();
    for (int k = 0; k < 3; ++k) p += w[k] * base.row(idx[k]);
    for (int d = 0; d < 3; ++d) p[d] += o[d] * scale[d];
    out.row(row++) = p;
  }
  if (row != num_vertices) return absl::InvalidArgumentError("binding does not cover the garment");
  return out;
}

// Real data, the whole abnormality resolution on the MakeHuman casual suit.
//
// Placement: the data README says the clothes OBJ is stored ~8.17 dm above base.obj, but the file
// does not bear that out (suit y -7.38..5.47 dm, body -8.17..8.49 dm: subtracting 8.17 dm leaves
// the suit 177 mm from the skin on average; as stored it is 20 mm away with 42% of it inside). So
// the suit is placed with its own .mhclo binding (RefitWithBinding above): 5.4 mm from the skin on
// average, as a tight suit drawn on MakeHuman's tights helper should be, though 22% of its vertices
// lie up to ~15 mm inside the body (the README's 0.7% could not be reproduced with this reading of
// the binding). That placed suit is the rest garment C_R.
//
// Target: the base body with a bigger measure morph target at weight 1 (offsets in decimetres,
// x100), the garment left where it was, so that it penetrates: "all valid" (nothing was
// transferred, the field smoothing re-solves nothing), then push-out, relaxation and quality do the
// work.
struct SuitCase {
  mesh::TriMesh rest;      // C_R in mm
  mesh::TriMesh base_obj;  // every base.obj vertex, decimetres (the binding's frame)
};

const SuitCase* LoadSuit() {
  static const SuitCase* loaded = [] {
    auto* c = new SuitCase;
    const std::string dir = "makehuman/clothes/female_casualsuit01/";
    auto suit = mesh::ReadObj(tryon::testing::DataPath(dir + "female_casualsuit01.obj"));
    auto base = mesh::ReadObj(tryon::testing::DataPath("makehuman/base.obj"));
    if (!suit.ok() || !base.ok()) return static_cast<SuitCase*>(nullptr);
    auto bound = RefitWithBinding(tryon::testing::DataPath(dir + "female_casualsuit01.mhclo"),
                                  base->positions, suit->num_vertices());
    if (!bound.ok()) return static_cast<SuitCase*>(nullptr);
    c->rest = *std::move(suit);
    c->rest.name = "female_casualsuit01 (bound to the base body)";
    c->rest.positions = *bound * 100.0;  // dm -> mm
    c->base_obj = *std::move(base);
    return c;
  }();
  return loaded;
}

void RunSuitOnMorphedBody(const std::string& morph_name, double min_within_share) {
  const body::BodyTemplate* base = tryon::testing::SharedMakeHumanTemplate();
  const SuitCase* suit = LoadSuit();
  ASSERT_NE(base, nullptr);
  ASSERT_NE(suit, nullptr);
  const mesh::TriMesh& rest = suit->rest;

  mesh::TriMesh target = base->mesh;
  target.name = "base body + " + morph_name;
  auto morph = body::ReadMorphTarget(
      tryon::testing::DataPath("makehuman/targets/measure/" + morph_name + ".target"));
  ASSERT_TRUE(morph.ok()) << morph.status();
  std::vector<int> body_index(suit->base_obj.num_vertices(), -1);
  for (size_t v = 0; v < base->original_vertex_index.size(); ++v) {
    body_index[base->original_vertex_index[v]] = static_cast<int>(v);
  }
  for (const body::MorphOffset& o : morph->offsets) {
    if (o.vertex < static_cast<int>(body_index.size()) && body_index[o.vertex] >= 0) {
      target.positions.row(body_index[o.vertex]) += 100.0 * o.offset.transpose();  // dm -> mm
    }
  }
  const geometry::TriangleIndex body(target.positions, target.faces);

  const mesh::Positions& transferred = rest.positions;  // the garment stays as it was
  auto before = MeasureFitQuality(rest, transferred, transferred, &body);
  ASSERT_TRUE(before.ok());
  auto smoothed =
      SmoothTranslationField(rest, transferred, std::vector<uint8_t>(rest.num_vertices(), 1));
  ASSERT_TRUE(smoothed.ok());
  mesh::Positions positions = smoothed->positions;
  const double kClearance = 2.0;
  auto pushed = PushOutOfBody(body, rest.faces, positions, {.clearance = kClearance});
  ASSERT_TRUE(pushed.ok());
  auto after_push = MeasureFitQuality(rest, positions, transferred, &body);
  ClothRelaxationOptions options;
  options.clearance = kClearance;
  auto relaxed = RelaxCloth(rest, positions, &body, options);
  ASSERT_TRUE(relaxed.ok()) << relaxed.status();
  auto after = MeasureFitQuality(rest, relaxed->positions, transferred, &body);
  ASSERT_TRUE(after.ok() && after_push.ok());

  const auto print = [](const char* label, const FitQuality& q) {
    std::cout << "  " << label << ": inside " << q.inside << " (" << 100 * q.inside_share
              << "%), edges within 10% " << 100 * q.stretch_within_share << "%, stretch min "
              << q.stretch_min << " p05 " << q.stretch_p05 << " p50 " << q.stretch_p50 << " p95 "
              << q.stretch_p95 << " max " << q.stretch_max << ", flipped " << q.flipped
              << ", mean distance " << q.mean_body_distance << " mm\n";
  };
  std::cout << rest.name << " on " << target.name << ":\n";
  print("before", *before);
  std::cout << "  push-out: inside " << pushed->inside_before << " -> " << pushed->inside_after
            << ", moved " << pushed->moved << ", deepest " << pushed->max_depth_before
            << " mm, longest push " << pushed->max_displacement << " mm\n";
  print("pushed", *after_push);
  print("relaxed", *after);
  std::cout << "  relaxation: " << relaxed->iterations << " iterations, " << relaxed->body_queries
            << " body queries, " << relaxed->refactorizations << " refactorisations, "
            << relaxed->contacts << " vertices moved by the final pass\n";

  // The morph must make the suit penetrate more than on the base body, or the test proves little.
  EXPECT_GT(before->inside_share, 0.25);
  // Inside: the final exact collision pass puts every vertex `clearance` outside its skin (with
  // re-pushes in creases), so only a crease narrower than twice the clearance could keep one
  // inside. The brief's bound is 0.5%, under the 0.7% that MakeHuman's own refit is said to leave.
  EXPECT_LE(after->inside_share, 0.005);
  // Stretch: the morph widens the body by up to ~3 cm locally; the suit (fitted to the base body)
  // must stretch there, but the relaxation spreads it along the garment so that nearly every edge
  // ends within +-10% of its rest length (brief: >= 95%; measured 96.95% and 97.37%, from 92.5%
  // and 95.8% after the bare push-out; the suit has 6,436 edges, quads plus their diagonals).
  EXPECT_GE(after->stretch_within_share, min_within_share);
  // The same two figures by the test's own measure (tests/independent_measures.h), which must
  // agree: inside (the suit left as it was: 27.6% and 36.4%) and the stretch.
  const tryon::testing::SurfaceProbe probe(target.positions, target.faces);
  const tryon::testing::DistanceSummary own =
      tryon::testing::MeasureAgainstSurface(relaxed->positions, probe);
  const tryon::testing::StretchSummary own_stretch =
      tryon::testing::MeasureStretch(rest.positions, relaxed->positions, rest.faces);
  EXPECT_LE(own.inside_share, 0.005);
  EXPECT_GE(own_stretch.within_10pct_share, min_within_share);
  EXPECT_NEAR(own_stretch.within_10pct_share, after->stretch_within_share, 0.005);
  // No triangle may end turned over relative to the garment as it was.
  EXPECT_EQ(after->flipped, 0);
}

TEST(ClothRelaxationTest, SuitBindingPlacementHugsTheBaseBody) {
  TRYON_REQUIRE_DATA("makehuman/clothes/female_casualsuit01/female_casualsuit01.mhclo");
  TRYON_REQUIRE_DATA("makehuman/base.obj");
  const body::BodyTemplate* base = tryon::testing::SharedMakeHumanTemplate();
  const SuitCase* suit = LoadSuit();
  ASSERT_NE(base, nullptr);
  ASSERT_NE(suit, nullptr);
  const geometry::TriangleIndex body(base->mesh.positions, base->mesh.faces);
  auto q = MeasureFitQuality(suit->rest, suit->rest.positions, suit->rest.positions, &body);
  ASSERT_TRUE(q.ok());
  std::cout << "suit on the base body: mean distance " << q->mean_body_distance << " mm, max "
            << q->max_body_distance << " mm, inside " << q->inside << " (" << 100 * q->inside_share
            << "%)\n";
  // A skin-tight suit sits a few mm from the skin; a wrong frame (the README's 8.17 dm offset gives
  // 177 mm, the OBJ as stored 20 mm) would be far off.
  EXPECT_LT(q->mean_body_distance, 10.0);
}

TEST(ClothRelaxationTest, SuitOnBodyWithWiderWaist) {
  TRYON_REQUIRE_DATA("makehuman/clothes/female_casualsuit01/female_casualsuit01.mhclo");
  TRYON_REQUIRE_DATA("makehuman/base.obj");
  RunSuitOnMorphedBody("measure-waist-circ-incr", 0.95);
}

TEST(ClothRelaxationTest, SuitOnBodyWithWiderThighs) {
  TRYON_REQUIRE_DATA("makehuman/clothes/female_casualsuit01/female_casualsuit01.mhclo");
  TRYON_REQUIRE_DATA("makehuman/base.obj");
  RunSuitOnMorphedBody("measure-thigh-circ-incr", 0.95);
}

}  // namespace
}  // namespace tryon::fitting
