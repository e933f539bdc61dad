// The fit job end to end on real data: the Korosteleva tee (draped on the SMPL-based template
// body, T-pose, metres; the tee in centimetres) onto the MakeHuman body (other topology, A-pose,
// millimetres).

#include "core/jobs/fit_job.h"

#include <cstdio>
#include <memory>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "core/body/mhclo.h"
#include "core/body/morph_target.h"
#include "core/geometry/primitives.h"
#include "core/mesh/obj_io.h"
#include "tests/independent_measures.h"
#include "tests/shared_data_fixtures.h"
#include "tests/test_data.h"

namespace tryon::jobs {
namespace {

constexpr char kSmplBody[] = "garments/pattern_generator/bodies/f_smpl_template.obj";

double Quality(const FitJobOutput& out, const std::string& key) {
  for (const auto& [k, v] : out.quality)
    if (k == key) return v;
  ADD_FAILURE() << "no quality figure " << key;
  return 0;
}

struct TeeOnSmpl {
  std::shared_ptr<const mesh::TriMesh> body, tee;
};

// The tee as draped on its body, both in millimetres.
TeeOnSmpl LoadTeeOnSmpl() {
  auto smpl = mesh::ReadObj(testing::DataPath(kSmplBody));
  EXPECT_TRUE(smpl.ok()) << smpl.status();
  smpl->name = "f_smpl_template";
  smpl->positions *= 1000.0;  // metres -> millimetres
  auto tee = std::make_shared<mesh::TriMesh>(*testing::SharedTee(testing::kTeeA));
  tee->positions *= 10.0;  // centimetres -> millimetres
  return {std::make_shared<const mesh::TriMesh>(*std::move(smpl)), tee};
}

// The test's own figures of a garment on a body (tests/independent_measures.h: its own distance,
// inside test and edge lengths, never the job's quality figures).
struct OnBody {
  testing::DistanceSummary distance;
  testing::ClearanceChange clearance;  // against the input garment on its reference body
  testing::StretchSummary stretch;     // against the input garment's edge lengths
  testing::FoldSummary folds;
};

OnBody MeasureOnBody(const mesh::TriMesh& garment, const testing::SurfaceProbe& reference,
                     const mesh::Positions& positions, const testing::SurfaceProbe& body) {
  return {testing::MeasureAgainstSurface(positions, body),
          testing::MeasureClearanceChange(garment.positions, reference, positions, body),
          testing::MeasureStretch(garment.positions, positions, garment.faces),
          testing::MeasureFolds(positions, garment.faces, 1e-6)};
}

void PrintOnBody(const char* what, const OnBody& m) {
  std::printf(
      "  %-15s distance to the body mean %6.1f mm, p95 %6.1f mm, max %6.1f mm; clearance "
      "change mean %6.1f mm, p95 %6.1f mm; inside %5.2f%%; edges within 10%% %5.1f%%, stretch "
      "%.2f..%.2f; folded faces %d, degenerate %d\n",
      what, m.distance.mean, m.distance.p95, m.distance.max, m.clearance.mean, m.clearance.p95,
      100 * m.distance.inside_share, 100 * m.stretch.within_10pct_share, m.stretch.min,
      m.stretch.max, m.folds.folded_faces, m.folds.degenerate);
}

// A fit and the test's own measure of it, beside two results it must beat: the garment left
// where it was (a fit that does nothing) and the garment moved 1 m up (a fit that throws it
// away: inside nothing, unstretched, unfolded, so it passes every bound but distance).
struct Fitted {
  FitJobOutput out;
  OnBody fitted, unchanged, moved_away;
};

Fitted Fit(const TeeOnSmpl& on, std::shared_ptr<const mesh::TriMesh> target, const char* what) {
  RecordingObserver observer;
  StageRunner runner(observer, NeverCancelled());
  auto out = RunFitJob({on.body, on.tee, target}, {}, runner);
  EXPECT_TRUE(out.ok()) << out.status();
  if (!out.ok()) return {};
  EXPECT_EQ(out->garment.num_vertices(), on.tee->num_vertices());
  std::printf(
      "%s -> %s: the job's own figures: inside %.2f%%, edges within 10%% %.1f%%, flipped %g\n",
      on.tee->name.c_str(), what, 100 * Quality(*out, "inside_share"),
      100 * Quality(*out, "stretch_within_10pct_share"), Quality(*out, "flipped_triangles"));
  for (const StageReport& r : observer.reports) {
    std::printf("  %-13s %7.1f ms", r.name.c_str(), r.wall_ms);
    if (r.name == "repair" || r.name == "unfold") {
      for (const auto& [k, v] : r.stats) std::printf(" %s=%g", k.c_str(), v);
    }
    std::printf("\n");
  }
  const testing::SurfaceProbe body(target->positions, target->faces);
  const testing::SurfaceProbe reference(on.body->positions, on.body->faces);
  Fitted f;
  f.fitted = MeasureOnBody(*on.tee, reference, out->garment.positions, body);
  f.unchanged = MeasureOnBody(*on.tee, reference, on.tee->positions, body);
  mesh::Positions up = on.tee->positions;
  up.col(1).array() += 1000.0;
  f.moved_away = MeasureOnBody(*on.tee, reference, up, body);
  PrintOnBody("fitted", f.fitted);
  PrintOnBody("do-nothing", f.unchanged);
  PrintOnBody("moved 1 m away", f.moved_away);
  f.out = *std::move(out);
  return f;
}

// The tee on its target body, by the test's own measure (Fit() prints the fit, the garment left
// unchanged and the garment moved 1 m away). The bounds sit between the fit and both of those.
struct OnBodyBounds {
  double mean_mm, p95_mm;  // distance of the garment's vertices to the body's surface
  double inside_share;     // vertices inside the body
  double within_10pct;     // edges within +-10% of their input length
  double clearance_mean_mm, clearance_p95_mm;  // change of each vertex's signed clearance
};
// Onto the SMPL body 8% wider (and back): the loose tee keeps its clearance, so the distance to
// the body alone cannot tell the fit (29.0 mm mean, 131.6 p95) from the tee left unchanged (27.2,
// 127.1), which sits 33% inside; moved 1 m away it is 546 / 769 mm off. Bounds 40 / 160 mm catch
// that; inside <= 0.5% (the issue's; measured 0) catches the unchanged tee; the clearance change
// (fit 2.6 mean / 7.2 p95 mm, unchanged 7.8 / 13.1, away 514 / 761) bounds 5 / 10 mm catch
// both. Stretch >= 95% within 10% (the issue's; measured 99.9%). The fit back onto the
// reference (fit 4.6 / 11.7, the fitted tee left where it is 7.8 / 13.2) gets 6.5 / 12.5.
constexpr OnBodyBounds kWiderBounds{40, 160, 0.005, 0.95, 5, 10};
constexpr OnBodyBounds kWiderBackBounds{45, 160, 0.005, 0.95, 6.5, 12.5};
// SMPL -> MakeHuman (other topology and pose, A-pose arms): measured 29.1-29.6 mm mean, 78.3-82.1
// p95 over the noise seeds and the holed body, clearance change 17.7-18.3 / 49.7-50.7; the tee
// left where it is 70.3 / 190.3 (13.8% inside; clearance 50.1 / 133.5), moved 1 m away 284 / 506.
// Bounds 40 / 110, clearance 30 / 80: a third above the fit, well below the do-nothing. Back onto
// the SMPL body: 30.4 / 125.0, clearance 17.9 / 54.8, the MakeHuman fit left in place 72.9 /
// 171.7 (clearance 57.8 / 151.9): bounds 40 / 150, clearance 30 / 90; 95.3% of its edges within
// 10% of the original tee's after two fits, bound 90%.
constexpr OnBodyBounds kAcrossBounds{40, 110, 0.005, 0.95, 30, 80};
constexpr OnBodyBounds kAcrossBackBounds{40, 150, 0.005, 0.90, 30, 90};

void ExpectOnTheBody(const Fitted& f, const OnBodyBounds& b, const std::string& what = "") {
  EXPECT_LE(f.fitted.distance.mean, b.mean_mm) << what;
  EXPECT_LE(f.fitted.distance.p95, b.p95_mm) << what;
  EXPECT_LE(f.fitted.distance.inside_share, b.inside_share) << what;
  EXPECT_GE(f.fitted.stretch.within_10pct_share, b.within_10pct) << what;
  EXPECT_LE(f.fitted.clearance.mean, b.clearance_mean_mm) << what;
  EXPECT_LE(f.fitted.clearance.p95, b.clearance_p95_mm) << what;
}

// The same body 8% wider and deeper (a larger person of the same height).
std::shared_ptr<const mesh::TriMesh> WiderBody(const mesh::TriMesh& body) {
  auto wider = std::make_shared<mesh::TriMesh>(body);
  wider->name = body.name + "_wider";
  const Eigen::RowVector3d centre = wider->positions.colwise().mean();
  for (int axis : {0, 2}) {
    wider->positions.col(axis) =
        (wider->positions.col(axis).array() - centre[axis]) * 1.08 + centre[axis];
  }
  return wider;
}

TEST(FitJobTest, TeeOntoALargerBodyOfTheSameMesh) {
  TRYON_REQUIRE_DATA(kSmplBody);
  TRYON_REQUIRE_DATA(testing::kTeesDir);
  const TeeOnSmpl on = LoadTeeOnSmpl();
  // The same body 8% wider and deeper (a larger person of the same height): the direct vertex
  // correspondence path. The tee is tight on it, which is the point: it must not be resized.
  const Fitted f = Fit(on, WiderBody(*on.body), "a wider body");
  const FitJobOutput& out = f.out;
  ExpectOnTheBody(f, kWiderBounds);
  // The bounds. Inside <= 0.5%: the push-out and the relaxation's collisions leave no
  // vertex inside on their own; what may remain are vertices pressed into concave skin (armpits),
  // a handful in 11k. Edges within +-10% >= 95%: an 8% wider body stretches the tee's girth by
  // about that much where it touches, and the relaxation spreads the strain over the free parts.
  // No flipped triangle (turned over against a neighbour) and none turned from the transfer: the
  // same pose, so nothing folds.
  EXPECT_LE(Quality(out, "inside_share"), 0.005);
  EXPECT_GE(Quality(out, "stretch_within_10pct_share"), 0.95);
  EXPECT_EQ(Quality(out, "flipped_triangles"), 0);
  EXPECT_EQ(Quality(out, "turned_triangles"), 0);
}

double MeanDeviation(const mesh::Positions& a, const mesh::Positions& b) {
  return (a - b).rowwise().norm().mean();
}

double GarmentHeight(const mesh::TriMesh& garment) {
  return garment.positions.col(1).maxCoeff() - garment.positions.col(1).minCoeff();
}

// The paper's Fig. 12: fit onto a target, then back onto the reference (the fitted garment as the
// garment, the target as the reference body). Both fits must land on their body (a fit that did
// nothing would pass the round trip alone). The bound: a mean deviation from the
// original of at most 1% of the garment's height. Same mesh here (the wider body): every stage
// but the relaxation is invertible, and the relaxation settles the garment at its rest lengths
// both ways. Measured 2.7 mm, 0.48% of the tee's 569 mm.
TEST(FitJobTest, RefitBackOntoTheReferenceGivesTheGarmentBack) {
  TRYON_REQUIRE_DATA(kSmplBody);
  TRYON_REQUIRE_DATA(testing::kTeesDir);
  const TeeOnSmpl on = LoadTeeOnSmpl();
  const auto wider = WiderBody(*on.body);
  const Fitted there = Fit(on, wider, "a wider body");
  ExpectOnTheBody(there, kWiderBounds);
  const TeeOnSmpl fitted{wider, std::make_shared<const mesh::TriMesh>(there.out.garment)};
  const Fitted back = Fit(fitted, on.body, "the reference again");
  ExpectOnTheBody(back, kWiderBackBounds);
  const double height = GarmentHeight(*on.tee);
  const double deviation = MeanDeviation(back.out.garment.positions, on.tee->positions);
  std::printf("refit back: mean deviation %.2f mm = %.2f%% of the garment's height (%.0f mm)\n",
              deviation, 100 * deviation / height, height);
  EXPECT_LE(deviation, 0.01 * height);
}

// Other topology, other pose (T-pose -> MakeHuman's A-pose), a loose kimono-sleeved tee. The
// issue's bounds: inside <= 0.5%, >= 95% of the edges within 10% and no flipped triangle are met
// (measured 0%, 96.0% and 0 of 22.6k faces; the job is deterministic). The flips are the hard
// part: the lowered arms crumple the sleeves' undersides; the relaxation leaves 89 abnormal
// vertices (on a fold or a tear), the abnormality repair 7 flipped triangles and the fold
// opening none; the worst edge ends at 1.39x its rest length. Guarded: the worst edge at most 2x
// (the repair's tear bound is 1.5x), no degenerate triangle (the result must be a valid input
// again). The refit back within 1% of the height is NOT met across topologies: measured 3.5%
// (the same-mesh case above meets it), bound 5%. docs/ALGORITHMS.md says what is missing.
TEST(FitJobTest, TeeFromTheSmplBodyOntoTheMakeHumanBodyAndBack) {
  TRYON_REQUIRE_DATA(kSmplBody);
  TRYON_REQUIRE_DATA(testing::kTeesDir);
  const body::BodyTemplate* mh = testing::SharedMakeHumanTemplate();
  ASSERT_NE(mh, nullptr);
  const TeeOnSmpl on = LoadTeeOnSmpl();
  auto target = std::make_shared<const mesh::TriMesh>(mh->mesh);
  const Fitted f = Fit(on, target, "MakeHuman");
  const FitJobOutput& out = f.out;
  ExpectOnTheBody(f, kAcrossBounds);
  EXPECT_LE(Quality(out, "inside_share"), 0.005);
  EXPECT_GE(Quality(out, "stretch_within_10pct_share"), 0.95);
  EXPECT_EQ(Quality(out, "flipped_triangles"), 0);
  EXPECT_LE(Quality(out, "stretch_max"), 2.0);
  EXPECT_EQ(Quality(out, "degenerate_triangles"), 0);
  const TeeOnSmpl fitted{target, std::make_shared<const mesh::TriMesh>(out.garment)};
  const Fitted back = Fit(fitted, on.body, "the SMPL body again");
  ExpectOnTheBody(back, kAcrossBackBounds);
  const double height = GarmentHeight(*on.tee);
  const double deviation = MeanDeviation(back.out.garment.positions, on.tee->positions);
  std::printf("refit back across topologies: mean deviation %.1f mm = %.1f%% of the height\n",
              deviation, 100 * deviation / height);
  EXPECT_LE(deviation, 0.05 * height);
}

// The same fit with every input coordinate rounded to float32 (what the RPC carries) and moved by
// up to 1 um: a job whose outcome hung on the last digits would not be one to ship. The
// crumpled sleeves make the path there chaotic (85 flipped triangles after the relaxation on the
// exact inputs, 66 to 102 on these), and the repair's rounds take different turns from there.
// Measured on these 8 inputs (seed 0 is the rounding alone): no flipped triangle, worst edge
// 1.39x at most, 95.8-96.2% of the edges within 10%; over 32 such inputs none keeps a fold.
// Before this session's fold opening and the plain closest skin in the push-out, relaxation and
// repair (the crease rule reads the skin off the crumpled garment's normals), 7 of 32 ended
// without a fold, 4.0 flipped on average, and seed 7 left a worst edge of 16x. Guarded on each:
// the inside and stretch bounds, the worst edge within 2x, at most 4 flipped triangles.
TEST(FitJobTest, TeeOntoMakeHumanHoldsUnderMicronNoise) {
  TRYON_REQUIRE_DATA(kSmplBody);
  TRYON_REQUIRE_DATA(testing::kTeesDir);
  const body::BodyTemplate* mh = testing::SharedMakeHumanTemplate();
  ASSERT_NE(mh, nullptr);
  const TeeOnSmpl exact = LoadTeeOnSmpl();
  for (int seed = 0; seed < 8; ++seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> noise(-1e-3, 1e-3);
    auto perturbed = [&](const mesh::TriMesh& m) {
      auto copy = std::make_shared<mesh::TriMesh>(m);
      for (int v = 0; v < copy->num_vertices(); ++v) {
        for (int k = 0; k < 3; ++k) {
          const double x = copy->positions(v, k) + (seed > 0 ? noise(rng) : 0.0);
          copy->positions(v, k) = static_cast<double>(static_cast<float>(x));
        }
      }
      return std::shared_ptr<const mesh::TriMesh>(copy);
    };
    const TeeOnSmpl on{perturbed(*exact.body), perturbed(*exact.tee)};
    const std::string what = "MakeHuman, inputs float32, noise seed " + std::to_string(seed);
    const Fitted f = Fit(on, perturbed(mh->mesh), what.c_str());
    const FitJobOutput& out = f.out;
    ExpectOnTheBody(f, kAcrossBounds, what);
    EXPECT_LE(Quality(out, "inside_share"), 0.005) << what;
    EXPECT_GE(Quality(out, "stretch_within_10pct_share"), 0.95) << what;
    EXPECT_LE(Quality(out, "stretch_max"), 2.0) << what;
    EXPECT_LE(Quality(out, "flipped_triangles"), 4) << what;
  }
}

// One garment onto several bodies (a shop's catalogue): the second job takes the garment's
// prepared relaxation (springs and factored matrix) from the cache and gives the same result.
TEST(FitJobTest, TheSecondFitOfAGarmentReusesItsPreparedRelaxation) {
  TRYON_REQUIRE_DATA(kSmplBody);
  TRYON_REQUIRE_DATA(testing::kTeesDir);
  const TeeOnSmpl on = LoadTeeOnSmpl();
  const auto wider = WiderBody(*on.body);
  RelaxationCache cache(64 << 20);
  auto relax_stat = [](const RecordingObserver& observer, const std::string& key) {
    for (const StageReport& r : observer.reports) {
      if (r.name != "relax") continue;
      for (const auto& [k, v] : r.stats)
        if (k == key) return v;
    }
    ADD_FAILURE() << "no relax stat " << key;
    return -1.0;
  };
  FitJobOutput out[2];
  for (int run = 0; run < 2; ++run) {
    RecordingObserver observer;
    StageRunner runner(observer, NeverCancelled());
    auto fitted = RunFitJob({on.body, on.tee, wider}, {}, runner, {.relaxations = &cache});
    ASSERT_TRUE(fitted.ok()) << fitted.status();
    out[run] = *std::move(fitted);
    EXPECT_EQ(relax_stat(observer, "cache_hit"), run);
  }
  EXPECT_EQ(cache.stats().entries, 1u);
  EXPECT_EQ(out[0].garment.positions, out[1].garment.positions);
  std::printf("prepared relaxation of %d vertices: %.1f MB\n", on.tee->num_vertices(),
              cache.stats().bytes / 1e6);
  EXPECT_GT(cache.stats().bytes, 1u << 20);  // springs, rings, matrix and factor of 11.4k vertices
}

// MakeHuman's female suit, placed on the base body by its .mhclo, fitted by the whole job onto
// bodies made from the base (shared topology): compared with the .mhclo refit on each target.
TEST(FitJobTest, MakeHumanSuitAgainstTheMhcloRefit) {
  constexpr char kSuit[] = "makehuman/clothes/female_casualsuit01/female_casualsuit01.mhclo";
  TRYON_REQUIRE_DATA(kSuit);
  const body::BodyTemplate* mh = testing::SharedMakeHumanTemplate();
  const testing::FullBase* base = testing::SharedFullBase();
  ASSERT_NE(mh, nullptr);
  ASSERT_NE(base, nullptr);
  const auto suit = body::ReadMhcloGarment(testing::DataPath(kSuit));
  ASSERT_TRUE(suit.ok()) << suit.status();
  auto on_base = std::make_shared<mesh::TriMesh>(suit->mesh);
  on_base->name = "female_casualsuit01";
  on_base->positions = *body::RefitMhclo(suit->binding, base->mm);
  const TeeOnSmpl on{std::make_shared<const mesh::TriMesh>(
                         body::TemplateAtSourcePositions(*mh, base->mm, "makehuman_base")),
                     on_base};
  auto morphed = [&](const std::string& file) {
    auto target =
        body::ReadMorphTarget(testing::DataPath("makehuman/targets/" + file), base->mm.rows());
    EXPECT_TRUE(target.ok()) << target.status();
    mesh::Positions out = base->mm;
    EXPECT_TRUE(body::ApplyMorphTarget(*target, 100.0, out).ok());  // dm offsets -> mm
    return out;
  };
  const mesh::Positions* walk = testing::SharedWalkPose();
  ASSERT_NE(walk, nullptr);
  // Bounds, against the .mhclo refit. The refit is another model: it scales the suit's offsets
  // with the body's extents (the suit grows and shrinks with the body), while the fit keeps the
  // suit's size and the relaxation returns it to its rest lengths and, through its shape term,
  // to its rest shape. So the two differ by about the size change: the female macro changes the
  // suit's girth scales by 3-6% (~10-15 mm on a 250 mm torso radius; measured mean 18.5 mm), the
  // male macro widens the shoulders and chest beyond the suit, which the fit then stretches
  // instead of resizing (measured mean 18.6 mm, max 62.6; 82.2% of its edges within 10%, worst
  // 2.2x: a small garment on a large body is tight, as the issue wants it shown), the walk pose
  // where the suit's rest shape meets the bent hips and knees (measured 13.9 mm). The suit left
  // unchanged deviates 48.8, 63.8 and 79.3 mm mean. Means: those measured plus a quarter; max:
  // the largest clearance of the suit over the skin (45 mm, binding_test) plus the size change.
  // The waist target changes only the waist: over the whole suit the unchanged suit deviates
  // less (3.4 mm mean, 31.8 max) than the fit (4.0, 20.9), so there the bound is on the
  // vertices the refit moves by over 5 mm (479): fit 7.5 mm, unchanged 14.6, bound 10 (and the
  // max 26, between 20.9 and 31.8). The same region is bounded on every case (measured 18.5,
  // 18.6, 13.9 mm against 48.8, 63.8, 81.1 unchanged).
  // On the body, by the test's own measure: inside <= 1% (measured 0-0.23%; the suit left
  // unchanged is 24-49% inside every target); the change of each vertex's clearance over the skin
  // at p95 (measured 13.3, 11.1, 9.1, 11.2 mm; unchanged 49.0, 41.2, 16.6, 182.2; moved 1 m
  // away 630-775). Flipped: a skin-tight suit on a walking body creases at the hips and the
  // armpits; measured 0-20 flipped of 4.2k faces by the job's count, bound 1% of the faces.
  struct Case {
    const char* name;
    mesh::Positions full;
    double mean_limit, max_limit, moved_limit, clearance_p95_limit;
  };
  const Case cases[] = {
      {"female", morphed("macrodetails/caucasian-female-young.target"), 23, 60, 25, 25},
      {"male", morphed("macrodetails/caucasian-male-young.target"), 23, 80, 25, 22},
      {"waist+", morphed("measure/measure-waist-circ-incr.target"), 1e9, 26, 10, 12.5},
      {"walk1", *walk, 16, 50, 20, 25},
  };
  for (const Case& c : cases) {
    const Fitted f = Fit(
        on,
        std::make_shared<const mesh::TriMesh>(body::TemplateAtSourcePositions(*mh, c.full, c.name)),
        c.name);
    const FitJobOutput& out = f.out;
    const auto expected = body::RefitMhclo(suit->binding, c.full);
    ASSERT_TRUE(expected.ok());
    const Eigen::VectorXd error = (out.garment.positions - *expected).rowwise().norm();
    const Eigen::VectorXd unchanged = (on_base->positions - *expected).rowwise().norm();
    // Where the body changed: the vertices the refit moves by more than 5 mm.
    double moved_error = 0, moved_unchanged = 0;
    int moved = 0;
    for (int v = 0; v < error.size(); ++v) {
      if (unchanged[v] <= 5.0) continue;
      moved_error += error[v];
      moved_unchanged += unchanged[v];
      ++moved;
    }
    moved_error /= std::max(1, moved);
    moved_unchanged /= std::max(1, moved);
    std::printf(
        "suit -> %s: deviation from the mhclo refit mean %.1f mm, max %.1f mm (the suit left "
        "unchanged: %.1f, %.1f); where the refit moves it by over 5 mm (%d vertices): %.1f mm "
        "(unchanged %.1f)\n",
        c.name, error.mean(), error.maxCoeff(), unchanged.mean(), unchanged.maxCoeff(), moved,
        moved_error, moved_unchanged);
    EXPECT_LT(error.mean(), c.mean_limit) << c.name;
    EXPECT_LT(error.maxCoeff(), c.max_limit) << c.name;
    EXPECT_GT(moved, 400) << c.name;
    EXPECT_LT(moved_error, c.moved_limit) << c.name;
    EXPECT_LE(f.fitted.distance.inside_share, 0.01) << c.name;
    EXPECT_LE(f.fitted.clearance.p95, c.clearance_p95_limit) << c.name;
    EXPECT_LE(Quality(out, "inside_share"), 0.01) << c.name;
    EXPECT_LE(Quality(out, "flipped_triangles"), 0.01 * on_base->num_faces()) << c.name;
  }
}

// A scanned body may have holes and floating pieces. Holes are fitted over, with the open edges
// reported as a warning (inside/outside is approximate at a hole's rim); a body in several pieces
// cannot be segmented and is INVALID_ARGUMENT naming it.
TEST(FitJobTest, BodiesWithAHoleOrSeveralPieces) {
  TRYON_REQUIRE_DATA(kSmplBody);
  TRYON_REQUIRE_DATA(testing::kTeesDir);
  const body::BodyTemplate* mh = testing::SharedMakeHumanTemplate();
  ASSERT_NE(mh, nullptr);
  const TeeOnSmpl on = LoadTeeOnSmpl();
  auto plain = [&](const std::string& name) {
    auto body = std::make_shared<mesh::TriMesh>(mh->mesh);
    body->name = name;
    body->uvs.resize(0, 2);
    body->uv_faces.resize(0, 3);
    body->normals.resize(0, 3);
    body->face_labels.clear();
    return body;
  };
  // A hole in the chest under the tee: the faces within 60 mm of the most forward vertex.
  auto holed = plain("with_a_hole");
  int front = 0;
  holed->positions.col(2).maxCoeff(&front);
  const Eigen::RowVector3d centre = holed->positions.row(front);
  std::vector<int> keep;
  for (int f = 0; f < holed->num_faces(); ++f) {
    Eigen::RowVector3d mid = Eigen::RowVector3d::Zero();
    for (int k = 0; k < 3; ++k) mid += holed->positions.row(holed->faces(f, k)) / 3.0;
    if ((mid - centre).norm() > 60.0) keep.push_back(f);
  }
  ASSERT_LT(keep.size(), static_cast<size_t>(holed->num_faces()));
  mesh::Triangles kept(keep.size(), 3);
  for (size_t i = 0; i < keep.size(); ++i) kept.row(i) = holed->faces.row(keep[i]);
  holed->faces = kept;
  const Fitted f = Fit(on, holed, "a body with a hole");
  const FitJobOutput& out = f.out;
  ExpectOnTheBody(f, kAcrossBounds);
  EXPECT_GT(Quality(out, "target_body_open_edges"), 0);
  EXPECT_EQ(Quality(out, "reference_body_open_edges"), 0);
  // As without the hole (the previous test's bounds): the push-out and the relaxation see the
  // skin around the hole, and the hole (~12 cm) is narrower than the tee's clearance over it.
  EXPECT_LE(Quality(out, "inside_share"), 0.005);
  EXPECT_GE(Quality(out, "stretch_within_10pct_share"), 0.90);
  // A floating piece (a 30 mm ball beside the body, scanner debris).
  auto debris = plain("with_debris");
  const mesh::TriMesh ball = geometry::MakeSubdividedIcosphere(2, 30.0);
  const int n0 = debris->num_vertices(), f0 = debris->num_faces();
  debris->positions.conservativeResize(n0 + ball.num_vertices(), 3);
  debris->positions.bottomRows(ball.num_vertices()) =
      ball.positions.rowwise() + Eigen::RowVector3d(400, 100, 0);
  debris->faces.conservativeResize(f0 + ball.num_faces(), 3);
  debris->faces.bottomRows(ball.num_faces()) = ball.faces.array() + n0;
  RecordingObserver observer;
  StageRunner runner(observer, NeverCancelled());
  const auto bad = RunFitJob({on.body, on.tee, debris}, {}, runner);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("with_debris"), std::string::npos) << bad.status();
  EXPECT_NE(bad.status().message().find("connected"), std::string::npos) << bad.status();
}

TEST(FitJobTest, BadInputsAreInvalidArgumentNamingTheMesh) {
  TRYON_REQUIRE_DATA(kSmplBody);
  const body::BodyTemplate* mh = testing::SharedMakeHumanTemplate();
  ASSERT_NE(mh, nullptr);
  auto body = std::make_shared<const mesh::TriMesh>(mh->mesh);
  RecordingObserver observer;
  StageRunner runner(observer, NeverCancelled());
  // A body in metres.
  auto metres = std::make_shared<mesh::TriMesh>(mh->mesh);
  metres->name = "body_in_metres";
  metres->positions /= 1000.0;
  auto out = RunFitJob({metres, body, body}, {}, runner);
  ASSERT_FALSE(out.ok());
  EXPECT_EQ(out.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(out.status().message().find("body_in_metres"), std::string::npos) << out.status();
  EXPECT_NE(out.status().message().find("metres"), std::string::npos) << out.status();
  // A garment far from its reference body.
  auto far = std::make_shared<mesh::TriMesh>(*testing::SharedTee(testing::kTeeA));
  far->name = "far_tee";
  far->positions *= 10.0;
  far->positions.col(0).array() += 2000.0;
  out = RunFitJob({body, far, body}, {}, runner);
  ASSERT_FALSE(out.ok());
  EXPECT_NE(out.status().message().find("far_tee"), std::string::npos) << out.status();
  EXPECT_NE(out.status().message().find("mm from reference_body"), std::string::npos);
}

}  // namespace
}  // namespace tryon::jobs
