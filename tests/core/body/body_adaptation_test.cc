#include "core/body/body_adaptation.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/body/anthropometric_survey.h"
#include "core/body/makehuman_template.h"
#include "core/body/measurement_predictor.h"
#include "core/body/morph_target.h"
#include "core/body/prediction_eval.h"
#include "tests/core/body/independent_body_measures.h"
#include "tests/independent_measures.h"
#include "tests/shared_data_fixtures.h"
#include "tests/test_data.h"

namespace tryon::body {
namespace {

using ::testing::HasSubstr;

// Mean of 4 sqrt(3) area / (sum of squared edge lengths) over the triangles: 1 for equilateral.
double MeanTriangleQuality(const mesh::Positions& p, const mesh::Triangles& faces) {
  double sum = 0.0;
  for (int f = 0; f < faces.rows(); ++f) {
    const Eigen::Vector3d a = p.row(faces(f, 0)), b = p.row(faces(f, 1)), c = p.row(faces(f, 2));
    const double area = 0.5 * (b - a).cross(c - a).norm();
    const double edges = (b - a).squaredNorm() + (c - b).squaredNorm() + (a - c).squaredNorm();
    sum += edges > 0.0 ? 4.0 * std::sqrt(3.0) * area / edges : 0.0;
  }
  return sum / static_cast<double>(faces.rows());
}

// Triangles whose normal turned by more than 90 degrees from the template's.
int FlippedTriangles(const mesh::Positions& reference, const mesh::Positions& p,
                     const mesh::Triangles& faces) {
  int flipped = 0;
  for (int f = 0; f < faces.rows(); ++f) {
    auto normal = [&](const mesh::Positions& q) {
      const Eigen::Vector3d a = q.row(faces(f, 0)), b = q.row(faces(f, 1)), c = q.row(faces(f, 2));
      return Eigen::Vector3d((b - a).cross(c - a));
    };
    if (normal(reference).dot(normal(p)) <= 0.0) ++flipped;
  }
  return flipped;
}

// The MakeHuman base body morphed by its young-female target (base.obj indices, decimetres), with
// the skeleton carried along.
absl::StatusOr<BodyTemplate> FemaleTemplate(const BodyTemplate& base) {
  auto target = ReadMorphTarget(
      testing::DataPath("makehuman/targets/macrodetails/caucasian-female-young.target"));
  if (!target.ok()) return target.status();
  std::vector<int> body_vertex(20000, -1);
  for (size_t v = 0; v < base.original_vertex_index.size(); ++v) {
    body_vertex.at(base.original_vertex_index[v]) = static_cast<int>(v);
  }
  mesh::Positions p = base.mesh.positions;
  for (const MorphOffset& o : target->offsets) {
    const int v = o.vertex < static_cast<int>(body_vertex.size()) ? body_vertex[o.vertex] : -1;
    if (v >= 0) p.row(v) += 100.0 * o.offset.transpose();
  }
  return DeformTemplate(base, p);
}

// Whether the adapter warned that it could not meet `name` (an asked landmark height out of the
// body's reach, see AdaptedBody::warnings).
bool WarnedOf(const AdaptedBody& body, const std::string& name) {
  return std::any_of(body.warnings.begin(), body.warnings.end(),
                     [&](const std::string& w) { return w.rfind(name + " ", 0) == 0; });
}

class BodyAdaptationTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!testing::DataExists("makehuman/base.obj") ||
        !testing::DataExists("makehuman/targets/macrodetails/caucasian-female-young.target")) {
      return;
    }
    auto base = LoadMakeHumanTemplate(testing::DataPath("makehuman"));
    ASSERT_TRUE(base.ok()) << base.status();
    base_ = new BodyTemplate(*std::move(base));
    auto female = FemaleTemplate(*base_);
    ASSERT_TRUE(female.ok()) << female.status();
    female_ = new BodyTemplate(*std::move(female));
    auto adapter = BodyAdapter::Prepare(*female_);
    ASSERT_TRUE(adapter.ok()) << adapter.status();
    adapter_ = new std::shared_ptr<const BodyAdapter>(*std::move(adapter));
  }
  static void TearDownTestSuite() {
    delete adapter_;
    delete female_;
    delete base_;
    adapter_ = nullptr;
    female_ = nullptr;
    base_ = nullptr;
  }
  void SetUp() override {
    TRYON_REQUIRE_DATA("makehuman/base.obj");
    TRYON_REQUIRE_DATA("makehuman/targets/macrodetails/caucasian-female-young.target");
    ASSERT_NE(adapter_, nullptr);
  }
  const BodyAdapter& adapter() const { return **adapter_; }
  const MeasurementDefinition& Definition(const std::string& name) const {
    return adapter().measurements().definitions[adapter().measurements().Find(name)];
  }

  static BodyTemplate* base_;
  static BodyTemplate* female_;
  static std::shared_ptr<const BodyAdapter>* adapter_;
};
BodyTemplate* BodyAdaptationTest::base_ = nullptr;
BodyTemplate* BodyAdaptationTest::female_ = nullptr;
std::shared_ptr<const BodyAdapter>* BodyAdaptationTest::adapter_ = nullptr;

