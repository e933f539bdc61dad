#include "core/body/measurements.h"

#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/body/makehuman_template.h"
#include "core/body/morph_target.h"
#include "core/geometry/primitives.h"
#include "tests/core/body/independent_body_measures.h"
#include "tests/shared_data_fixtures.h"
#include "tests/test_data.h"

namespace tryon::body {
namespace {

using ::testing::HasSubstr;

constexpr double kInfinity = std::numeric_limits<double>::infinity();

// --- Geometry helpers (no data needed).

TEST(MeasurementsGeometryTest, ConvexHullPerimeterOfSquareCircleAndDegenerateSets) {
  // A unit square with an interior point and a repeated corner.
  EXPECT_NEAR(ConvexHullPerimeter({{0, 0}, {1, 0}, {1, 1}, {0, 1}, {0.5, 0.5}, {1, 1}}), 4.0,
              1e-12);
  std::vector<Eigen::Vector2d> circle;
  for (int i = 0; i < 1000; ++i) {
    const double t = 2.0 * M_PI * i / 1000.0;
    circle.emplace_back(50.0 * std::cos(t), 50.0 * std::sin(t));
  }
  std::vector<Eigen::Vector2d> hull;
  EXPECT_NEAR(ConvexHullPerimeter(circle, &hull), 2.0 * M_PI * 50.0, 1e-3);
  EXPECT_EQ(hull.size(), 1000u);
  // A concave outline: the tape bridges the dent.
  EXPECT_NEAR(ConvexHullPerimeter({{0, 0}, {2, 0}, {2, 2}, {1, 0.5}, {0, 2}}), 8.0, 1e-12);
  // Collinear points: the tape goes there and back.
  EXPECT_NEAR(ConvexHullPerimeter({{0, 0}, {1, 0}, {3, 0}}), 6.0, 1e-12);
  EXPECT_EQ(ConvexHullPerimeter({{1, 1}}), 0.0);
  EXPECT_EQ(ConvexHullPerimeter({}), 0.0);
}

TEST(MeasurementsGeometryTest, VertexPointEvaluatesAffineCombinationPlusOffset) {
  mesh::Positions p(3, 3);
  p << 0, 0, 0, 10, 0, 0, 0, 10, 0;
  VertexPoint point;
  point.terms = {{0, 0.5}, {1, 0.25}, {2, 0.25}};
  point.offset = Eigen::Vector3d(0, 0, 1);
  EXPECT_TRUE(point.Evaluate(p).isApprox(Eigen::Vector3d(2.5, 2.5, 1.0)));
}

TEST(MeasurementsGeometryTest, BoundPointReproducesThePointAndFollowsAffineMaps) {
  const mesh::TriMesh sphere = geometry::MakeSubdividedIcosphere(3, 100.0);
  const Eigen::Vector3d inside(20.0, -35.0, 10.0);
  const VertexPoint bound = BindPointToSurface(sphere.positions, sphere.faces, inside);
  ASSERT_FALSE(bound.empty());
  EXPECT_LT((bound.Evaluate(sphere.positions) - inside).norm(), 1e-9);
  double sum = 0.0;
  for (const auto& [vertex, weight] : bound.terms) sum += weight;
  EXPECT_NEAR(sum, 1.0, 1e-9);
  // Any affine map of the surface moves the bound point by the same map (the offset is only
  // rounding).
  EXPECT_LT(bound.offset.norm(), 1e-9);
  Eigen::Matrix3d a;
  a << 1.3, 0.2, 0.0, -0.1, 0.8, 0.3, 0.0, 0.1, 1.1;
  const Eigen::Vector3d t(5.0, -7.0, 11.0);
  mesh::Positions moved = sphere.positions;
  for (int v = 0; v < moved.rows(); ++v) {
    moved.row(v) = (a * sphere.positions.row(v).transpose() + t).transpose();
  }
  EXPECT_LT((bound.Evaluate(moved) - (a * inside + t)).norm(), 1e-6);
}

// --- The MakeHuman template.

class MakeHumanMeasurementsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    body_ = testing::SharedMakeHumanTemplate();
    if (body_ == nullptr) return;
    auto set = DefineMeasurements(*body_);
    ASSERT_TRUE(set.ok()) << set.status();
    set_ = new MeasurementSet(*std::move(set));
  }
  static void TearDownTestSuite() {
    delete set_;
    set_ = nullptr;
  }
  void SetUp() override {
    TRYON_REQUIRE_DATA("makehuman/base.obj");
    ASSERT_NE(set_, nullptr);
  }
  static inline const BodyTemplate* body_ = nullptr;
  static MeasurementSet* set_;
};
MeasurementSet* MakeHumanMeasurementsTest::set_ = nullptr;

