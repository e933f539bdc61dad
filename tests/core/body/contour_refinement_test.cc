#include "core/body/contour_refinement.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <iostream>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/body/anthropometric_survey.h"
#include "core/body/body_adaptation.h"
#include "core/body/morph_target.h"
#include "core/geometry/triangle_index.h"
#include "tests/shared_data_fixtures.h"
#include "tests/test_data.h"

namespace tryon::body {
namespace {

using ::testing::HasSubstr;

// --- Small exact cases: elliptic tubes (semi-axes a along x, b along z), `rings` vertex rows of
// `segments` vertices, 10 mm apart, quads split into triangles.
struct Tube {
  mesh::Positions positions;
  mesh::Triangles faces;
  std::vector<EdgePoint> constraints;
};

void AddTube(Tube& tube, double cx, double a, double b, int rings, int segments, int ring_every) {
  const int first = static_cast<int>(tube.positions.rows());
  tube.positions.conservativeResize(first + rings * segments, 3);
  for (int r = 0; r < rings; ++r) {
    for (int s = 0; s < segments; ++s) {
      const double t = 2.0 * M_PI * s / segments;
      tube.positions.row(first + r * segments + s) << cx + a * std::cos(t), 10.0 * r,
          b * std::sin(t);
    }
  }
  const int first_face = static_cast<int>(tube.faces.rows());
  tube.faces.conservativeResize(first_face + 2 * (rings - 1) * segments, 3);
  int f = first_face;
  for (int r = 0; r + 1 < rings; ++r) {
    for (int s = 0; s < segments; ++s) {
      const int i = first + r * segments + s, j = first + r * segments + (s + 1) % segments;
      tube.faces.row(f++) << i, j, j + segments;
      tube.faces.row(f++) << i, j + segments, i + segments;
    }
  }
  for (int r = 0; r < rings; r += ring_every) {
    for (int s = 0; s < segments; ++s) {
      const int v = first + r * segments + s;
      tube.constraints.push_back({v, v, 0.0});
    }
  }
}

struct TubeRefiner {
  std::shared_ptr<const RingConstrainedLaplacian> system;
  std::unique_ptr<ContourRefiner> refiner;
};

TubeRefiner MakeRefiner(const Tube& tube, const SilhouetteRegion& region,
                        const ContourRefinementOptions& options = {}) {
  TubeRefiner out;
  auto system = RingConstrainedLaplacian::Create(
      tube.positions, tube.faces, tube.constraints,
      Eigen::VectorXd::Constant(tube.positions.rows(), 1e-9), 100.0);
  EXPECT_TRUE(system.ok()) << system.status();
  if (!system.ok()) return out;
  out.system = *system;
  auto refiner = ContourRefiner::Create(out.system, tube.faces, region, options);
  EXPECT_TRUE(refiner.ok()) << refiner.status();
  if (refiner.ok()) out.refiner = std::make_unique<ContourRefiner>(*std::move(refiner));
  return out;
}

SilhouetteRegion AllShown(const Tube& tube) {
  SilhouetteRegion region;
  region.shown.assign(tube.positions.rows(), 1);
  return region;
}

TEST(MeasureSilhouetteTest, EllipseWidthsAtAnyHeight) {
  Tube tube;
  AddTube(tube, 0.0, 150.0, 100.0, 21, 32, 5);
  // Vertices at angles 0, 90, 180 and 270 degrees sit on vertical edges: the extents are exact
  // at every height, on vertex rows and between them.
  auto widths = MeasureSilhouette(tube.positions, tube.faces, AllShown(tube), {5.0, 100.0, 155.0});
  ASSERT_TRUE(widths.ok()) << widths.status();
  for (const SilhouetteWidth& w : *widths) {
    EXPECT_NEAR(w.front_width, 300.0, 1e-9);
    EXPECT_NEAR(w.side_width, 200.0, 1e-9);
    EXPECT_FALSE(w.legs);
  }
  EXPECT_EQ(MeasureSilhouette(tube.positions, tube.faces, AllShown(tube), {500.0}).status().code(),
            absl::StatusCode::kInvalidArgument);
  SilhouetteRegion none;
  none.shown.assign(tube.positions.rows(), 0);
  EXPECT_EQ(MeasureSilhouette(tube.positions, tube.faces, none, {100.0}).status().code(),
            absl::StatusCode::kInvalidArgument);
  SilhouetteRegion wrong;
  wrong.shown.assign(3, 1);
  EXPECT_EQ(MeasureSilhouette(tube.positions, tube.faces, wrong, {100.0}).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(ContourRefinerTest, CurrentWidthsGiveTheBodyBack) {
  Tube tube;
  AddTube(tube, 0.0, 150.0, 100.0, 21, 32, 5);
  TubeRefiner t = MakeRefiner(tube, AllShown(tube));
  ASSERT_NE(t.refiner, nullptr);
  auto result =
      t.refiner->Refine(tube.positions, {{"", 60.0, 300.0, 200.0}, {"", 140.0, 300.0, 200.0}});
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->iterations, 1);
  EXPECT_LT((result->positions - tube.positions).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT(result->max_error_after, 1e-6);
  auto none = t.refiner->Refine(tube.positions, {});
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(none->iterations, 0);
  EXPECT_EQ((none->positions - tube.positions).cwiseAbs().maxCoeff(), 0.0);
}

TEST(ContourRefinerTest, UniformRatiosScaleTheTubeExactly) {
  Tube tube;
  AddTube(tube, 0.0, 150.0, 100.0, 21, 32, 5);
  ContourRefinementOptions options;
  options.fade = 1e6;  // the outer levels' scales hold over the whole tube
  TubeRefiner t = MakeRefiner(tube, AllShown(tube), options);
  ASSERT_NE(t.refiner, nullptr);
  // Front 1.2 x, side 0.9 x at three heights: every section scales the same, so the tube is the
  // anisotropically scaled one, up to the anchors' pull (weight 1e-6 against 1e4 on the rings).
  auto result = t.refiner->Refine(
      tube.positions,
      {{"", 30.0, 360.0, 180.0}, {"", 100.0, 360.0, 180.0}, {"", 170.0, 360.0, 180.0}});
  ASSERT_TRUE(result.ok()) << result.status();
  mesh::Positions expected = tube.positions;
  expected.col(0) *= 1.2;
  expected.col(2) *= 0.9;
  EXPECT_LT((result->positions - expected).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_EQ(result->iterations, 1);
  EXPECT_NEAR(result->max_error_before, 60.0, 1e-9);
  EXPECT_LT(result->max_error_after, 1e-3);
  for (const SilhouetteWidth& w : result->after) {
    EXPECT_NEAR(w.front_width, 360.0, 1e-3);
    EXPECT_NEAR(w.side_width, 180.0, 1e-3);
  }
}

TEST(ContourRefinerTest, OneLevelBetweenRingsIsMetAndFadesAway) {
  Tube tube;
  AddTube(tube, 0.0, 150.0, 100.0, 41, 32, 5);  // 400 mm, rings every 50 mm
  ContourRefinementOptions options;
  options.fade = 0.25;  // 100 mm
  TubeRefiner t = MakeRefiner(tube, AllShown(tube), options);
  ASSERT_NE(t.refiner, nullptr);
  // 175 mm lies halfway between two rings: only the differential coordinates reach it, so the
  // Newton rounds must correct the scales.
  auto result = t.refiner->Refine(tube.positions, {{"", 175.0, 330.0, 190.0}});
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_LE(result->max_error_after, options.tolerance);
  EXPECT_GT(result->iterations, 1);
  std::cout << "  level between rings: " << result->max_error_before << " -> "
            << result->max_error_after << " mm in " << result->iterations << " solves\n";
  // Beyond the fade (below 75 mm, above 275 mm, plus a ring's reach) the tube keeps its shape.
  auto far = MeasureSilhouette(result->positions, tube.faces, AllShown(tube), {20.0, 380.0});
  ASSERT_TRUE(far.ok());
  for (const SilhouetteWidth& w : *far) {
    EXPECT_NEAR(w.front_width, 300.0, 0.5);
    EXPECT_NEAR(w.side_width, 200.0, 0.5);
  }
}

TEST(ContourRefinerTest, LegsScaleAboutTheirOwnCentres) {
  // Two tubes 200 mm apart (centres at x = +-100, radius 60 along x, 70 along z) and a lone
  // crotch vertex above them on the midline: every level is a leg level.
  Tube tube;
  AddTube(tube, 100.0, 60.0, 70.0, 21, 32, 5);
  AddTube(tube, -100.0, 60.0, 70.0, 21, 32, 5);
  const int crotch = static_cast<int>(tube.positions.rows());
  tube.positions.conservativeResize(crotch + 1, 3);
  tube.positions.row(crotch) << 0.0, 200.0, 0.0;
  SilhouetteRegion region = AllShown(tube);
  region.crotch_vertex = crotch;
  ContourRefinementOptions options;
  options.fade = 1e6;
  TubeRefiner t = MakeRefiner(tube, region, options);
  ASSERT_NE(t.refiner, nullptr);
  auto before = MeasureSilhouette(tube.positions, tube.faces, region, {100.0});
  ASSERT_TRUE(before.ok());
  EXPECT_TRUE((*before)[0].legs);
  EXPECT_NEAR((*before)[0].front_width, 320.0, 1e-9);  // outer edge to outer edge
  EXPECT_NEAR((*before)[0].side_width, 140.0, 1e-9);
  // Thighs 1.25 x as wide (120 -> 150 mm each): the pair's width grows by 2 x 15 mm, the gap
  // between the legs narrows, their centres stay.
  auto result =
      t.refiner->Refine(tube.positions, {{"", 50.0, 350.0, 140.0}, {"", 150.0, 350.0, 140.0}});
  ASSERT_TRUE(result.ok()) << result.status();
  mesh::Positions expected = tube.positions;
  for (int v = 0; v < crotch; ++v) {
    const double center = expected(v, 0) > 0.0 ? 100.0 : -100.0;
    expected(v, 0) = center + 1.25 * (expected(v, 0) - center);
  }
  EXPECT_LT((result->positions.topRows(crotch) - expected.topRows(crotch)).cwiseAbs().maxCoeff(),
            1e-3);
  EXPECT_LT(result->max_error_after, 1e-3);
}

TEST(ContourRefinerTest, RejectsBadLevels) {
  Tube tube;
  AddTube(tube, 0.0, 150.0, 100.0, 21, 32, 5);
  TubeRefiner t = MakeRefiner(tube, AllShown(tube));
  ASSERT_NE(t.refiner, nullptr);
  auto check = [&](std::vector<SilhouetteLevel> levels, const std::string& expected) {
    auto result = t.refiner->Refine(tube.positions, std::move(levels));
    EXPECT_EQ(result.status().code(), absl::StatusCode::kInvalidArgument) << expected;
    EXPECT_THAT(result.status().message(), HasSubstr(expected));
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  check({{"", 100.0, -300.0, 200.0}}, "positive");
  check({{"waist", 100.0, 300.0, nan}}, "'waist'");
  check({{"", 250.0, 300.0, 200.0}}, "height must lie on the body");
  check({{"", nan, 300.0, 200.0}}, "height");
  check({{"", 100.0, 300.0, 200.0}, {"", 101.0, 300.0, 200.0}}, "closer than");
  check({{"", 100.0, 30.0, 200.0}}, "front width 30 mm");  // centimetres
  check({{"", 100.0, 300.0, 2000.0}}, "side width");
  mesh::Positions wrong(4, 3);
  wrong.setZero();
  EXPECT_EQ(t.refiner->Refine(wrong, {}).status().code(), absl::StatusCode::kInvalidArgument);
  util::CancelToken cancelled;
  cancelled.Cancel();
  EXPECT_EQ(
      t.refiner->Refine(tube.positions, {{"", 100.0, 310.0, 200.0}}, cancelled).status().code(),
      absl::StatusCode::kCancelled);
}

// --- Real data: the MakeHuman base template adapted to the measurements of a different
// MakeHuman body, then refined to that body's silhouette.

// base.obj + sum of weight x target (decimetres -> mm), skeleton carried.
absl::StatusOr<BodyTemplate> Morphed(const BodyTemplate& base,
                                     const std::vector<std::pair<std::string, double>>& targets) {
  std::vector<int> body_vertex(20000, -1);
  for (size_t v = 0; v < base.original_vertex_index.size(); ++v) {
    body_vertex.at(base.original_vertex_index[v]) = static_cast<int>(v);
  }
  mesh::Positions p = base.mesh.positions;
  for (const auto& [file, weight] : targets) {
    auto target = ReadMorphTarget(testing::DataPath("makehuman/targets/" + file));
    if (!target.ok()) return target.status();
    for (const MorphOffset& o : target->offsets) {
      const int v = o.vertex < static_cast<int>(body_vertex.size()) ? body_vertex[o.vertex] : -1;
      if (v >= 0) p.row(v) += 100.0 * weight * o.offset.transpose();
    }
  }
  return DeformTemplate(base, p);
}

class ContourRefinementBodyTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const BodyTemplate* base = testing::SharedMakeHumanTemplate();
    if (base == nullptr) return;
    auto adapter = BodyAdapter::Prepare(*base);
    ASSERT_TRUE(adapter.ok()) << adapter.status();
    adapter_ = new std::shared_ptr<const BodyAdapter>(*std::move(adapter));
    // The other body: MakeHuman's young woman with a slimmer waist and fuller hips and bust.
    auto other = Morphed(*base, {{"macrodetails/caucasian-female-young.target", 1.0},
                                 {"measure/measure-waist-circ-decr.target", 0.7},
                                 {"measure/measure-hips-circ-incr.target", 0.6},
                                 {"measure/measure-bust-circ-incr.target", 0.5}});
    ASSERT_TRUE(other.ok()) << other.status();
    other_ = new BodyTemplate(*std::move(other));
  }
  static void TearDownTestSuite() {
    delete adapter_;
    delete other_;
    adapter_ = nullptr;
    other_ = nullptr;
  }
  void SetUp() override {
    TRYON_REQUIRE_DATA("makehuman/base.obj");
    TRYON_REQUIRE_DATA("makehuman/targets/macrodetails/caucasian-female-young.target");
    TRYON_REQUIRE_DATA("makehuman/targets/measure/measure-waist-circ-decr.target");
    ASSERT_NE(adapter_, nullptr);
    ASSERT_NE(other_, nullptr);
  }
  const BodyAdapter& adapter() const { return **adapter_; }

  static inline std::shared_ptr<const BodyAdapter>* adapter_ = nullptr;
  static inline BodyTemplate* other_ = nullptr;
};

// Mean distance from the vertices of `body` that a silhouette shows (not the arms), between two
// heights above its floor, to the surface of `other`, translated so both stand on the same floor
// with the same (x, z) centroid of those vertices.
double MeanDistanceInBand(const mesh::Positions& body, const BodyTemplate& other,
                          const std::vector<BodyPart>& parts, double lo, double hi) {
  const double floor = body.col(1).minCoeff();
  const double other_floor = other.mesh.positions.col(1).minCoeff();
  std::vector<int> band;
  Eigen::RowVector3d c = Eigen::RowVector3d::Zero(), co = Eigen::RowVector3d::Zero();
  for (int v = 0; v < body.rows(); ++v) {
    const double y = body(v, 1) - floor;
    if (parts[v] == BodyPart::kLeftArm || parts[v] == BodyPart::kRightArm || y < lo || y > hi) {
      continue;
    }
    band.push_back(v);
    c += body.row(v);
    co += other.mesh.positions.row(v);
  }
  Eigen::RowVector3d shift = (co - c) / static_cast<double>(band.size());
  shift.y() = other_floor - floor;
  const geometry::TriangleIndex index(other.mesh.positions, other.mesh.faces);
  double sum = 0.0;
  for (int v : band) {
    sum += std::sqrt(index.Closest((body.row(v) + shift).transpose()).squared_distance);
  }
  return sum / static_cast<double>(band.size());
}

TEST_F(ContourRefinementBodyTest, RefinesAnAdaptedBodyToAnotherBodysSilhouette) {
  const MeasurementSet& ms = adapter().measurements();
  // The other body's measurements, as a tape would take them, are the adaptation's targets.
  auto measured = MeasureBody(other_->mesh.positions, ms);
  ASSERT_TRUE(measured.ok()) << measured.status();
  MeasurementMap targets;
  for (const std::string& name : adapter().AcceptedNames()) targets[name] = measured->at(name);
  auto adapted = adapter().Adapt(targets);
  ASSERT_TRUE(adapted.ok()) << adapted.status();
  // Its silhouette, as a camera would see it: the named levels found on that body plus two
  // levels between them, sent as heights.
  std::vector<SilhouetteLevel> on_other;
  for (const std::string& name : BodyAdapter::SilhouetteLevelNames()) on_other.push_back({name});
  auto named = adapter().MeasureSilhouette(other_->mesh.positions, on_other);
  ASSERT_TRUE(named.ok()) << named.status();
  std::vector<double> heights;
  for (const SilhouetteWidth& w : *named) heights.push_back(w.height);
  std::sort(heights.begin(), heights.end());
  heights.push_back(0.5 * (heights[1] + heights[2]));  // between the hip and the waist
  heights.push_back(0.5 * (heights[0] + heights[1]));  // between the thigh and the hip
  std::vector<SilhouetteLevel> silhouette;
  for (double h : heights) silhouette.push_back({"", h});
  auto camera = adapter().MeasureSilhouette(other_->mesh.positions, silhouette);
  ASSERT_TRUE(camera.ok()) << camera.status();
  for (size_t i = 0; i < silhouette.size(); ++i) {
    silhouette[i].front_width = (*camera)[i].front_width;
    silhouette[i].side_width = (*camera)[i].side_width;
  }

  auto refined = adapter().RefineContours(*adapted, silhouette);
  ASSERT_TRUE(refined.ok()) << refined.status();
  const ContourRefinement& c = refined->contour;
  std::cout << "  silhouette width error (7 levels, front and side): max " << c.max_error_before
            << " -> " << c.max_error_after << " mm, rms " << c.rms_error_before << " -> "
            << c.rms_error_after << " mm in " << c.iterations << " solves\n";
  for (size_t i = 0; i < c.target.size(); ++i) {
    std::cout << "    " << c.target[i].height << " mm" << (c.target[i].legs ? " (legs)" : "")
              << ": front " << c.before[i].front_width << " -> " << c.after[i].front_width
              << " (want " << c.target[i].front_width << "), side " << c.before[i].side_width
              << " -> " << c.after[i].side_width << " (want " << c.target[i].side_width << ")\n";
  }
  // The bodies differ by centimetres in silhouette although their girths agree (the adaptation
  // keeps the template's section shapes)...
  EXPECT_GT(c.max_error_before, 5.0);
  // ... and the refinement meets the widths: its tolerance is 0.5 mm; 1 mm leaves room for the
  // levels between rings, reached through the differential coordinates only (a depth camera's
  // silhouette is good to ~5 mm at 2 m, so 1 mm is far below what the input can tell).
  EXPECT_LE(c.max_error_after, 1.0);

  // Closer to the other body's surface where the levels reach: the mean distance from the
  // vertices shown between the lowest and the highest level to the other body's surface, each
  // body standing on the same floor and centred on the same (x, z). (A surface distance, not a
  // vertex-to-vertex one: the two bodies distribute their vertices differently in height, e.g.
  // the female target moves the hips, so corresponding vertices differ by 6-10 mm vertically
  // even where the shapes agree.)
  const double before_distance =
      MeanDistanceInBand(adapted->positions, *other_, ms.parts, heights[0], heights[4]);
  const double after_distance =
      MeanDistanceInBand(refined->body.positions, *other_, ms.parts, heights[0], heights[4]);
  std::cout << "  mean distance to the other body's surface (thigh to chest level): "
            << before_distance << " -> " << after_distance << " mm\n";
  // The widths fix only the sections' extremes (the rest of the difference is the profile between
  // them: bust, belly, buttocks); measured 8.7 -> 7.5 mm, so at least a tenth closer is asked.
  EXPECT_LT(after_distance, 0.9 * before_distance);

  // Girths. Outside the levels' reach (neck, arms, knees, calves, ankles) they stay. Within it
  // the section keeps the width and depth asked for and its girth follows its shape: the base
  // template's sections are rounder than the woman's (at the waist, 272 x 143 mm on both after
  // the refinement, the woman's section is the boxier one, so its convex hull is longer), which
  // two widths cannot tell. The paper's refinement has no girth control either. Measured: 31.8 mm
  // at the waist (4.7%; 24 mm when the waist was taken at its ring rather than at the omphalion
  // height asked, the other body's navel); 34 mm (5% of the waist, what a tape measure on a soft
  // waist varies by) is the bound.
  double drift = 0.0, outside = 0.0;
  std::string worst;
  for (const MeasurementDefinition& d : ms.definitions) {
    if (d.kind != MeasurementKind::kGirth) continue;
    const double change =
        std::abs(refined->body.measured.at(d.name) - adapted->measured.at(d.name));
    std::cout << "    " << d.name << " " << adapted->measured.at(d.name) << " -> "
              << refined->body.measured.at(d.name) << " (other body " << measured->at(d.name)
              << ")\n";
    const bool torso = d.name == "chestcircumference" || d.name == "underbustcircumference" ||
                       d.name == "waistcircumference" || d.name == "buttockcircumference" ||
                       d.name == "thighcircumference";
    if (!torso) outside = std::max(outside, change);
    if (change > drift) {
      drift = change;
      worst = d.name;
    }
  }
  std::cout << "  largest girth change: " << drift << " mm (" << worst
            << "); outside the levels' reach " << outside << " mm\n";
  EXPECT_LE(drift, 34.0);
  EXPECT_LE(outside, 1.0);
  // A clean surface: no triangle turned over against the adapted body's (the crotch, where the
  // legs' centres blend into the torso's, and the armpits, where the scale fades, included).
  int flipped = 0;
  const mesh::Triangles& faces = ms.faces;
  for (int f = 0; f < faces.rows(); ++f) {
    auto normal = [&](const mesh::Positions& q) {
      const Eigen::Vector3d a = q.row(faces(f, 0)), b = q.row(faces(f, 1)), c = q.row(faces(f, 2));
      return Eigen::Vector3d((b - a).cross(c - a));
    };
    if (normal(adapted->positions).dot(normal(refined->body.positions)) <= 0.0) ++flipped;
  }
  EXPECT_EQ(flipped, 0);
  // The thigh level (below the crotch) is measured and scaled as the pair of legs.
  EXPECT_TRUE(c.target.front().legs);
  EXPECT_FALSE(c.target.back().legs);
  // Heights do not move: the refinement scales across, never along, the body's height.
  EXPECT_NEAR(refined->body.measured.at("stature"), adapted->measured.at("stature"), 0.5);
  EXPECT_NEAR(refined->body.measured.at("crotchheight"), adapted->measured.at("crotchheight"), 1.0);
}

TEST_F(ContourRefinementBodyTest, RefinesSurveySubjectsToTheirBreadthsAndDepths) {
  // ANSUR II measures the silhouette's widths with calipers, arms hanging: chest breadth and
  // depth at the bust point, waist breadth and depth at the omphalion, hip breadth (the widest,
  // standing) and buttock depth (at the largest protrusion). They go to the named levels chest,
  // waist and hip (the hip breadth's own level is a little lower, at the trochanters: a
  // definition difference the refinement cannot see). Calipers press soft tissue and the
  // chest breadth is taken across the nipples, so these are narrower than a camera's silhouette
  // (subject 0: chest 274 mm against 313 mm on her adapted body): a robustness test, every level
  // of every subject met without a fold, not a claim that the result is her shape.
  TRYON_REQUIRE_DATA("ansur2/ANSUR_II_FEMALE_train.csv");
  auto table = ReadAnsurCsv(testing::DataPath("ansur2/ANSUR_II_FEMALE_train.csv"), Gender::kFemale);
  ASSERT_TRUE(table.ok()) << table.status();
  const std::vector<std::array<const char*, 3>> levels = {{"chest", "chestbreadth", "chestdepth"},
                                                          {"waist", "waistbreadth", "waistdepth"},
                                                          {"hip", "hipbreadth", "buttockdepth"}};
  double sum_before = 0.0, worst_after = 0.0;
  int count = 0, max_solves = 0;
  for (int row = 0; row < 10; ++row) {
    MeasurementMap targets;
    for (const std::string& name : adapter().AcceptedNames()) {
      const int column = table->ColumnIndex(name);
      if (column >= 0) targets[name] = table->values(row, column);
    }
    auto adapted = adapter().Adapt(targets);
    ASSERT_TRUE(adapted.ok()) << "subject " << row << ": " << adapted.status();
    std::vector<SilhouetteLevel> silhouette;
    for (const auto& [name, breadth, depth] : levels) {
      silhouette.push_back({name, 0.0, table->values(row, table->ColumnIndex(breadth)),
                            table->values(row, table->ColumnIndex(depth))});
    }
    auto refined = adapter().RefineContours(*adapted, silhouette);
    ASSERT_TRUE(refined.ok()) << "subject " << row << ": " << refined.status();
    sum_before += refined->contour.max_error_before;
    if (row == 0) {
      for (size_t i = 0; i < refined->contour.target.size(); ++i) {
        const ContourRefinement& c = refined->contour;
        std::cout << "    subject " << row << " at " << c.target[i].height << " mm: front "
                  << c.before[i].front_width << " -> " << c.after[i].front_width << " (ANSUR "
                  << c.target[i].front_width << "), side " << c.before[i].side_width << " -> "
                  << c.after[i].side_width << " (ANSUR " << c.target[i].side_width << ")\n";
      }
    }
    worst_after = std::max(worst_after, refined->contour.max_error_after);
    max_solves = std::max(max_solves, refined->contour.iterations);
    ++count;
    int flipped = 0;
    const mesh::Triangles& faces = adapter().measurements().faces;
    for (int f = 0; f < faces.rows(); ++f) {
      auto normal = [&](const mesh::Positions& q) {
        const Eigen::Vector3d a = q.row(faces(f, 0)), b = q.row(faces(f, 1)),
                              c = q.row(faces(f, 2));
        return Eigen::Vector3d((b - a).cross(c - a));
      };
      if (normal(adapted->positions).dot(normal(refined->body.positions)) <= 0.0) ++flipped;
    }
    EXPECT_EQ(flipped, 0) << "subject " << row;
  }
  std::cout << "  10 ANSUR II women: worst width error " << sum_before / count
            << " mm on average before, at most " << worst_after << " mm after (at most "
            << max_solves << " solves)\n";
  // Three levels, each at a girth ring: the loop's 0.5 mm tolerance is reached.
  EXPECT_LE(worst_after, 0.5);
}

TEST_F(ContourRefinementBodyTest, RejectsLevelsOutsideTheTorsoAndUnknownNames) {
  auto adapted = adapter().Adapt({});
  ASSERT_TRUE(adapted.ok());
  auto check = [&](std::vector<SilhouetteLevel> levels, const std::string& expected) {
    auto result = adapter().RefineContours(*adapted, levels);
    EXPECT_EQ(result.status().code(), absl::StatusCode::kInvalidArgument) << expected;
    EXPECT_THAT(result.status().message(), HasSubstr(expected));
  };
  check({{"belly", 0.0, 300.0, 200.0}}, "unknown silhouette level 'belly'");
  check({{"", 200.0, 300.0, 200.0}}, "outside the refinable range");   // the calves
  check({{"", 1600.0, 150.0, 150.0}}, "outside the refinable range");  // the head
  // Arms in the silhouette (twice the torso's width) are refused.
  check({{"waist", 0.0, 700.0, 200.0}}, "front width");
  auto none = adapter().RefineContours(*adapted, {});
  ASSERT_TRUE(none.ok());
  EXPECT_EQ((none->body.positions - adapted->positions).cwiseAbs().maxCoeff(), 0.0);
}

}  // namespace
}  // namespace tryon::body
