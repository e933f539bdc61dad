// Cross-validated accuracy of the measurement predictors on ANSUR II (5 folds, fixed seed). The
// test prints the tables that docs/BODY_PREDICTION.md reports; run it with
//   ./tryon_core_tests --gtest_filter='*PredictionEval*'
// and copy its output there when the predictors change.

#include "core/body/prediction_eval.h"

#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "tests/shared_data_fixtures.h"
#include "tests/test_data.h"

namespace tryon::body {
namespace {

TEST(PredictionEvalSplit, FoldsPartitionTheSubjectsDeterministically) {
  const auto folds = KFoldSplit(23, 5, 7);
  ASSERT_EQ(folds.size(), 5u);
  std::vector<int> seen(23, 0);
  for (const auto& fold : folds) {
    EXPECT_GE(fold.size(), 4u);
    EXPECT_LE(fold.size(), 5u);
    for (int i : fold) ++seen[i];
  }
  for (int count : seen) EXPECT_EQ(count, 1);
  EXPECT_EQ(KFoldSplit(23, 5, 7), folds);
  EXPECT_NE(KFoldSplit(23, 5, 8), folds);
}

TEST(PredictionEvalSets, KnownSetsNameSurveyColumns) {
  for (const KnownSet& set : StandardKnownSets()) {
    for (const std::string& name : set.measurements) EXPECT_TRUE(IsAnsurMeasurement(name)) << name;
  }
  for (const BodyMeasurementColumn& m : BodyAdaptationColumns()) {
    if (!m.column.empty()) {
      EXPECT_TRUE(IsAnsurMeasurement(m.column)) << m.column;
    }
  }
  EXPECT_EQ(DepthCameraKnownSet().measurements.size(), 8u);
}

struct Method {
  std::string label;
  PredictorFactory factory;
};

// A fitted predictor (or its error) as the base type the cross-validation takes.
template <typename T>
absl::StatusOr<std::unique_ptr<MeasurementPredictor>> AsPredictor(
    absl::StatusOr<std::unique_ptr<T>> fitted) {
  if (!fitted.ok()) return fitted.status();
  return std::unique_ptr<MeasurementPredictor>(std::move(*fitted));
}

std::vector<Method> Methods() {
  return {
      {"gaussian",
       [](const AnthropometricSurvey& s) -> absl::StatusOr<std::unique_ptr<MeasurementPredictor>> {
         return AsPredictor(ConditionalGaussianPredictor::Fit(s));
       }},
      {"gaussian_log",
       [](const AnthropometricSurvey& s) -> absl::StatusOr<std::unique_ptr<MeasurementPredictor>> {
         ConditionalGaussianOptions options;
         options.log_space = true;
         return AsPredictor(ConditionalGaussianPredictor::Fit(s, options));
       }},
      {"svd",
       [](const AnthropometricSurvey& s) -> absl::StatusOr<std::unique_ptr<MeasurementPredictor>> {
         return AsPredictor(CorrelationSvdPredictor::Fit(s));
       }},
      {"svd_raw",
       [](const AnthropometricSurvey& s) -> absl::StatusOr<std::unique_ptr<MeasurementPredictor>> {
         CorrelationSvdOptions options;
         options.standardize = false;
         return AsPredictor(CorrelationSvdPredictor::Fit(s, options));
       }},
  };
}

// All results, computed once: key gender/set/method label.
class PredictionEval : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    survey_ = tryon::testing::SharedAnsurSurvey();
    if (survey_ == nullptr) return;
    results_ = new std::map<std::string, CrossValidationResult>();
    for (Gender gender : {Gender::kFemale, Gender::kMale}) {
      for (const KnownSet& set : StandardKnownSets()) {
        for (const Method& method : Methods()) {
          auto result = CrossValidate(survey_->table(gender), set, method.factory);
          ASSERT_TRUE(result.ok()) << result.status();
          (*results_)[Key(gender, set.id, method.label)] = *std::move(result);
        }
      }
    }
  }
  static void TearDownTestSuite() {
    delete results_;
    results_ = nullptr;
    survey_ = nullptr;
  }
  void SetUp() override {
    TRYON_REQUIRE_DATA("ansur2/ANSUR_II_FEMALE_train.csv");
    TRYON_REQUIRE_DATA("ansur2/ANSUR_II_MALE_train.csv");
    ASSERT_NE(results_, nullptr);
  }
  static std::string Key(Gender gender, const std::string& set, const std::string& method) {
    return absl::StrCat(GenderName(gender), "/", set, "/", method);
  }
  static const CrossValidationResult& Get(Gender gender, const std::string& set,
                                          const std::string& method) {
    return results_->at(Key(gender, set, method));
  }

