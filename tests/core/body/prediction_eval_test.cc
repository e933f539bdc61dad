// Cross-validated accuracy of the measurement predictors on ANSUR II (5 folds, fixed seed), and
// docs/BODY_PREDICTION.md's tables checked against it cell by cell: when the predictors change,
// the docs must be updated (the failure names each row that moved).

#include "core/body/prediction_eval.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_replace.h"
#include "absl/strings/str_split.h"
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

// docs/BODY_PREDICTION.md's tables, read back: the first table after a heading (a line that
// starts with `heading`), each row by its first cell, cells trimmed and bold marks dropped.
using DocTable = std::map<std::string, std::vector<std::string>>;

DocTable ReadDocTable(const std::string& doc, const std::string& heading) {
  DocTable table;
  std::istringstream in(doc);
  std::string line;
  bool after_heading = false, header = true;
  while (std::getline(in, line)) {
    if (!after_heading) {
      after_heading = line.rfind(heading, 0) == 0;
      continue;
    }
    if (line.rfind("|", 0) != 0) {
      if (!table.empty()) break;  // the table ended
      continue;
    }
    std::vector<std::string> cells = absl::StrSplit(line, '|');
    std::vector<std::string> clean;
    for (size_t i = 1; i + 1 < cells.size(); ++i) {
      std::string cell = absl::StrReplaceAll(cells[i], {{"**", ""}});
      clean.push_back(std::string(absl::StripAsciiWhitespace(cell)));
    }
    if (clean.empty() || clean[0].rfind("---", 0) == 0) continue;
    if (std::exchange(header, false)) continue;  // the column titles
    const std::string key = clean[0] == "female" || clean[0] == "male"
                                ? clean[0] + " " + clean[1]  // the summary: gender and set
                                : clean[0];
    table[key] = std::vector<std::string>(clean.begin() + (key == clean[0] ? 1 : 2), clean.end());
  }
  return table;
}

std::string ReadDoc() {
  std::ifstream in(std::string(TRYON_SOURCE_DIR) + "/docs/BODY_PREDICTION.md");
  EXPECT_TRUE(in.good()) << "docs/BODY_PREDICTION.md not found under " << TRYON_SOURCE_DIR;
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// The cross-validation tables of docs/BODY_PREDICTION.md are what the code computes, cell by
// cell at the precision printed there: a predictor change that moves a figure fails here until
// the docs say so. (The docs print two of the three methods in the segment table.)
TEST_F(PredictionEval, TheDocsTablesAreWhatTheCodeComputes) {
  const std::string doc = ReadDoc();
  ASSERT_FALSE(doc.empty());
  auto expect_row = [](const DocTable& table, const std::string& key,
                       const std::vector<std::string>& expected, const std::string& where) {
    auto it = table.find(key);
    if (it == table.end()) {
      ADD_FAILURE() << where << ": no row '" << key << "' in docs/BODY_PREDICTION.md";
      return;
    }
    EXPECT_EQ(it->second, expected) << where << ", row '" << key << "'";
  };
  const DocTable summary = ReadDocTable(doc, "### Summary: mean MAE (mm)");
  EXPECT_EQ(summary.size(), 6u);
  for (Gender gender : {Gender::kFemale, Gender::kMale}) {
    for (const KnownSet& set : StandardKnownSets()) {
      std::vector<std::string> cells;
      for (const char* method : {"gaussian", "gaussian_log", "svd", "svd_raw"}) {
        cells.push_back(absl::StrFormat("%.2f", Get(gender, set.id, method).mean_mae_mm));
      }
      cells.push_back(
          absl::StrFormat("%.2f", Get(gender, set.id, "gaussian").mean_mae_mean_only_mm));
      expect_row(summary, GenderName(gender) + " " + set.id, cells, "summary");
    }
  }
  for (Gender gender : {Gender::kFemale, Gender::kMale}) {
    std::string title = GenderName(gender);
    title[0] = static_cast<char>(std::toupper(title[0]));
    const DocTable body = ReadDocTable(doc, "### " + title + ": body-adaptation measurements, MAE");
    std::vector<const CrossValidationResult*> columns;
    for (const KnownSet& set : StandardKnownSets()) {
      for (const char* method : {"svd", "gaussian", "gaussian_log"}) {
        columns.push_back(&Get(gender, set.id, method));
      }
    }
    int rows = 0;
    for (const BodyMeasurementColumn& m : BodyAdaptationColumns()) {
      if (m.column.empty()) continue;
      std::vector<std::string> cells;
      for (const CrossValidationResult* r : columns) {
        const auto at = std::find(r->names.begin(), r->names.end(), m.column);
        ASSERT_NE(at, r->names.end()) << m.column;
        const size_t j = at - r->names.begin();
        cells.push_back(r->given[j] ? "given" : absl::StrFormat("%.1f", r->mae[j]));
      }
      // The docs name the row "label (`column`)", weight with its unit.
      std::string key = absl::StrCat(m.measurement, " (`", m.column, "`)");
      if (m.column == "weightkg") key = absl::StrCat(m.measurement, " (`weightkg`, kg)");
      expect_row(body, key, cells, title + " body-adaptation table");
      ++rows;
    }
    std::vector<std::string> means;
    for (const CrossValidationResult* r : columns) {
      means.push_back(absl::StrFormat("%.2f", r->mean_mae_mm));
    }
    expect_row(body, "mean (all predicted mm columns)", means, title + " body-adaptation table");
    EXPECT_EQ(static_cast<int>(body.size()), rows + 1) << title;

    const DocTable segments = ReadDocTable(doc, title + " height-chain segments, MAE (mm)");
    const std::vector<const CrossValidationResult*> pairs = {
        &Get(gender, "a", "svd"), &Get(gender, "a", "gaussian"),
        &Get(gender, "b", "svd"), &Get(gender, "b", "gaussian"),
        &Get(gender, "c", "svd"), &Get(gender, "c", "gaussian")};
    const CrossValidationResult& any = *pairs.front();
    EXPECT_EQ(segments.size(), any.segment_names.size()) << title;
    for (size_t i = 0; i < any.segment_names.size(); ++i) {
      std::vector<std::string> cells;
      for (const CrossValidationResult* r : pairs) {
        cells.push_back(absl::StrFormat("%.1f", r->segment_mae[i]));
      }
      for (size_t k = 0; k < pairs.size(); k += 2) {
        cells.push_back(
            absl::StrFormat("%.0f / %.0f", pairs[k]->segment_min[i], pairs[k + 1]->segment_min[i]));
      }
      expect_row(segments, any.segment_names[i], cells, title + " segment table");
    }
  }
  // "The mean reported stddev divided by the CV RMSE, over the predicted mm columns, is
  // 0.996-1.003 for every set, gender and method."
  for (Gender gender : {Gender::kFemale, Gender::kMale}) {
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
        EXPECT_GE(ratio / n, 0.9955) << GenderName(gender) << " " << set.id << " " << method;
        EXPECT_LE(ratio / n, 1.0035) << GenderName(gender) << " " << set.id << " " << method;
      }
    }
  }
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
  util::CancelToken cancelled;
  cancelled.Cancel();
  result = CrossValidate(survey_->table(Gender::kFemale), StatureWeightKnownSet(),
                         Methods().front().factory, {}, cancelled);
  EXPECT_EQ(result.status().code(), absl::StatusCode::kCancelled);
}

}  // namespace
}  // namespace tryon::body