TEST_F(MakeHumanMeasurementsTest, TemplateValuesArePlausible) {
  // The MakeHuman base body (a slim, androgynous body of 1666 mm) as measured by these
  // definitions, judged against the survey, not against itself: each measurement with an ANSUR
  // II column lies within the range of the survey's 6,068 adults (both genders), lengths and
  // heights as a share of the subject's stature (the template is one stature). The values
  // themselves are checked against the test's own tape in TheTestsOwnTapeReadsTheSameValues. A
  // wrong landmark (the waist at the chest, the crotch at the knee) or a section cut short (the
  // ankle read as half its loop, 159 mm before this check) leaves these ranges or the tape.
  TRYON_REQUIRE_DATA("ansur2/ANSUR_II_FEMALE_train.csv");
  const AnthropometricSurvey* survey = testing::SharedAnsurSurvey();
  ASSERT_NE(survey, nullptr);
  auto measured = MeasureBody(body_->mesh.positions, *set_);
  ASSERT_TRUE(measured.ok()) << measured.status();
  EXPECT_EQ(measured->size(), set_->definitions.size());
  const double stature = measured->at("stature");
  int judged = 0;
  for (const MeasurementDefinition& d : set_->definitions) {
    ASSERT_TRUE(measured->count(d.name)) << d.name;
    const double value = measured->at(d.name);
    EXPECT_DOUBLE_EQ(d.template_value, value) << d.name;
    if (d.ansur_column.empty() || d.kind == MeasurementKind::kDerived) continue;
    const bool per_stature = d.kind != MeasurementKind::kGirth && d.name != "stature";
    double lo = kInfinity, hi = -kInfinity;
    for (Gender gender : {Gender::kFemale, Gender::kMale}) {
      const SurveyTable& table = survey->table(gender);
      const int column = table.ColumnIndex(d.ansur_column);
      const int height = table.ColumnIndex("stature");
      ASSERT_GE(column, 0) << d.ansur_column;
      for (int row = 0; row < table.num_subjects(); ++row) {
        const double x =
            table.values(row, column) / (per_stature ? table.values(row, height) : 1.0);
        lo = std::min(lo, x);
        hi = std::max(hi, x);
      }
    }
    // The one exception, documented in measurements.h: MakeHuman's upper arm is short, and ANSUR
    // measures this length with the elbow bent to its underside (252 mm here, survey 305-381 at
    // this stature); the adapter stretches the arm when the length is given.
    if (d.name == "shoulderelbowlength") continue;
    const double x = per_stature ? value / stature : value;
    std::cout << "  template " << d.name << " = " << value << " mm; survey range "
              << (per_stature ? lo * stature : lo) << " .. " << (per_stature ? hi * stature : hi)
              << (per_stature ? " (at this stature)" : "") << "\n";
    EXPECT_GE(x, lo) << d.name;
    EXPECT_LE(x, hi) << d.name;
    ++judged;
  }
  EXPECT_GE(judged, 17);
  // The body is symmetric: both sides measure the same.
  auto instances = MeasureInstances(body_->mesh.positions, *set_);
  ASSERT_TRUE(instances.ok());
  for (size_t d = 0; d < set_->definitions.size(); ++d) {
    const std::vector<double>& v = (*instances)[d];
    if (v.size() == 2) {
      EXPECT_NEAR(v[0], v[1], 0.5) << set_->definitions[d].name;
    }
  }
  // Derived lengths are the differences of their heights.
  EXPECT_NEAR(measured->at("thighlength"),
              measured->at("crotchheight") - measured->at("tibialheight"), 1e-9);
  EXPECT_NEAR(measured->at("calflength"),
              measured->at("tibialheight") - measured->at("lateralmalleolusheight"), 1e-9);
}