  static inline const AnthropometricSurvey* survey_ = nullptr;
  static std::map<std::string, CrossValidationResult>* results_;
};
std::map<std::string, CrossValidationResult>* PredictionEval::results_ = nullptr;

TEST_F(PredictionEval, PrintsTheTables) {
  std::vector<std::string> body_rows, body_labels;
  for (const BodyMeasurementColumn& m : BodyAdaptationColumns()) {
    if (m.column.empty()) continue;
    body_rows.push_back(m.column);
    body_labels.push_back(m.measurement);
  }
  std::string out;
  absl::StrAppend(
      &out, "\n## Summary: mean MAE (mm) over the predicted mm measurements\n\n",
      "| gender | set | gaussian | gaussian_log | svd (paper) | svd_raw | mean only |\n",
      "|---|---|---:|---:|---:|---:|---:|\n");
  for (Gender gender : {Gender::kFemale, Gender::kMale}) {
    for (const KnownSet& set : StandardKnownSets()) {
      absl::StrAppend(&out, "| ", GenderName(gender), " | ", set.id, " |");
      for (const char* method : {"gaussian", "gaussian_log", "svd", "svd_raw"}) {
        absl::StrAppend(&out, absl::StrFormat(" %.2f |", Get(gender, set.id, method).mean_mae_mm));
      }
      absl::StrAppend(&out, absl::StrFormat(" %.2f |\n",
                                            Get(gender, set.id, "gaussian").mean_mae_mean_only_mm));
    }
  }
  for (Gender gender : {Gender::kFemale, Gender::kMale}) {
    std::vector<const CrossValidationResult*> columns;
    for (const KnownSet& set : StandardKnownSets()) {
      for (const char* method : {"svd", "gaussian", "gaussian_log"}) {
        columns.push_back(&Get(gender, set.id, method));
      }
    }
    absl::StrAppend(&out, "\n## ", GenderName(gender),
                    ": body-adaptation measurements, MAE (mm; weightkg in kg)\n\n",
                    FormatMaeTable(columns, body_rows, body_labels));
    // Height-chain segments and the constraint residual.
    absl::StrAppend(&out, "\n### ", GenderName(gender), ": height-chain segments, MAE (mm)\n\n");
    absl::StrAppend(&out, "| segment |");
    for (const CrossValidationResult* r : columns) {
      absl::StrAppend(&out, " ", r->known_set, ":", ShortMethodName(r->method), " |");
    }
    absl::StrAppend(&out, "\n|---|");
    for (size_t i = 0; i < columns.size(); ++i) absl::StrAppend(&out, "---:|");
    absl::StrAppend(&out, "\n");
    for (size_t i = 0; i < columns.front()->segment_names.size(); ++i) {
      absl::StrAppend(&out, "| ", columns.front()->segment_names[i], " |");
      for (const CrossValidationResult* r : columns) {
        absl::StrAppend(&out, absl::StrFormat(" %.1f |", r->segment_mae[i]));
      }
      absl::StrAppend(&out, "\n");
    }
    absl::StrAppend(&out, "\nShortest predicted segment (mm):\n\n| segment |");
    for (const CrossValidationResult* r : columns) {
      absl::StrAppend(&out, " ", r->known_set, ":", ShortMethodName(r->method), " |");
    }
    absl::StrAppend(&out, "\n|---|");
    for (size_t i = 0; i < columns.size(); ++i) absl::StrAppend(&out, "---:|");
    absl::StrAppend(&out, "\n");
    for (size_t i = 0; i < columns.front()->segment_names.size(); ++i) {
      absl::StrAppend(&out, "| ", columns.front()->segment_names[i], " |");
      for (const CrossValidationResult* r : columns) {
        absl::StrAppend(&out, absl::StrFormat(" %.0f |", r->segment_min[i]));
      }
      absl::StrAppend(&out, "\n");
    }
    // Calibration of the conditional SD.
    absl::StrAppend(&out, "\n### ", GenderName(gender),
                    ": calibration, mean reported stddev / RMSE over predicted mm columns\n\n");
    for (const KnownSet& set : StandardKnownSets()) {
      for (const char* method : {"gaussian", "gaussian_log", "svd"}) {
        const CrossValidationResult& r = Get(gender, set.id, method);
        double ratio = 0.0;
        int n = 0;
        for (size_t j = 0; j < r.names.size(); ++j) {
          if (r.given[j] || MeasurementUnit(r.names[j]) != "mm") continue;
          ratio += r.mean_stddev[j] / r.rmse[j];
          ++n;
        }
        absl::StrAppend(&out, absl::StrFormat("- set %s, %s: %.3f\n", set.id, method, ratio / n));
      }
    }
  }
  // Every measurement.
  for (Gender gender : {Gender::kFemale, Gender::kMale}) {
    std::vector<const CrossValidationResult*> columns;
    for (const KnownSet& set : StandardKnownSets()) {
      for (const char* method : {"svd", "gaussian"})
        columns.push_back(&Get(gender, set.id, method));
    }
    absl::StrAppend(&out, "\n## ", GenderName(gender), ": every measurement, MAE\n\n",
                    FormatMaeTable(columns, survey_->measurement_names()));
  }
  std::printf("%s\n", out.c_str());
}

