#include "core/body/measurements.h"

#include <cmath>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/body/makehuman_template.h"
#include "core/body/morph_target.h"
#include "core/geometry/primitives.h"
#include "tests/shared_data_fixtures.h"
#include "tests/test_data.h"

namespace tryon::body {
namespace {

using ::testing::HasSubstr;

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
  // The MakeHuman base body as measured by these definitions (mm). It is a slim, androgynous
  // body of 1666 mm; the ranges bracket the values with a few percent to spare and each lies
  // within the ANSUR II adult range of its column (scaled to this stature where it is a length).
  const std::map<std::string, std::pair<double, double>> expected = {
      {"neckcircumference", {295, 335}},           // 314.8
      {"chestcircumference", {750, 820}},          // 785.8 (a flat, male-like chest)
      {"underbustcircumference", {680, 750}},      // 713.7
      {"waistcircumference", {750, 820}},          // 785.2 (at the navel)
      {"buttockcircumference", {910, 1000}},       // 954.6
      {"thighcircumference", {510, 575}},          // 542.1
      {"lowerthighcircumference", {325, 365}},     // 345.5
      {"calfcircumference", {330, 370}},           // 350.3
      {"anklecircumference", {145, 175}},          // 158.6
      {"bicepscircumferenceflexed", {240, 275}},   // 256.6
      {"forearmcircumferenceflexed", {205, 240}},  // 221.6
      {"wristcircumference", {118, 140}},          // 128.0
      {"stature", {1665, 1667}},                   // 1665.9 (16.66 dm as shipped)
      {"crotchheight", {750, 800}},                // 774.8
      {"cervicaleheight", {1390, 1430}},           // 1410.9
      {"tibialheight", {435, 475}},                // 456.7
      {"lateralmalleolusheight", {55, 80}},        // 68.2
      {"biacromialbreadth", {355, 395}},           // 375.9
      {"shoulderelbowlength", {235, 270}},         // 252.1 (MakeHuman's upper arm is short)
      {"radialestylionlength", {225, 260}},        // 241.9
      {"thighlength", {300, 340}},                 // 318.0
      {"calflength", {370, 410}},                  // 388.6
  };
  auto measured = MeasureBody(body_->mesh.positions, *set_);
  ASSERT_TRUE(measured.ok()) << measured.status();
  EXPECT_EQ(measured->size(), expected.size());
  for (const auto& [name, range] : expected) {
    ASSERT_TRUE(measured->count(name)) << name;
    const double value = measured->at(name);
    EXPECT_GE(value, range.first) << name;
    EXPECT_LE(value, range.second) << name;
    const int d = set_->Find(name);
    ASSERT_GE(d, 0) << name;
    EXPECT_DOUBLE_EQ(set_->definitions[d].template_value, value) << name;
    std::cout << "  template " << name << " = " << value << " mm\n";
  }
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