// Every measurement of the template read again by the test's own tape and ruler at the places
// the definitions name (independent_body_measures.h): the plane cut, patch, hull and averaging
// of MeasureBody must give what a tape laid round the whole body there gives.
TEST_F(MakeHumanMeasurementsTest, TheTestsOwnTapeReadsTheSameValues) {
  auto measured = MeasureBody(body_->mesh.positions, *set_);
  ASSERT_TRUE(measured.ok()) << measured.status();
  for (const MeasurementDefinition& d : set_->definitions) {
    const double tape =
        testing::IndependentMeasure(body_->mesh.positions, body_->mesh.faces, *set_, d.name);
    std::cout << "  " << d.name << ": MeasureBody " << measured->at(d.name) << " mm, tape " << tape
              << " mm\n";
    EXPECT_NEAR(measured->at(d.name), tape, 1.0) << d.name;
  }
}

TEST_F(MakeHumanMeasurementsTest, DefinitionsAreTiedToTheTemplate) {
  for (const MeasurementDefinition& d : set_->definitions) {
    switch (d.kind) {
      case MeasurementKind::kGirth:
        ASSERT_FALSE(d.girths.empty()) << d.name;
        for (const GirthInstance& g : d.girths) {
          EXPECT_GE(g.ring.size(), 20u) << d.name;
          EXPECT_FALSE(g.triangles.empty()) << d.name;
          // The template's ring lies in its plane.
          const Eigen::Vector3d c = g.center.Evaluate(body_->mesh.positions);
          for (const EdgePoint& e : g.ring) {
            EXPECT_NEAR(g.template_normal.dot(e.Evaluate(body_->mesh.positions) - c), 0.0, 1e-6)
                << d.name;
          }
        }
        break;
      case MeasurementKind::kHeight:
      case MeasurementKind::kLength:
        EXPECT_FALSE(d.lengths.empty()) << d.name;
        break;
      case MeasurementKind::kDerived:
        EXPECT_GE(set_->Find(d.minuend), 0) << d.name;
        EXPECT_GE(set_->Find(d.subtrahend), 0) << d.name;
        break;
    }
    if (!d.ansur_column.empty() && d.kind != MeasurementKind::kDerived) {
      EXPECT_EQ(d.ansur_column, d.name);
    }
  }
  // Torso girths are horizontal, as ANSUR II measures them; limbs across their bone.
  for (const char* name : {"chestcircumference", "waistcircumference", "buttockcircumference"}) {
    EXPECT_TRUE(set_->definitions[set_->Find(name)].girths[0].horizontal) << name;
  }
  const GirthInstance& thigh = set_->definitions[set_->Find("thighcircumference")].girths[0];
  EXPECT_FALSE(thigh.horizontal);
  const Skeleton& s = body_->skeleton;
  const Eigen::Vector3d thigh_axis =
      (s.bone(s.FindBone("upperleg02.L")).tail - s.bone(s.FindBone("upperleg01.L")).head)
          .normalized();
  EXPECT_GT(std::abs(thigh.template_normal.dot(thigh_axis)), 1.0 - 1e-9);
  // Landmarks: the crotch on the midline, the sides mirrored.
  const mesh::Positions& p = body_->mesh.positions;
  const int crotch = set_->Landmark("crotch");
  ASSERT_GE(crotch, 0);
  EXPECT_LT(std::abs(p(crotch, 0)), 1.0);
  for (const char* name :
       {"acromion", "tibiale", "lateral_malleolus", "olecranon", "radiale", "stylion"}) {
    const int l = set_->Landmark(std::string(name) + ".L");
    const int r = set_->Landmark(std::string(name) + ".R");
    ASSERT_GE(l, 0) << name;
    ASSERT_GE(r, 0) << name;
    EXPECT_GT(p(l, 0), 0.0) << name;
    EXPECT_NEAR(p(l, 0), -p(r, 0), 0.5) << name;
    EXPECT_NEAR(p(l, 1), p(r, 1), 0.5) << name;
  }
}

TEST_F(MakeHumanMeasurementsTest, InvariantToRigidMotionsAndScalesWithTheBody) {
  auto base = MeasureBody(body_->mesh.positions, *set_);
  ASSERT_TRUE(base.ok());
  // A turn about the vertical axis and a shift keep every measurement (horizontal stays
  // horizontal); a uniform scale scales every one.
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitY()).toRotationMatrix();
  mesh::Positions moved = body_->mesh.positions, scaled = body_->mesh.positions;
  for (int v = 0; v < moved.rows(); ++v) {
    const Eigen::Vector3d q = body_->mesh.positions.row(v).transpose();
    moved.row(v) = (turn * q + Eigen::Vector3d(100, -50, 30)).transpose();
    scaled.row(v) = (1.1 * (q - Eigen::Vector3d(10, 20, 30))).transpose();
  }
  auto after_move = MeasureBody(moved, *set_);
  auto after_scale = MeasureBody(scaled, *set_);
  ASSERT_TRUE(after_move.ok());
  ASSERT_TRUE(after_scale.ok());
  for (const auto& [name, value] : *base) {
    EXPECT_NEAR(after_move->at(name), value, 1e-6 * value) << name;
    EXPECT_NEAR(after_scale->at(name), 1.1 * value, 1e-6 * value) << name;
  }
}