TEST_F(PredictionEval, GaussianBeatsOrTiesThePaperMethod) {
  for (Gender gender : {Gender::kFemale, Gender::kMale}) {
    for (const char* set : {"a", "b", "c"}) {
      const double gaussian = Get(gender, set, "gaussian").mean_mae_mm;
      const double svd = Get(gender, set, "svd").mean_mae_mm;
      const double svd_raw = Get(gender, set, "svd_raw").mean_mae_mm;
      EXPECT_LE(gaussian, svd + 1e-9) << GenderName(gender) << " set " << set;
      EXPECT_LE(gaussian, svd_raw + 1e-9) << GenderName(gender) << " set " << set;
      // Knowing something helps: better than predicting the training mean.
      EXPECT_LT(gaussian, Get(gender, set, "gaussian").mean_mae_mean_only_mm);
    }
  }
}

TEST_F(PredictionEval, StatureGivenPredictsCrotchHeightNearTheNormalTheoryBound) {
  // With stature known, the best linear predictor of crotch height has residual SD
  // sigma * sqrt(1 - rho^2), so for normal errors MAE = sqrt(2 / pi) * sigma * sqrt(1 - rho^2)
  // (computed here on the whole survey). Cross-validation on real (not exactly normal) data may
  // exceed it slightly; 10% allows for that and for the fold-to-fold refit noise (~1%). It must
  // also be well under the no-information error (MAE of predicting the mean): the ratio is
  // sqrt(1 - rho^2) ~ 0.53 in theory, 0.6 allows for the same slack.
  for (Gender gender : {Gender::kFemale, Gender::kMale}) {
    const SurveyTable& table = survey_->table(gender);
    const Eigen::VectorXd stature = table.values.col(table.ColumnIndex("stature"));
    const Eigen::VectorXd crotch = table.values.col(table.ColumnIndex("crotchheight"));
    const Eigen::VectorXd a = stature.array() - stature.mean();
    const Eigen::VectorXd b = crotch.array() - crotch.mean();
    const double rho = a.dot(b) / std::sqrt(a.squaredNorm() * b.squaredNorm());
    const double sigma = std::sqrt(b.squaredNorm() / (b.size() - 1));
    const double bound = std::sqrt(2.0 / M_PI) * sigma * std::sqrt(1.0 - rho * rho);
    const CrossValidationResult& r = Get(gender, "b", "gaussian");
    const double mae = r.Mae("crotchheight");
    std::printf(
        "%s: crotchheight | stature+weight: CV MAE %.2f mm, normal-theory %.2f mm "
        "(rho %.3f, sigma %.1f), mean-only %.2f mm\n",
        GenderName(gender).c_str(), mae, bound, rho, sigma,
        r.mae_mean_only[table.ColumnIndex("crotchheight")]);
    EXPECT_LT(mae, 1.10 * bound) << GenderName(gender);
    EXPECT_LT(mae, 0.6 * r.mae_mean_only[table.ColumnIndex("crotchheight")]);
    // Given values are reproduced exactly: zero error.
    EXPECT_EQ(r.Mae("stature"), 0.0);
    EXPECT_EQ(r.Mae("weightkg"), 0.0);
  }
}

TEST_F(PredictionEval, HeightChainSegmentsArePositiveInEveryPrediction) {
  for (const auto& [key, result] : *results_) {
    ASSERT_EQ(result.segment_names.size(), 6u) << key;
    EXPECT_GT(result.segment_min.minCoeff(), 0.0) << key;
  }
}

TEST_F(PredictionEval, RejectsUnknownKnownSetColumns) {
  const KnownSet bad{"x", "bad", {"stature", "not_a_column"}};
  auto result = CrossValidate(survey_->table(Gender::kFemale), bad, Methods().front().factory);
  EXPECT_EQ(result.status().code(), absl::StatusCode::kInvalidArgument);
  jobs::CancelToken cancelled;
  cancelled.Cancel();
  result = CrossValidate(survey_->table(Gender::kFemale), StatureWeightKnownSet(),
                         Methods().front().factory, {}, cancelled);
  EXPECT_EQ(result.status().code(), absl::StatusCode::kCancelled);
}

}  // namespace
}  // namespace tryon::body
