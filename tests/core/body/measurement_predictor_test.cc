#include "core/body/measurement_predictor.h"

#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tests/shared_data_fixtures.h"
#include "tests/test_data.h"

namespace tryon::body {
namespace {

using ::testing::HasSubstr;

// A 2-D survey with exactly known sample statistics: x = 1600 + 30 u, y = 700 + 20 u + 10 w with
// u = (1, 1, -1, -1), w = (1, -1, 1, -1) (zero means, var 4/3, uncorrelated). Hence
// Sxx = 1200, Sxy = 800, Syy = 2000/3 (n - 1 = 3).
AnthropometricSurvey TwoDimensionalSurvey() {
  SurveyTable table;
  table.gender = Gender::kFemale;
  table.columns = {"chestcircumference", "waistcircumference"};
  table.values.resize(4, 2);
  const double u[] = {1, 1, -1, -1};
  const double w[] = {1, -1, 1, -1};
  for (int r = 0; r < 4; ++r) {
    table.values(r, 0) = 1600 + 30 * u[r];
    table.values(r, 1) = 700 + 20 * u[r] + 10 * w[r];
  }
  table.subject_ids = {"1", "2", "3", "4"};
  return *AnthropometricSurvey::Create({table});
}

constexpr double kSxx = 1200.0, kSxy = 800.0, kSyy = 2000.0 / 3.0;

TEST(PredictorGaussian2D, ConditionalMeanAndStddevMatchTheFormula) {
  ConditionalGaussianOptions options;
  options.ridge = 0.0;
  auto predictor = ConditionalGaussianPredictor::Fit(TwoDimensionalSurvey(), options);
  ASSERT_TRUE(predictor.ok()) << predictor.status();
  for (double x : {1500.0, 1600.0, 1637.25}) {
    auto prediction = (*predictor)->Predict({{"chestcircumference", x}}, Gender::kFemale);
    ASSERT_TRUE(prediction.ok()) << prediction.status();
    ASSERT_EQ(prediction->measurements.size(), 2u);
    const PredictedMeasurement& given = prediction->measurements[0];
    const PredictedMeasurement& predicted = prediction->measurements[1];
    EXPECT_EQ(given.name, "chestcircumference");
    EXPECT_EQ(given.value, x);  // exactly
    EXPECT_EQ(given.source, MeasurementSource::kGiven);
    EXPECT_EQ(given.stddev, 0.0);
    EXPECT_EQ(predicted.source, MeasurementSource::kPredicted);
    EXPECT_NEAR(predicted.value, 700.0 + kSxy / kSxx * (x - 1600.0), 1e-9);
    EXPECT_NEAR(predicted.stddev, std::sqrt(kSyy - kSxy * kSxy / kSxx), 1e-9);
  }
  // The other direction.
  auto prediction = (*predictor)->Predict({{"waistcircumference", 690.0}}, Gender::kFemale);
  ASSERT_TRUE(prediction.ok());
  EXPECT_NEAR(prediction->measurements[0].value, 1600.0 + kSxy / kSyy * (690.0 - 700.0), 1e-9);
  EXPECT_NEAR(prediction->measurements[0].stddev, std::sqrt(kSxx - kSxy * kSxy / kSyy), 1e-9);
  EXPECT_EQ(prediction->measurements[1].value, 690.0);
  // Nothing known: the mean and the marginal SD.
  prediction = (*predictor)->Predict(MeasurementMap{}, Gender::kFemale);
  ASSERT_TRUE(prediction.ok());
  EXPECT_NEAR(prediction->measurements[1].value, 700.0, 1e-9);
  EXPECT_NEAR(prediction->measurements[1].stddev, std::sqrt(kSyy), 1e-9);
  // Everything known: everything kept.
  prediction = (*predictor)
                   ->Predict({{"chestcircumference", 1610.5}, {"waistcircumference", 712.25}},
                             Gender::kFemale);
  ASSERT_TRUE(prediction.ok());
  EXPECT_EQ(prediction->measurements[0].value, 1610.5);
  EXPECT_EQ(prediction->measurements[1].value, 712.25);
  EXPECT_EQ(prediction->measurements[1].source, MeasurementSource::kGiven);
}

TEST(PredictorGaussian2D, RidgeScalesTheVariances) {
  ConditionalGaussianOptions options;
  options.ridge = 0.01;
  auto predictor = ConditionalGaussianPredictor::Fit(TwoDimensionalSurvey(), options);
  ASSERT_TRUE(predictor.ok());
  auto prediction = (*predictor)->Predict({{"chestcircumference", 1650.0}}, Gender::kFemale);
  ASSERT_TRUE(prediction.ok());
  const double sxx = kSxx * 1.01, syy = kSyy * 1.01;
  EXPECT_NEAR(prediction->measurements[1].value, 700.0 + kSxy / sxx * 50.0, 1e-9);
  EXPECT_NEAR(prediction->measurements[1].stddev, std::sqrt(syy - kSxy * kSxy / sxx), 1e-9);
}

TEST(PredictorCorrelationSvd2D, UnitGainAlongTheSingularDirection) {
  // One known, one unknown: Cor_ku = rho = 800 / sqrt(1200 * 2000/3) = 0.894 > 0.5, U = V = +-1,
  // so z_u = z_k: y = 700 + (sd_y / sd_x) (x - 1600), not the regression slope Sxy / Sxx.
  auto predictor = CorrelationSvdPredictor::Fit(TwoDimensionalSurvey());
  ASSERT_TRUE(predictor.ok()) << predictor.status();
  EXPECT_EQ((*predictor)->name(), "correlation_svd");
  const double rho = kSxy / std::sqrt(kSxx * kSyy);
  auto prediction = (*predictor)->Predict({{"chestcircumference", 1540.0}}, Gender::kFemale);
  ASSERT_TRUE(prediction.ok()) << prediction.status();
  EXPECT_EQ(prediction->measurements[0].value, 1540.0);
  EXPECT_NEAR(prediction->measurements[1].value, 700.0 + std::sqrt(kSyy / kSxx) * -60.0, 1e-9);
  // Its uncertainty: the RMS error of the rule, sqrt(2 Syy (1 - rho)).
  EXPECT_NEAR(prediction->measurements[1].stddev, std::sqrt(2.0 * kSyy * (1.0 - rho)), 1e-9);

  // Below the singular-value threshold nothing is transferred: the mean.
  CorrelationSvdOptions options;
  options.singular_value_threshold = 0.95;
  predictor = CorrelationSvdPredictor::Fit(TwoDimensionalSurvey(), options);
  ASSERT_TRUE(predictor.ok());
  prediction = (*predictor)->Predict({{"chestcircumference", 1540.0}}, Gender::kFemale);
  ASSERT_TRUE(prediction.ok());
  EXPECT_NEAR(prediction->measurements[1].value, 700.0, 1e-9);
  EXPECT_NEAR(prediction->measurements[1].stddev, std::sqrt(kSyy), 1e-9);

  // Raw reading: the unit gain applies to millimetres.
  CorrelationSvdOptions raw;
  raw.standardize = false;
  predictor = CorrelationSvdPredictor::Fit(TwoDimensionalSurvey(), raw);
  ASSERT_TRUE(predictor.ok());
  EXPECT_EQ((*predictor)->name(), "correlation_svd_raw");
  prediction = (*predictor)->Predict({{"chestcircumference", 1540.0}}, Gender::kFemale);
  ASSERT_TRUE(prediction.ok());
  EXPECT_NEAR(prediction->measurements[1].value, 640.0, 1e-9);
}

TEST(PredictorValidation, SyntheticSurveyErrors) {
  auto predictor = ConditionalGaussianPredictor::Fit(TwoDimensionalSurvey());
  ASSERT_TRUE(predictor.ok());
  // Only female rows: male is refused.
  auto male = (*predictor)->Predict({{"chestcircumference", 1600.0}}, Gender::kMale);
  ASSERT_FALSE(male.ok());
  EXPECT_EQ(male.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(male.status().message(), HasSubstr("male"));
  // Too few rows to fit.
  SurveyTable tiny;
  tiny.columns = {"stature"};
  tiny.values = Eigen::MatrixXd::Constant(2, 1, 1600.0);
  EXPECT_EQ(
      ConditionalGaussianPredictor::Fit(*AnthropometricSurvey::Create({tiny})).status().code(),
      absl::StatusCode::kFailedPrecondition);
}

// ------------------------------------------------------------------------------------------
// Real data

class AnsurPredictor : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    survey_ = tryon::testing::SharedAnsurSurvey();
    if (survey_ == nullptr) return;
    auto gaussian = ConditionalGaussianPredictor::Fit(*survey_);
    ASSERT_TRUE(gaussian.ok()) << gaussian.status();
    gaussian_ = gaussian->release();
    auto svd = CorrelationSvdPredictor::Fit(*survey_);
    ASSERT_TRUE(svd.ok()) << svd.status();
    svd_ = svd->release();
  }
  static void TearDownTestSuite() {
    delete gaussian_;
    delete svd_;
    gaussian_ = nullptr;
    svd_ = nullptr;
    survey_ = nullptr;
  }
  void SetUp() override {
    TRYON_REQUIRE_DATA("ansur2/ANSUR_II_FEMALE_train.csv");
    TRYON_REQUIRE_DATA("ansur2/ANSUR_II_MALE_train.csv");
    ASSERT_NE(gaussian_, nullptr);
  }
  static std::vector<const MeasurementPredictor*> Both() { return {gaussian_, svd_}; }