TEST_F(MakeHumanMeasurementsTest, EachCircumferenceTargetChangesItsOwnGirthTheMost) {
  TRYON_REQUIRE_DATA("makehuman/targets/measure/measure-waist-circ-incr.target");
  // MakeHuman's measure targets (base.obj indices, decimetres) -> the girth each one is about.
  const std::vector<std::pair<std::string, std::string>> targets = {
      {"neck", "neckcircumference"},           {"bust", "chestcircumference"},
      {"underbust", "underbustcircumference"}, {"waist", "waistcircumference"},
      {"hips", "buttockcircumference"},        {"thigh", "thighcircumference"},
      {"knee", "lowerthighcircumference"},     {"calf", "calfcircumference"},
      {"ankle", "anklecircumference"},         {"upperarm", "bicepscircumferenceflexed"},
      {"wrist", "wristcircumference"},
  };
  auto base = MeasureBody(body_->mesh.positions, *set_);
  ASSERT_TRUE(base.ok());
  std::vector<int> body_vertex(20000, -1);
  for (size_t v = 0; v < body_->original_vertex_index.size(); ++v) {
    body_vertex.at(body_->original_vertex_index[v]) = static_cast<int>(v);
  }
  for (const auto& [target_name, own] : targets) {
    auto target = ReadMorphTarget(testing::DataPath("makehuman/targets/measure/measure-" +
                                                    target_name + "-circ-incr.target"));
    ASSERT_TRUE(target.ok()) << target.status();
    mesh::Positions morphed = body_->mesh.positions;
    for (const MorphOffset& o : target->offsets) {
      const int v = body_vertex.at(o.vertex);
      if (v >= 0) morphed.row(v) += 100.0 * o.offset.transpose();  // dm -> mm
    }
    auto after = MeasureBody(morphed, *set_);
    ASSERT_TRUE(after.ok()) << after.status();
    std::string largest;
    double largest_change = -1.0, own_change = 0.0;
    for (const MeasurementDefinition& d : set_->definitions) {
      if (d.kind != MeasurementKind::kGirth) continue;
      const double change = std::abs(after->at(d.name) - base->at(d.name));
      if (d.name == own) own_change = change;
      if (change > largest_change) {
        largest_change = change;
        largest = d.name;
      }
    }
    EXPECT_EQ(largest, own) << target_name << " changes " << largest << " by " << largest_change
                            << " mm, its own girth by " << own_change << " mm";
    EXPECT_GT(own_change, 20.0) << target_name;
    std::cout << "  measure-" << target_name << "-circ-incr: " << own << " +" << own_change
              << " mm\n";
  }
}

TEST_F(MakeHumanMeasurementsTest, RejectsBodiesOfAnotherShape) {
  mesh::Positions small(10, 3);
  small.setZero();
  auto wrong = MeasureBody(small, *set_);
  EXPECT_EQ(wrong.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(wrong.status().message(), HasSubstr("13380"));
  mesh::Positions bad = body_->mesh.positions;
  bad(5, 1) = std::nan("");
  EXPECT_EQ(MeasureBody(bad, *set_).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST_F(MakeHumanMeasurementsTest, NeedsTheMakeHumanBones) {
  std::vector<Bone> bones = body_->skeleton.bones();
  std::vector<Joint> joints = body_->skeleton.joints();
  for (Bone& b : bones) {
    if (b.name == "upperleg02.L") b.name = "thigh.L";
  }
  auto skeleton = Skeleton::Create(bones, joints);
  ASSERT_TRUE(skeleton.ok());
  BodyTemplate renamed = *body_;
  renamed.skeleton = *std::move(skeleton);
  auto set = DefineMeasurements(renamed);
  EXPECT_EQ(set.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(set.status().message(), HasSubstr("upperleg02.L"));
}

}  // namespace
}  // namespace tryon::body