TEST_F(BodyAdaptationTest, BindingReproducesAndCarriesTheSkeleton) {
  auto binding = SkeletonBinding::Create(*base_);
  ASSERT_TRUE(binding.ok()) << binding.status();
  EXPECT_EQ(binding->num_bound_joints(), 236);  // MakeHuman's joints on helper cubes
  auto same = binding->Apply(base_->mesh.positions);
  ASSERT_TRUE(same.ok()) << same.status();
  ASSERT_EQ(same->num_joints(), base_->skeleton.num_joints());
  for (int j = 0; j < same->num_joints(); ++j) {
    EXPECT_LT((same->joint(j).position - base_->skeleton.joint(j).position).norm(), 1e-9)
        << same->joint(j).name;
  }
  // A similarity map of the body moves every bound (fixed) joint by the same map.
  mesh::Positions moved = base_->mesh.positions;
  const Eigen::Vector3d shift(40.0, -25.0, 10.0);
  for (int v = 0; v < moved.rows(); ++v) moved.row(v) = 1.2 * moved.row(v) + shift.transpose();
  auto carried = binding->Apply(moved);
  ASSERT_TRUE(carried.ok());
  for (int j = 0; j < carried->num_joints(); ++j) {
    if (!base_->skeleton.joint(j).fixed()) continue;
    const Eigen::Vector3d expected = 1.2 * base_->skeleton.joint(j).position + shift;
    EXPECT_LT((carried->joint(j).position - expected).norm(), 1e-6) << carried->joint(j).name;
  }
  // The result is consistent: recomputing the joints from the body changes nothing.
  Skeleton again = *carried;
  ASSERT_TRUE(again.UpdateJoints(moved).ok());
  for (int b = 0; b < again.num_bones(); ++b) {
    EXPECT_LT((again.bone(b).head - carried->bone(b).head).norm(), 1e-9);
  }
  EXPECT_EQ(binding->Apply(mesh::Positions(5, 3)).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST_F(BodyAdaptationTest, FemaleMorphCarriesTheFixedJoints) {
  // Without the binding the knee (a fixed joint) would stay where the base body has it; carried,
  // it sits inside the female body's knee, near the centre of the knee's cross-section.
  const MeasurementDefinition& knee = Definition("lowerthighcircumference");
  const Skeleton& s = female_->skeleton;
  const Eigen::Vector3d joint = s.bone(s.FindBone("upperleg02.L")).tail;
  const GirthInstance& ring = knee.girths[0].side == "left" ? knee.girths[0] : knee.girths[1];
  const Eigen::Vector3d center = ring.center.Evaluate(female_->mesh.positions);
  EXPECT_LT((joint - center).norm(), 0.6 * knee.template_value / (2.0 * M_PI));
  EXPECT_GT((joint - base_->skeleton.bone(s.FindBone("upperleg02.L")).tail).norm(), 5.0);
}

TEST_F(BodyAdaptationTest, NoTargetsGiveTheTemplate) {
  auto result = adapter().Adapt({});
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_LT((result->positions - female_->mesh.positions).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_EQ(result->measured.size(), adapter().measurements().definitions.size());
  EXPECT_EQ(result->abduction[0], 0.0);
}

TEST_F(BodyAdaptationTest, AdaptsTwentySurveySubjects) {
  TRYON_REQUIRE_DATA("ansur2/ANSUR_II_FEMALE_train.csv");
  auto table = ReadAnsurCsv(testing::DataPath("ansur2/ANSUR_II_FEMALE_train.csv"), Gender::kFemale);
  ASSERT_TRUE(table.ok()) << table.status();
  ASSERT_GE(table->num_subjects(), 20);
  const std::vector<std::string> names = adapter().AcceptedNames();
  ASSERT_EQ(names.size(), 23u);
  const mesh::Triangles& faces = female_->mesh.faces;
  const double template_quality = MeanTriangleQuality(female_->mesh.positions, faces);
  double worst_girth = 0.0, worst_length = 0.0, sum_girth = 0.0, sum_length = 0.0;
  double worst_quality_change = 0.0, max_abduction = 0.0, sum_template_error = 0.0;
  int girths = 0, lengths = 0, max_iterations = 0;
  for (int row = 0; row < 20; ++row) {
    MeasurementMap targets;
    for (const std::string& name : names) {
      const int column = table->ColumnIndex(name);
      if (column >= 0) targets[name] = table->values(row, column);
    }
    ASSERT_EQ(targets.size(), 22u);  // every accepted name but tryon's own underbust girth
    auto result = adapter().Adapt(targets);
    ASSERT_TRUE(result.ok()) << "subject " << row << ": " << result.status();
    for (const auto& [name, value] : targets) {
      // The test's own tape at the place the definition names, or at the asked height
      // (independent_body_measures.h); the adapter's own figure must agree with it.
      const double tape = testing::IndependentMeasure(result->positions, faces,
                                                      adapter().measurements(), name, &targets);
      EXPECT_NEAR(result->measured.at(name), tape, 1.0) << "subject " << row << " " << name;
      const double error = std::abs(tape - value);
      const double template_error =
          std::abs(testing::IndependentMeasure(female_->mesh.positions, faces,
                                               adapter().measurements(), name, &targets) -
                   value);
      sum_template_error += template_error;
      if (Definition(name).kind == MeasurementKind::kGirth) {
        EXPECT_LE(error, 5.0) << "subject " << row << " " << name;
        worst_girth = std::max(worst_girth, error);
        sum_girth += error;
        ++girths;
      } else {
        EXPECT_LE(error, 3.0) << "subject " << row << " " << name;
        worst_length = std::max(worst_length, error);
        sum_length += error;
        ++lengths;
      }
    }
    EXPECT_EQ(FlippedTriangles(female_->mesh.positions, result->positions, faces), 0)
        << "subject " << row;
    const double quality = MeanTriangleQuality(result->positions, faces);
    EXPECT_NEAR(quality, template_quality, 0.3 * template_quality) << "subject " << row;
    worst_quality_change =
        std::max(worst_quality_change, std::abs(quality - template_quality) / template_quality);
    max_iterations = std::max(max_iterations, result->iterations);
    max_abduction = std::max({max_abduction, result->abduction[0], result->abduction[1]});
    // The skeleton is the one of the adapted body.
    Skeleton check = result->skeleton;
    ASSERT_TRUE(check.UpdateJoints(result->positions).ok());
    EXPECT_LT((check.bone(0).head - result->skeleton.bone(0).head).norm(), 1e-9);
  }
  // What the loop reaches (its tolerances are 0.5 mm for girths and 0.3 mm for lengths), read by
  // the test's own tape: measured worst 0.10 mm (girths) and 0.22 mm (lengths), well inside the
  // issue's 5 mm / 3 mm; bounds 1 mm. The template itself (an adapter that does nothing) is off
  // by 58.6 mm on average over the same targets, bound >= 10 mm so the comparison means
  // something. (The tape found the calf and ankle read short by 1% and up to 23% before
  // MeasureGirth measured the whole loop round the ring's centre.)
  EXPECT_LE(worst_girth, 1.0);
  EXPECT_LE(worst_length, 1.0);
  std::cout << "  the template itself: mean error " << sum_template_error / (girths + lengths)
            << " mm over the same targets\n";
  EXPECT_GE(sum_template_error / (girths + lengths), 10.0);
  EXPECT_LE(worst_quality_change, 0.05);
  std::cout << "  20 subjects: girth error mean " << sum_girth / girths << " max " << worst_girth
            << " mm; length error mean " << sum_length / lengths << " max " << worst_length
            << " mm; triangle quality within " << 100.0 * worst_quality_change
            << "% of the template's " << template_quality << "; at most " << max_iterations
            << " correction rounds; limbs turned out by at most " << max_abduction << " rad\n";
  // With the hip girth taken at each woman's own buttock height, often only a few centimetres
  // above her crotch, heavy hips press on the thighs and the legs are turned out further: up to
  // 0.30 rad (0.12 before the hip was taken there); the limit is 0.36.
  EXPECT_LE(max_abduction, 0.30 + 1e-9);
}

TEST_F(BodyAdaptationTest, AdaptsTheBaseTemplateToMaleSubjects) {
  TRYON_REQUIRE_DATA("ansur2/ANSUR_II_MALE_train.csv");
  auto table = ReadAnsurCsv(testing::DataPath("ansur2/ANSUR_II_MALE_train.csv"), Gender::kMale);
  ASSERT_TRUE(table.ok()) << table.status();
  auto base_adapter = BodyAdapter::Prepare(*base_);
  ASSERT_TRUE(base_adapter.ok()) << base_adapter.status();
  for (int row = 0; row < 3; ++row) {
    MeasurementMap targets;
    for (const std::string& name : (*base_adapter)->AcceptedNames()) {
      const int column = table->ColumnIndex(name);
      if (column >= 0) targets[name] = table->values(row, column);
    }
    auto result = (*base_adapter)->Adapt(targets);
    ASSERT_TRUE(result.ok()) << result.status();
    for (const auto& [name, value] : targets) {
      // By the test's own tape (the 5 mm for girths, 3 mm for lengths); the template
      // is off by 20-200 mm on these subjects.
      const double tape = testing::IndependentMeasure(
          result->positions, base_->mesh.faces, (*base_adapter)->measurements(), name, &targets);
      const double limit = Definition(name).kind == MeasurementKind::kGirth ? 5.0 : 3.0;
      // Subject 0's buttock point is asked 5 mm above his crotch: out of reach, and said so.
      if (WarnedOf(*result, name)) {
        EXPECT_EQ(row, 0) << name;
        EXPECT_EQ(name, "buttockheight");
        continue;
      }
      EXPECT_NEAR(tape, value, limit) << "subject " << row << " " << name;
      EXPECT_NEAR(result->measured.at(name), tape, 1.0) << "subject " << row << " " << name;
    }
    EXPECT_EQ(FlippedTriangles(base_->mesh.positions, result->positions, base_->mesh.faces), 0);
  }
}

TEST_F(BodyAdaptationTest, ConcurrentRequestsGiveTheSerialResults) {
  const std::vector<MeasurementMap> requests = {
      {{"stature", 1700.0}, {"waistcircumference", 900.0}},
      {{"chestcircumference", 950.0}, {"bicepscircumferenceflexed", 300.0}},
      {{"crotchheight", 700.0}, {"thighcircumference", 600.0}},
      {{"neckcircumference", 320.0}, {"biacromialbreadth", 360.0}}};
  std::vector<mesh::Positions> serial;
  for (const MeasurementMap& r : requests) {
    auto result = adapter().Adapt(r);
    ASSERT_TRUE(result.ok()) << result.status();
    serial.push_back(result->positions);
  }
  std::vector<mesh::Positions> parallel(requests.size());
  std::vector<std::thread> threads;
  for (size_t i = 0; i < requests.size(); ++i) {
    threads.emplace_back([&, i] {
      auto result = adapter().Adapt(requests[i]);
      if (result.ok()) parallel[i] = result->positions;
    });
  }
  for (std::thread& t : threads) t.join();
  for (size_t i = 0; i < requests.size(); ++i) {
    ASSERT_EQ(parallel[i].rows(), serial[i].rows()) << i;
    EXPECT_EQ((parallel[i] - serial[i]).cwiseAbs().maxCoeff(), 0.0) << i;
  }
}

TEST_F(BodyAdaptationTest, SkeletonFollowsTheBody) {
  MeasurementMap targets = {
      {"stature", 1750.0}, {"shoulderelbowlength", 330.0}, {"thighcircumference", 650.0}};
  auto result = adapter().Adapt(targets);
  ASSERT_TRUE(result.ok()) << result.status();
  const Skeleton& s = result->skeleton;
  // The knee joint stays in the knee, the elbow joint is further from the shoulder joint.
  const MeasurementDefinition& knee = Definition("lowerthighcircumference");
  const GirthInstance& ring = knee.girths[0].side == "left" ? knee.girths[0] : knee.girths[1];
  const Eigen::Vector3d center = ring.center.Evaluate(result->positions);
  EXPECT_LT((s.bone(s.FindBone("upperleg02.L")).tail - center).norm(),
            0.6 * result->measured.at("lowerthighcircumference") / (2.0 * M_PI));
  const Skeleton& t = female_->skeleton;
  auto upper_arm = [](const Skeleton& k) {
    return (k.bone(k.FindBone("upperarm02.L")).tail - k.bone(k.FindBone("upperarm01.L")).head)
        .norm();
  };
  EXPECT_GT(upper_arm(s), 1.2 * upper_arm(t));
  // Taller: the head joint rises with the body.
  EXPECT_GT(
      s.bone(s.FindBone("head")).head.y() - result->positions.col(1).minCoeff(),
      t.bone(t.FindBone("head")).head.y() - female_->mesh.positions.col(1).minCoeff() + 100.0);
}

TEST_F(BodyAdaptationTest, StatureAloneScalesTheHeightChain) {
  const double stature = 1700.0;
  auto result = adapter().Adapt({{"stature", stature}});
  ASSERT_TRUE(result.ok()) << result.status();
  // Read by the test's own tape and ruler (independent_body_measures.h); the template is 1666 mm.
  auto measure = [&](const char* name) {
    return testing::IndependentMeasure(result->positions, female_->mesh.faces,
                                       adapter().measurements(), name);
  };
  EXPECT_NEAR(measure("stature"), stature, 0.5);
  // The chain heights keep the template's proportions; girths stay (nothing asked).
  const double ratio = stature / Definition("stature").template_value;
  for (const char* name : {"crotchheight", "tibialheight", "cervicaleheight"}) {
    EXPECT_NEAR(measure(name), ratio * Definition(name).template_value, 2.0) << name;
  }
  EXPECT_NEAR(measure("waistcircumference"), Definition("waistcircumference").template_value, 3.0);
}

TEST_F(BodyAdaptationTest, GirthAloneKeepsTheLengths) {
  auto result = adapter().Adapt({{"waistcircumference", 850.0}});
  ASSERT_TRUE(result.ok()) << result.status();
  // By the test's own tape (the template's own waist is far from 850 mm: the test asks a change).
  ASSERT_GT(std::abs(Definition("waistcircumference").template_value - 850.0), 20.0);
  EXPECT_NEAR(testing::IndependentMeasure(result->positions, female_->mesh.faces,
                                          adapter().measurements(), "waistcircumference"),
              850.0, 0.5);
  EXPECT_NEAR(testing::IndependentMeasure(result->positions, female_->mesh.faces,
                                          adapter().measurements(), "stature"),
              Definition("stature").template_value, 1.0);
  EXPECT_EQ(FlippedTriangles(female_->mesh.positions, result->positions, female_->mesh.faces), 0);
}

TEST_F(BodyAdaptationTest, RejectsBadTargets) {
  auto check = [&](const MeasurementMap& targets, const std::string& expected) {
    auto result = adapter().Adapt(targets);
    EXPECT_EQ(result.status().code(), absl::StatusCode::kInvalidArgument) << expected;
    EXPECT_THAT(result.status().message(), HasSubstr(expected));
  };
  check({{"waistcircumference", -800.0}}, "waistcircumference");
  check({{"waistcircumference", 0.0}}, "positive");
  check({{"stature", std::numeric_limits<double>::quiet_NaN()}}, "stature");
  check({{"stature", 16500.0}}, "outside the range");  // centimetres typed as millimetres x10
  check({{"wristcircumference", 15.5}}, "outside the range");  // centimetres
  check({{"waist", 800.0}}, "unknown measurement 'waist'");
  check({{"weightkg", 60.0}}, "unknown measurement 'weightkg'");
  check({{"thighlength", 300.0}}, "derived");
  check({{"stature", 1600.0}, {"crotchheight", 1650.0}}, "must be above");
  check({{"tibialheight", 500.0}, {"crotchheight", 480.0}}, "crotchheight");
}

TEST_F(BodyAdaptationTest, StopsWhenCancelled) {
  util::CancelToken token;
  token.Cancel();
  EXPECT_EQ(adapter().Adapt({{"stature", 1700.0}}, token).status().code(),
            absl::StatusCode::kCancelled);
  EXPECT_EQ(BodyAdapter::Prepare(*female_, {}, token).status().code(),
            absl::StatusCode::kCancelled);
}

TEST_F(BodyAdaptationTest, PrepareRejectsATemplateWithoutWeights) {
  BodyTemplate broken = *base_;
  broken.weights = SkinWeights();
  auto adapter = BodyAdapter::Prepare(broken);
  EXPECT_EQ(adapter.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(adapter.status().message(), HasSubstr("weights"));
  BodyAdapterOptions bad;
  bad.max_ratio = 0.1;
  EXPECT_EQ(BodyAdapter::Prepare(*base_, bad).status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace tryon::body

namespace tryon::body {
namespace {

// A tailor's tape round the torso at a height (tests/independent_measures.h): the largest loop of
// the horizontal section (the arms and hands, where the plane meets them, are loops of their own
// and smaller); where that loop is off the midline the plane is at the legs (a hip girth near the
// crotch), and the tape goes round every loop within 200 mm of the midline (both legs, not the
// hands).
double TorsoTape(const mesh::Positions& p, const mesh::Triangles& faces, double height) {
  const std::vector<testing::TapeLoop> loops = testing::HorizontalSection(p, faces, height);
  if (loops.empty()) return 0.0;
  const double midline = 0.5 * (p.col(0).maxCoeff() + p.col(0).minCoeff());
  if (std::abs(loops.front().centroid.x() - midline) < 30.0) return loops.front().perimeter;
  std::vector<const testing::TapeLoop*> legs;
  for (const testing::TapeLoop& loop : loops) {
    if (std::abs(loop.centroid.x() - midline) < 200.0) legs.push_back(&loop);
  }
  return testing::HullPerimeterOfLoops(legs);
}

// The two legs' loops at a calf's height (the largest loop either side of the midline: the
// adapter may have turned heavy legs out), their mean perimeter; 0 if the plane misses one.
double LegsTape(const mesh::Positions& p, const mesh::Triangles& faces, double height) {
  const double midline = 0.5 * (p.col(0).maxCoeff() + p.col(0).minCoeff());
  double left = 0, right = 0;
  for (const testing::TapeLoop& loop : testing::HorizontalSection(p, faces, height)) {
    double& side = loop.centroid.x() > midline ? left : right;
    if (side == 0) side = loop.perimeter;  // loops come largest first
  }
  return left > 0 && right > 0 ? 0.5 * (left + right) : 0.0;
}

// The test's own tape on a body, at one survey subject's own heights (survey units: mm): the
// waist at floor + waistheightomphalion, the hip at + buttockheight, the chest at + chestheight
// (TorsoTape), the calf at its largest horizontal girth between a fifth of the way up from the
// malleolus and 15% below the tibiale (the knee, of the same size, is not the calf), the thigh
// and the neck where the definitions put them (ANSUR takes both across the limb, the thigh at
// the gluteal furrow just below the crotch, whose height the body meets) by the test's tape.
std::map<std::string, double> TapeAtSurveyHeights(const mesh::Positions& p,
                                                  const mesh::Triangles& faces,
                                                  const MeasurementSet& set,
                                                  const std::map<std::string, double>& subject) {
  const double floor = p.col(1).minCoeff();
  std::map<std::string, double> tape;
  tape["waistcircumference"] = TorsoTape(p, faces, floor + subject.at("waistheightomphalion"));
  tape["buttockcircumference"] = TorsoTape(p, faces, floor + subject.at("buttockheight"));
  tape["chestcircumference"] = TorsoTape(p, faces, floor + subject.at("chestheight"));
  const double malleolus = subject.at("lateralmalleolusheight");
  const double tibiale = subject.at("tibialheight");
  double calf = 0;
  for (double h = malleolus + 0.2 * (tibiale - malleolus);
       h < tibiale - 0.15 * (tibiale - malleolus); h += 2.0) {
    calf = std::max(calf, LegsTape(p, faces, floor + h));
  }
  tape["calfcircumference"] = calf;
  for (const char* name : {"thighcircumference", "neckcircumference"}) {
    tape[name] = testing::IndependentMeasure(p, faces, set, name);
  }
  return tape;
}

// The split the held-out checks use, per gender: a predictor fitted on four fifths of the survey
// (5-fold, fixed seed) and the first `count` subjects of the fifth left out, each as column ->
// value (survey units: mm).
struct HeldOutFold {
  std::unique_ptr<ConditionalGaussianPredictor> predictor;
  std::vector<int> rows;
  std::vector<std::map<std::string, double>> subjects;
};

absl::StatusOr<HeldOutFold> MakeHeldOutFold(const AnthropometricSurvey& survey, Gender gender,
                                            int count) {
  const SurveyTable& table = survey.table(gender);
  const std::vector<std::vector<int>> folds = KFoldSplit(table.num_subjects(), 5, 20120601);
  std::vector<int> train_rows;
  for (size_t f = 1; f < folds.size(); ++f) {
    train_rows.insert(train_rows.end(), folds[f].begin(), folds[f].end());
  }
  std::vector<SurveyTable> train;
  train.push_back(table.SelectRows(train_rows));
  auto train_survey = AnthropometricSurvey::Create(std::move(train));
  if (!train_survey.ok()) return train_survey.status();
  auto predictor = ConditionalGaussianPredictor::Fit(*train_survey);
  if (!predictor.ok()) return predictor.status();
  HeldOutFold fold;
  fold.predictor = *std::move(predictor);
  for (int k = 0; k < count && k < static_cast<int>(folds[0].size()); ++k) {
    const int row = folds[0][k];
    std::map<std::string, double> subject;
    for (size_t c = 0; c < table.columns.size(); ++c)
      subject[table.columns[c]] = table.values(row, c);
    fold.rows.push_back(row);
    fold.subjects.push_back(std::move(subject));
  }
  return fold;
}

// Body adaptation judged where the survey takes each measurement, on subjects the predictor never
// saw (issue 15): per gender, the predictor is fitted on four fifths of the survey and 60
// subjects come from the fifth left out. Each is given stature, shoulder breadth, the six girths
// a shop asks for and the landmark heights the tape needs (omphalion, chest, buttock, crotch,
// tibiale, malleolus); the rest is predicted. The adapted body is measured by the test's own tape
// at the subject's own heights (TapeAtSurveyHeights), beside two bodies that must do worse: the
// template itself, and the body adapted without the landmark heights (the girths met at the
// template's landmarks, as before this issue).
TEST_F(BodyAdaptationTest, GivenGirthsWhereTheSurveyTakesThem) {
  TRYON_REQUIRE_DATA("ansur2/ANSUR_II_FEMALE_train.csv");
  TRYON_REQUIRE_DATA("ansur2/ANSUR_II_MALE_train.csv");
  const AnthropometricSurvey* survey = testing::SharedAnsurSurvey();
  ASSERT_NE(survey, nullptr);
  auto base_adapter = BodyAdapter::Prepare(*base_);
  ASSERT_TRUE(base_adapter.ok()) << base_adapter.status();
  const std::vector<std::string> girths = {"chestcircumference",   "waistcircumference",
                                           "buttockcircumference", "thighcircumference",
                                           "neckcircumference",    "calfcircumference"};
  const std::vector<std::string> heights = {"waistheightomphalion", "chestheight",
                                            "buttockheight",        "crotchheight",
                                            "tibialheight",         "lateralmalleolusheight"};
  // Relative errors per variant and girth; the navel's and the stature's misses in mm.
  enum Variant { kAdapted, kTemplate, kWithoutHeights, kVariants };
  const char* kVariantNames[] = {"adapted", "the template", "adapted without the heights"};
  std::map<std::string, std::vector<double>> errors[kVariants];
  std::vector<double> navel_error, stature_error, bust_error, buttock_error;
  std::vector<double> buttock_close_to_crotch;  // asked less than 20 mm above the crotch
  int head_flips = 0, body_flips = 0, crotch_flips = 0;
  int subjects = 0;
  for (Gender gender : {Gender::kFemale, Gender::kMale}) {
    auto fold = MakeHeldOutFold(*survey, gender, 60);
    ASSERT_TRUE(fold.ok()) << fold.status();
    const ConditionalGaussianPredictor* predictor = fold->predictor.get();
    const BodyAdapter& body_adapter = gender == Gender::kFemale ? adapter() : **base_adapter;
    const mesh::Triangles& faces = body_adapter.body_template().mesh.faces;
    const MeasurementSet& set = body_adapter.measurements();
    for (size_t k = 0; k < fold->subjects.size(); ++k) {
      const int row = fold->rows[k];
      const std::map<std::string, double>& subject = fold->subjects[k];
      MeasurementMap known;
      for (const std::string& name : girths) known[name] = subject.at(name);
      for (const std::string& name : heights) known[name] = subject.at(name);
      known["stature"] = subject.at("stature");
      known["biacromialbreadth"] = subject.at("biacromialbreadth");
      auto prediction = predictor->Predict(known, gender);
      ASSERT_TRUE(prediction.ok()) << prediction.status();
      MeasurementMap targets, without_heights;
      for (const std::string& name : body_adapter.AcceptedNames()) {
        const PredictedMeasurement* m = prediction->Find(name);
        if (m == nullptr) continue;
        targets[name] = m->value;
        if (name != "waistheightomphalion" && name != "chestheight" && name != "buttockheight") {
          without_heights[name] = m->value;
        }
      }
      auto result = body_adapter.Adapt(targets);
      ASSERT_TRUE(result.ok()) << "subject " << row << ": " << result.status();
      auto plain = body_adapter.Adapt(without_heights);
      ASSERT_TRUE(plain.ok()) << "subject " << row << ": " << plain.status();
      const mesh::Positions* bodies[kVariants] = {
          &result->positions, &body_adapter.body_template().mesh.positions, &plain->positions};
      for (int v = 0; v < kVariants; ++v) {
        for (const auto& [name, tape] : TapeAtSurveyHeights(*bodies[v], faces, set, subject)) {
          errors[v][name].push_back(std::abs(tape - subject.at(name)) / subject.at(name));
        }
      }
      for (const auto& [girth, height] : {std::pair{"waistcircumference", "waistheightomphalion"},
                                          std::pair{"chestcircumference", "chestheight"},
                                          std::pair{"buttockcircumference", "buttockheight"}}) {
        EXPECT_NEAR(result->girth_heights.at(girth), subject.at(height), 1e-9) << girth;
      }
      const mesh::Positions& p = result->positions;
      // The landmark lift remaps heights monotonically: it must not turn a triangle over. Known
      // and left (issue 15's note): on some heavy men a few tiny triangles inside the throat, where
      // the mouth's cavity meets the neck (weighted half to the head, half to the neck bones),
      // turn over whether or not the landmarks are lifted; they are counted apart.
      const mesh::Positions& rest = body_adapter.body_template().mesh.positions;
      for (int f = 0; f < faces.rows(); ++f) {
        const Eigen::Vector3d a = rest.row(faces(f, 0)), b = rest.row(faces(f, 1)),
                              c = rest.row(faces(f, 2));
        const Eigen::Vector3d pa = p.row(faces(f, 0)), pb = p.row(faces(f, 1)),
                              pc = p.row(faces(f, 2));
        if ((b - a).cross(c - a).dot((pb - pa).cross(pc - pa)) > 0.0) continue;
        const bool head = set.parts[faces(f, 0)] == BodyPart::kHead &&
                          set.parts[faces(f, 1)] == BodyPart::kHead &&
                          set.parts[faces(f, 2)] == BodyPart::kHead;
        const bool near_crotch = subject.at("buttockheight") - subject.at("crotchheight") < 20.0;
        ++(head ? head_flips : near_crotch ? crotch_flips : body_flips);
        if (!head && !near_crotch) ADD_FAILURE() << "subject " << row << ": a flipped triangle";
      }
      const double floor = p.col(1).minCoeff();
      stature_error.push_back(std::abs(p.col(1).maxCoeff() - floor - subject.at("stature")));
      navel_error.push_back(
          std::abs(p(set.Landmark("navel"), 1) - floor - subject.at("waistheightomphalion")));
      bust_error.push_back(
          std::abs(p(set.Landmark("bust.L"), 1) - floor - subject.at("chestheight")));
      const double buttock_miss =
          std::abs(p(set.Landmark("buttock"), 1) - floor - subject.at("buttockheight"));
      // A miss the adapter does not own up to is a failure; one it warns of, out of reach.
      if (buttock_miss > 1.0) {
        EXPECT_TRUE(WarnedOf(*result, "buttockheight"))
            << "subject " << row << ": " << buttock_miss;
      }
      if (subject.at("buttockheight") - subject.at("crotchheight") >= 20.0) {
        buttock_error.push_back(buttock_miss);
      } else {
        buttock_close_to_crotch.push_back(buttock_miss);
      }
      ++subjects;
    }
  }
  std::printf(
      "%d subjects held out of the predictor's training, by the test's own tape at each\n"
      "subject's own survey heights: relative error mean / p95 / max\n",
      subjects);
  for (int v = 0; v < kVariants; ++v) {
    std::printf(" %s\n", kVariantNames[v]);
    for (const std::string& name : girths) {
      const std::vector<double>& e = errors[v][name];
      std::printf("  %-22s %6.2f%% / %6.2f%% / %6.2f%%\n", name.c_str(), 100 * testing::Mean(e),
                  100 * testing::Quantile(e, 0.95), 100 * *std::max_element(e.begin(), e.end()));
    }
  }
  auto print_miss = [](const char* what, const std::vector<double>& e) {
    if (e.empty()) return;
    std::printf("  %s: %zu subjects, mean %.2f mm, p95 %.2f mm, max %.2f mm\n", what, e.size(),
                testing::Mean(e), testing::Quantile(e, 0.95),
                *std::max_element(e.begin(), e.end()));
  };
  std::printf(" the body's own landmarks against the asked heights\n");
  print_miss("navel vs waistheightomphalion", navel_error);
  print_miss("bust point vs chestheight", bust_error);
  print_miss("buttock point vs buttockheight (>= 20 mm above the crotch)", buttock_error);
  print_miss("buttock point vs buttockheight (< 20 mm above the crotch)", buttock_close_to_crotch);
  std::printf(
      "  flipped triangles: %d on the head (inside the throat), %d on the bodies whose buttock\n"
      "  point is asked < 20 mm above the crotch, %d elsewhere\n",
      head_flips, crotch_flips, body_flips);
  std::printf("  stature: mean %.2f mm, max %.2f mm\n", testing::Mean(stature_error),
              *std::max_element(stature_error.begin(), stature_error.end()));
  EXPECT_GE(subjects, 100);
  // The bounds: mean <= 1.5%, p95 <= 3% for the given circumferences, by the tape at the
  // subject's own landmark heights. Measured: chest and waist 0.01-0.02% mean, <= 0.05% p95, the
  // hip 0.07% / 0.03% (the one subject whose rounds run out, his buttock point asked 7 mm above his
  // crotch, reaches 8.2%); thigh and neck 0.00%; the calf 1.05% / 2.43% (ANSUR's calf is
  // horizontal, the adapter's across the shin). The template scores 9-20% mean; the body adapted
  // without the landmark heights meets its girths at the template's landmarks and scores 6.3%
  // (chest), 3.2% (waist: the finding) and 2.9% (hip) mean, 6-17% p95, so the bounds
  // fail both.
  for (const std::string& name : girths) {
    EXPECT_LE(testing::Mean(errors[kAdapted][name]), 0.015) << name;
    EXPECT_LE(testing::Quantile(errors[kAdapted][name], 0.95), 0.03) << name;
  }
  // The landmark heights, the 5 mm: the body's own navel, bust point and buttock point at
  // the asked heights (measured max 0.00 mm; 23 mm mean, 82 max before the landmark lift). The
  // buttock point is held back when asked less than 20 mm above the crotch (6 of 120; ANSUR's men
  // have it 42 mm above on average, 8 mm at the 5th percentile, some below; the template 93-102
  // mm): the lift keeps 15% of the template's spacing, so those bodies have it up to ~24 mm off,
  // and the adapter says so in a warning (checked per subject above).
  EXPECT_LE(*std::max_element(navel_error.begin(), navel_error.end()), 5.0);
  EXPECT_LE(*std::max_element(bust_error.begin(), bust_error.end()), 5.0);
  EXPECT_LE(*std::max_element(buttock_error.begin(), buttock_error.end()), 5.0);
  EXPECT_LE(buttock_close_to_crotch.size(), 12u);
  // Flips: none off the head where the buttock point is reachable; measured 1 (at the crotch) on
  // the 6 bodies where it is not, and 44 inside the throat of 7 heavy men (2-20 each; 10 subjects
  // had throat or groin flips before the lift). Bounds a little over those figures.
  EXPECT_EQ(body_flips, 0);
  EXPECT_LE(crotch_flips, 4);
  EXPECT_LE(head_flips, 60);
  // Stature: the 2 mm (measured max 0.06 mm).
  EXPECT_LE(*std::max_element(stature_error.begin(), stature_error.end()), 2.0);
}

// The issue's own scenario, on the same held-out subjects: a shop gives stature, chest, waist,
// hip and shoulder breadth; everything else the body carries is predicted. Each carried survey
// measurement is read on the result by the test's own tape twice: where the adapter was asked to
// put it (the predicted landmark heights), against the value asked, which judges the adaptation;
// and where the survey took it on the subject (TapeAtSurveyHeights for the torso girths and the
// calf), against the subject's own value, which is what the shop gets, beside the predictor's own
// miss (the floor no body can beat) and the template's.
TEST_F(BodyAdaptationTest, PredictedMeasurementsAreOnTheBody) {
  TRYON_REQUIRE_DATA("ansur2/ANSUR_II_FEMALE_train.csv");
  TRYON_REQUIRE_DATA("ansur2/ANSUR_II_MALE_train.csv");
  const AnthropometricSurvey* survey = testing::SharedAnsurSurvey();
  ASSERT_NE(survey, nullptr);
  auto base_adapter = BodyAdapter::Prepare(*base_);
  ASSERT_TRUE(base_adapter.ok()) << base_adapter.status();
  const std::vector<std::string> given = {"stature", "chestcircumference", "waistcircumference",
                                          "buttockcircumference", "biacromialbreadth"};
  // Per measurement, in mm: the body against the value asked, the body against the subject, the
  // predicted value against the subject, the template against the subject.
  struct Misses {
    std::vector<double> asked, body, predictor, template_;
  };
  std::map<std::string, Misses> misses;
  int subjects = 0;
  for (Gender gender : {Gender::kFemale, Gender::kMale}) {
    auto fold = MakeHeldOutFold(*survey, gender, 60);
    ASSERT_TRUE(fold.ok()) << fold.status();
    const BodyAdapter& body_adapter = gender == Gender::kFemale ? adapter() : **base_adapter;
    const mesh::Triangles& faces = body_adapter.body_template().mesh.faces;
    const mesh::Positions& rest = body_adapter.body_template().mesh.positions;
    const MeasurementSet& set = body_adapter.measurements();
    for (size_t k = 0; k < fold->subjects.size(); ++k) {
      const std::map<std::string, double>& subject = fold->subjects[k];
      MeasurementMap known;
      for (const std::string& name : given) known[name] = subject.at(name);
      auto prediction = fold->predictor->Predict(known, gender);
      ASSERT_TRUE(prediction.ok()) << prediction.status();
      MeasurementMap targets;
      for (const std::string& name : body_adapter.AcceptedNames()) {
        if (const PredictedMeasurement* m = prediction->Find(name)) targets[name] = m->value;
      }
      auto result = body_adapter.Adapt(targets);
      ASSERT_TRUE(result.ok()) << "subject " << fold->rows[k] << ": " << result.status();
      const std::map<std::string, double> body_tape =
          TapeAtSurveyHeights(result->positions, faces, set, subject);
      const std::map<std::string, double> template_tape =
          TapeAtSurveyHeights(rest, faces, set, subject);
      for (const auto& [name, asked] : targets) {
        if (subject.count(name) == 0) continue;  // tryon's own (the underbust)
        if (WarnedOf(*result, name)) continue;   // out of reach, and said so (see above)
        const double truth = subject.at(name);
        auto on_subject = [&](const std::map<std::string, double>& tape, const mesh::Positions& p) {
          const auto it = tape.find(name);
          return it != tape.end() ? it->second : testing::IndependentMeasure(p, faces, set, name);
        };
        Misses& m = misses[name];
        m.asked.push_back(std::abs(
            testing::IndependentMeasure(result->positions, faces, set, name, &targets) - asked));
        m.body.push_back(std::abs(on_subject(body_tape, result->positions) - truth));
        m.predictor.push_back(std::abs(asked - truth));
        m.template_.push_back(std::abs(on_subject(template_tape, rest) - truth));
      }
      ++subjects;
    }
  }
  std::printf(
      "%d held-out subjects given stature, chest, waist, hip and shoulder breadth; the rest\n"
      "predicted. Miss in mm, mean / p95: the body against the value asked | the body against\n"
      "the subject | the prediction against the subject | the template against the subject\n",
      subjects);
  auto given_name = [&](const std::string& name) {
    return std::find(given.begin(), given.end(), name) != given.end();
  };
  for (const auto& [name, m] : misses) {
    std::printf("  %-26s %-9s %5.1f / %5.1f | %5.1f / %5.1f | %5.1f / %5.1f | %5.1f / %5.1f\n",
                name.c_str(), given_name(name) ? "given" : "predicted", testing::Mean(m.asked),
                testing::Quantile(m.asked, 0.95), testing::Mean(m.body),
                testing::Quantile(m.body, 0.95), testing::Mean(m.predictor),
                testing::Quantile(m.predictor, 0.95), testing::Mean(m.template_),
                testing::Quantile(m.template_, 0.95));
  }
  EXPECT_GE(subjects, 100);
  // Bounds. The body has what it was asked, given or predicted, where it was asked to put it:
  // measured 0.0-0.1 mm mean, <= 0.4 mm p95; the tolerances are 5 mm (girths) and 3 mm
  // (lengths), the bound 1 mm mean and 3 mm p95. A predicted measurement then misses the subject
  // by the prediction's own miss plus what the body adds: measured +0.7 mm at most (the calf,
  // taken horizontally at its largest where the adapter meets it across the shin), bound +1.5 mm.
  // A given torso girth is met at the predicted landmark height, not the subject's unknown one:
  // 18-34 mm mean against 117-195 mm for the template, bound 40% of the template's. The template
  // itself misses the predicted measurements by 1.3-12x the prediction's miss, so all but the
  // ankle height fail it.
  for (const auto& [name, m] : misses) {
    ASSERT_GE(m.asked.size(), 90u) << name;
    EXPECT_LE(testing::Mean(m.asked), 1.0) << name;
    EXPECT_LE(testing::Quantile(m.asked, 0.95), 3.0) << name;
    if (!given_name(name)) {
      EXPECT_LE(testing::Mean(m.body), testing::Mean(m.predictor) + 1.5) << name;
    } else {
      EXPECT_LE(testing::Mean(m.body), 0.4 * testing::Mean(m.template_)) << name;
    }
  }
}

}  // namespace
}  // namespace tryon::body