  static inline const AnthropometricSurvey* survey_ = nullptr;
  static MeasurementPredictor* gaussian_;
  static MeasurementPredictor* svd_;
};
MeasurementPredictor* AnsurPredictor::gaussian_ = nullptr;
MeasurementPredictor* AnsurPredictor::svd_ = nullptr;

const MeasurementMap kShopFour = {{"stature", 1650.0},
                                  {"chestcircumference", 920.0},
                                  {"waistcircumference", 780.0},
                                  {"buttockcircumference", 1010.0}};

TEST_F(AnsurPredictor, PredictsEveryMeasurementAndKeepsGivenOnesExactly) {
  for (const MeasurementPredictor* predictor : Both()) {
    SCOPED_TRACE(predictor->name());
    auto prediction = predictor->Predict(kShopFour, "female");
    ASSERT_TRUE(prediction.ok()) << prediction.status();
    EXPECT_EQ(prediction->method, predictor->name());
    EXPECT_EQ(prediction->gender, Gender::kFemale);
    ASSERT_EQ(prediction->measurements.size(), 93u);
    const SurveyTable& table = survey_->table(Gender::kFemale);
    for (int j = 0; j < 93; ++j) {
      const PredictedMeasurement& m = prediction->measurements[j];
      EXPECT_EQ(m.name, AnsurMeasurementNames()[j]);
      auto it = kShopFour.find(m.name);
      if (it != kShopFour.end()) {
        EXPECT_EQ(m.value, it->second) << m.name;
        EXPECT_EQ(m.source, MeasurementSource::kGiven);
        EXPECT_EQ(m.stddev, 0.0);
      } else {
        EXPECT_EQ(m.source, MeasurementSource::kPredicted);
        EXPECT_GT(m.stddev, 0.0) << m.name;
        // An ordinary body: every prediction inside the survey's range.
        EXPECT_GE(m.value, table.values.col(j).minCoeff()) << m.name;
        EXPECT_LE(m.value, table.values.col(j).maxCoeff()) << m.name;
      }
    }
  }
  // Known stature narrows the stature-driven lengths: crotch height's conditional SD is far below
  // its survey SD (44.7 mm).
  auto prediction = gaussian_->Predict({{"stature", 1650.0}}, Gender::kFemale);
  ASSERT_TRUE(prediction.ok());
  EXPECT_LT(prediction->Find("crotchheight")->stddev, 0.6 * 44.7);
  EXPECT_GT(prediction->Find("crotchheight")->stddev, 5.0);
}

TEST_F(AnsurPredictor, TallerGivenStatureGivesLongerLegs) {
  for (const MeasurementPredictor* predictor : Both()) {
    auto short_body = predictor->Predict({{"stature", 1550.0}}, Gender::kMale);
    auto tall_body = predictor->Predict({{"stature", 1900.0}}, Gender::kMale);
    ASSERT_TRUE(short_body.ok() && tall_body.ok());
    EXPECT_LT(short_body->Find("crotchheight")->value, tall_body->Find("crotchheight")->value);
    EXPECT_LT(short_body->Find("span")->value, tall_body->Find("span")->value);
  }
}

TEST_F(AnsurPredictor, NamesIgnoreCase) {
  auto prediction = gaussian_->Predict({{"Stature", 1650.0}}, Gender::kFemale);
  ASSERT_TRUE(prediction.ok()) << prediction.status();
  EXPECT_EQ(prediction->Find("stature")->value, 1650.0);
  EXPECT_EQ(prediction->Find("stature")->source, MeasurementSource::kGiven);
  auto twice = gaussian_->Predict({{"Stature", 1650.0}, {"stature", 1650.0}}, Gender::kFemale);
  EXPECT_EQ(twice.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(twice.status().message(), HasSubstr("given twice"));
}

TEST_F(AnsurPredictor, UnknownNamesListCloseNames) {
  auto typo = gaussian_->Predict({{"statue", 1650.0}}, Gender::kFemale);
  ASSERT_EQ(typo.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(typo.status().message(), HasSubstr("unknown measurement 'statue'"));
  EXPECT_THAT(typo.status().message(), HasSubstr("stature"));
  auto fragment = svd_->Predict({{"waist", 800.0}}, Gender::kMale);
  ASSERT_EQ(fragment.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(fragment.status().message(), HasSubstr("waistcircumference"));
  auto far = gaussian_->Predict({{"xyzzy_unrelated_thing", 1.0}}, Gender::kFemale);
  ASSERT_EQ(far.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(far.status().message(), HasSubstr("xyzzy_unrelated_thing"));
  // Every bad name is reported at once.
  auto two =
      gaussian_->Predict({{"statue", 1650.0}, {"chestcircumferenc", 900.0}}, Gender::kFemale);
  ASSERT_EQ(two.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(two.status().message(), HasSubstr("'statue'"));
  EXPECT_THAT(two.status().message(), HasSubstr("chestcircumference"));
}

TEST_F(AnsurPredictor, BadValuesNameTheMeasurementAndTheRange) {
  auto range = gaussian_->Range("stature", Gender::kFemale);
  ASSERT_TRUE(range.ok());
  // [max(min/2, min - 8 SD), min(2 max, max + 8 SD)] with min 1409, max 1829, SD 64.5.
  EXPECT_NEAR(range->min, 1409 - 8 * 64.5, 2.0);
  EXPECT_NEAR(range->max, 1829 + 8 * 64.5, 2.0);
  auto weight = gaussian_->Range("weightkg", Gender::kFemale);
  ASSERT_TRUE(weight.ok());
  EXPECT_NEAR(weight->min, 35.8 / 2, 0.01);  // half the lightest subject
  EXPECT_GT(weight->max, 200.0);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (double bad : {-1650.0, 0.0, nan, inf, 165.0 /* cm */, 5000.0}) {
    for (const MeasurementPredictor* predictor : Both()) {
      auto prediction = predictor->Predict({{"stature", bad}}, Gender::kFemale);
      ASSERT_EQ(prediction.status().code(), absl::StatusCode::kInvalidArgument) << bad;
      EXPECT_THAT(prediction.status().message(), HasSubstr("'stature'"));
      EXPECT_THAT(prediction.status().message(), HasSubstr("plausible range for female is [8"));
    }
  }
  auto heavy = gaussian_->Predict({{"weightkg", 655.0}}, Gender::kFemale);  // tenths, not kg
  ASSERT_EQ(heavy.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(heavy.status().message(), HasSubstr("'weightkg' = 655 kg is implausible"));
  // The extremes of real bodies pass.
  EXPECT_TRUE(gaussian_->Predict({{"weightkg", 150.0}}, Gender::kFemale).ok());
  EXPECT_TRUE(gaussian_->Predict({{"stature", 1420.0}}, Gender::kMale).ok());
}

TEST_F(AnsurPredictor, UnknownGenderIsInvalidArgument) {
  auto text = gaussian_->Predict(kShopFour, "unknown");
  EXPECT_EQ(text.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(text.status().message(), HasSubstr("gender"));
  auto cast = svd_->Predict(kShopFour, static_cast<Gender>(7));
  EXPECT_EQ(cast.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(cast.status().message(), HasSubstr("gender"));
  EXPECT_TRUE(gaussian_->Predict(kShopFour, "Male").ok());
}

TEST_F(AnsurPredictor, InconsistentGivenHeightsAreRejected) {
  auto prediction =
      gaussian_->Predict({{"stature", 1500.0}, {"cervicaleheight", 1520.0}}, Gender::kFemale);
  ASSERT_EQ(prediction.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(prediction.status().message(), HasSubstr("stature"));
  EXPECT_THAT(prediction.status().message(), HasSubstr("cervicaleheight"));
}

// The minimum segment lengths the predictor enforces: half the survey's shortest.
std::vector<double> MinimumSegments(const SurveyTable& table) {
  std::vector<double> mins;
  int below = -1;
  for (const std::string& name : HeightChainColumns()) {
    const int c = table.ColumnIndex(name);
    const Eigen::VectorXd segment =
        below < 0 ? Eigen::VectorXd(table.values.col(c))
                  : Eigen::VectorXd(table.values.col(c) - table.values.col(below));
    mins.push_back(0.5 * segment.minCoeff());
    below = c;
  }
  return mins;
}

TEST_F(AnsurPredictor, HeightChainSumsToStatureWithRealSegments) {
  // Given heights at opposite extremes leave the predicted ones in between little room.
  const std::vector<MeasurementMap> cases = {
      {{"stature", 1650.0}},
      kShopFour,
      {{"weightkg", 60.0}},  // stature predicted too
      {{"stature", 1420.0}, {"crotchheight", 940.0}},
      {{"stature", 1420.0}, {"waistheightomphalion", 1130.0}},
      {{"tibialheight", 520.0}, {"waistheightomphalion", 820.0}},
      {{"stature", 1820.0}, {"cervicaleheight", 1190.0}, {"lateralmalleolusheight", 78.0}},
      {{"crotchheight", 940.0}, {"cervicaleheight", 1200.0}},
      {{"cervicaleheight", 1570.0}, {"stature", 1600.0}},
  };
  int adjusted = 0;
  for (Gender gender : {Gender::kFemale, Gender::kMale}) {
    const std::vector<double> mins = MinimumSegments(survey_->table(gender));
    for (const MeasurementPredictor* predictor : Both()) {
      for (const MeasurementMap& known : cases) {
        auto prediction = predictor->Predict(known, gender);
        ASSERT_TRUE(prediction.ok()) << prediction.status();
        const std::vector<HeightSegment> segments = HeightChainSegments(*prediction);
        ASSERT_EQ(segments.size(), 6u);
        double total = 0.0;
        for (size_t i = 0; i < segments.size(); ++i) {
          total += segments[i].length;
          const bool both_given = (segments[i].lower.empty() || known.count(segments[i].lower)) &&
                                  known.count(segments[i].upper);
          if (!both_given) {
            EXPECT_GE(segments[i].length, mins[i] - 1e-9)
                << predictor->name() << " " << GenderName(gender) << " " << segments[i].name;
          }
        }
        EXPECT_NEAR(total, prediction->Find("stature")->value, 1e-9);
        for (const auto& [name, value] : known) EXPECT_EQ(prediction->Find(name)->value, value);
      }
    }
  }
  // The adjustment actually acts on some of these cases (without it a segment is too short).
  for (Gender gender : {Gender::kFemale, Gender::kMale}) {
    const std::vector<double> mins = MinimumSegments(survey_->table(gender));
    ConditionalGaussianOptions options;
    options.base.enforce_height_chain = false;
    auto free_gaussian = ConditionalGaussianPredictor::Fit(*survey_, options);
    CorrelationSvdOptions svd_options;
    svd_options.base.enforce_height_chain = false;
    auto free_svd = CorrelationSvdPredictor::Fit(*survey_, svd_options);
    ASSERT_TRUE(free_gaussian.ok() && free_svd.ok());
    for (const MeasurementPredictor* predictor :
         {static_cast<const MeasurementPredictor*>(free_gaussian->get()),
          static_cast<const MeasurementPredictor*>(free_svd->get())}) {
      for (const MeasurementMap& known : cases) {
        auto prediction = predictor->Predict(known, gender);
        ASSERT_TRUE(prediction.ok());
        const std::vector<HeightSegment> segments = HeightChainSegments(*prediction);
        for (size_t i = 0; i < segments.size(); ++i) {
          if (segments[i].length < mins[i] - 1e-9) {
            ++adjusted;
            break;
          }
        }
      }
    }
  }
  EXPECT_GT(adjusted, 0);
}

TEST(PredictorHeightChain, ProjectionIsTheMinimalNormFix) {
  const std::vector<double> mins = {30, 150, 100, 60, 150, 90};
  const std::vector<bool> stature_given = {false, false, false, false, false, true};
  // crotch (440) below tibial (450): the two move apart symmetrically to the 100 mm minimum.
  std::vector<double> h = {60, 450, 440, 1000, 1400, 1650};
  ASSERT_TRUE(ProjectOntoHeightChain(h, stature_given, mins).ok());
  EXPECT_THAT(h, ::testing::Pointwise(::testing::DoubleNear(1e-9),
                                      std::vector<double>{60, 395, 495, 1000, 1400, 1650}));
  // cervicale 1600 leaves 50 mm for head+neck (minimum 90): only it moves down.
  h = {60, 450, 800, 1000, 1600, 1650};
  ASSERT_TRUE(ProjectOntoHeightChain(h, stature_given, mins).ok());
  EXPECT_THAT(h, ::testing::Pointwise(::testing::DoubleNear(1e-9),
                                      std::vector<double>{60, 450, 800, 1000, 1560, 1650}));
  // A feasible chain is left alone (idempotent).
  const std::vector<double> feasible = h;
  ASSERT_TRUE(ProjectOntoHeightChain(h, stature_given, mins).ok());
  EXPECT_EQ(h, feasible);
  // Nothing given: the top is free too; the floor still bounds the first.
  h = {10, 450, 800, 1000, 1400, 1380};
  ASSERT_TRUE(ProjectOntoHeightChain(h, std::vector<bool>(6, false), mins).ok());
  EXPECT_THAT(h, ::testing::Pointwise(::testing::DoubleNear(1e-9),
                                      std::vector<double>{30, 450, 800, 1000, 1345, 1435}));
  // Two given heights too close for the minima between them: the minima shrink.
  h = {60, 450, 800, 1000, 1400, 1650};
  const std::vector<bool> two_given = {false, false, true, false, true, false};
  h[4] = 900;  // under trunk + upper trunk minima 210 > room 100
  ASSERT_TRUE(ProjectOntoHeightChain(h, two_given, mins).ok());
  EXPECT_NEAR(h[3] - h[2], 100.0 * 60 / 210, 1e-9);
  EXPECT_NEAR(h[4] - h[3], 100.0 * 150 / 210, 1e-9);
  EXPECT_EQ(h[2], 800.0);
  EXPECT_EQ(h[4], 900.0);
  // Given heights out of order.
  h = {60, 450, 800, 1000, 700, 1650};
  EXPECT_EQ(ProjectOntoHeightChain(h, two_given, mins).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ProjectOntoHeightChain(h, {true}, mins).code(), absl::StatusCode::kInvalidArgument);
}

TEST_F(AnsurPredictor, HeightChainAdjustmentMovesOnlyPredictedChainHeights) {
  // Only the predicted chain heights move, and the projection is idempotent.
  ConditionalGaussianOptions options;
  options.base.enforce_height_chain = false;
  auto free_gaussian = ConditionalGaussianPredictor::Fit(*survey_, options);
  ASSERT_TRUE(free_gaussian.ok());
  const MeasurementMap known = {{"stature", 1420.0}, {"crotchheight", 940.0}};
  auto raw = (*free_gaussian)->Predict(known, Gender::kFemale);
  auto adjusted = gaussian_->Predict(known, Gender::kFemale);
  ASSERT_TRUE(raw.ok() && adjusted.ok());
  const std::vector<std::string>& chain = HeightChainColumns();
  for (size_t j = 0; j < raw->measurements.size(); ++j) {
    const std::string& name = raw->measurements[j].name;
    if (std::find(chain.begin(), chain.end(), name) == chain.end()) {
      EXPECT_EQ(raw->measurements[j].value, adjusted->measurements[j].value) << name;
      EXPECT_EQ(raw->measurements[j].stddev, adjusted->measurements[j].stddev) << name;
    }
  }
}

TEST_F(AnsurPredictor, CachesOnePerKnownNameSet) {
  ConditionalGaussianOptions options;
  auto predictor = ConditionalGaussianPredictor::Fit(*survey_, options);
  ASSERT_TRUE(predictor.ok());
  EXPECT_EQ((*predictor)->cache_size(), 0u);
  auto first = (*predictor)->Predict(kShopFour, Gender::kFemale);
  MeasurementMap other = kShopFour;
  other["stature"] = 1700.0;
  auto second = (*predictor)->Predict(other, Gender::kFemale);
  ASSERT_TRUE(first.ok() && second.ok());
  EXPECT_EQ((*predictor)->cache_size(), 1u);
  ASSERT_TRUE((*predictor)->Predict(kShopFour, Gender::kMale).ok());
  EXPECT_EQ((*predictor)->cache_size(), 2u);
  auto again = (*predictor)->Predict(kShopFour, Gender::kFemale);
  ASSERT_TRUE(again.ok());
  for (size_t j = 0; j < first->measurements.size(); ++j) {
    EXPECT_EQ(first->measurements[j].value, again->measurements[j].value);
  }
  (*predictor)->ClearCache();
  EXPECT_EQ((*predictor)->cache_size(), 0u);

  options.base.cache_capacity = 0;
  auto uncached = ConditionalGaussianPredictor::Fit(*survey_, options);
  ASSERT_TRUE(uncached.ok());
  auto fresh = (*uncached)->Predict(kShopFour, Gender::kFemale);
  ASSERT_TRUE(fresh.ok());
  EXPECT_EQ((*uncached)->cache_size(), 0u);
  for (size_t j = 0; j < first->measurements.size(); ++j) {
    EXPECT_NEAR(first->measurements[j].value, fresh->measurements[j].value, 1e-9);
  }

  options.base.cache_capacity = 2;
  auto small = ConditionalGaussianPredictor::Fit(*survey_, options);
  ASSERT_TRUE(small.ok());
  const MeasurementMap singles = {
      {"stature", 1750.0}, {"weightkg", 70.0}, {"span", 1800.0}, {"footlength", 270.0}};
  for (const auto& [name, value] : singles) {
    ASSERT_TRUE((*small)->Predict({{name, value}}, Gender::kMale).ok()) << name;
  }
  EXPECT_EQ((*small)->cache_size(), 2u);
}

TEST_F(AnsurPredictor, CachedPredictionTakesUnderAMillisecond) {
  for (const MeasurementPredictor* predictor : Both()) {
    ASSERT_TRUE(predictor->Predict(kShopFour, Gender::kFemale).ok());  // warm the cache
    const int repeats = 200;
    const auto start = std::chrono::steady_clock::now();
    for (int i = 0; i < repeats; ++i) {
      MeasurementMap known = kShopFour;
      known["stature"] = 1600.0 + i;
      ASSERT_TRUE(predictor->Predict(known, Gender::kFemale).ok());
    }
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
            .count() /
        repeats;
    EXPECT_LT(ms, 1.0) << predictor->name();
  }
}

TEST_F(AnsurPredictor, ConcurrentPredictionsAgree) {
  ConditionalGaussianOptions options;
  options.base.cache_capacity = 3;  // force evictions while threads read
  auto predictor = ConditionalGaussianPredictor::Fit(*survey_, options);
  ASSERT_TRUE(predictor.ok());
  auto reference = (*predictor)->Predict(kShopFour, Gender::kMale);
  ASSERT_TRUE(reference.ok());
  std::vector<std::thread> threads;
  std::vector<int> mismatches(4, 0);
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      const char* others[] = {"span", "footlength", "earlength", "handlength"};
      const double values[] = {1800.0, 270.0, 64.0, 193.0};
      for (int i = 0; i < 50; ++i) {
        auto p = (*predictor)->Predict(kShopFour, Gender::kMale);
        if (!p.ok() || p->Find("span")->value != reference->Find("span")->value) ++mismatches[t];
        const int which = (i + t) % 4;
        if (!(*predictor)->Predict({{others[which], values[which]}}, Gender::kMale).ok()) {
          ++mismatches[t];
        }
      }
    });
  }
  for (std::thread& thread : threads) thread.join();
  for (int m : mismatches) EXPECT_EQ(m, 0);
}

TEST_F(AnsurPredictor, LogSpaceVariantPredictsPositiveValues) {
  ConditionalGaussianOptions options;
  options.log_space = true;
  auto predictor = ConditionalGaussianPredictor::Fit(*survey_, options);
  ASSERT_TRUE(predictor.ok()) << predictor.status();
  EXPECT_EQ((*predictor)->name(), "conditional_gaussian_log");
  auto prediction = (*predictor)->Predict(kShopFour, Gender::kFemale);
  ASSERT_TRUE(prediction.ok()) << prediction.status();
  EXPECT_EQ(prediction->Find("stature")->value, 1650.0);
  auto linear = gaussian_->Predict(kShopFour, Gender::kFemale);
  ASSERT_TRUE(linear.ok());
  // Close to the linear model for an ordinary body.
  EXPECT_NEAR(prediction->Find("crotchheight")->value, linear->Find("crotchheight")->value, 10.0);
  EXPECT_NEAR(prediction->Find("crotchheight")->stddev, linear->Find("crotchheight")->stddev, 3.0);
}

}  // namespace
}  // namespace tryon::body
