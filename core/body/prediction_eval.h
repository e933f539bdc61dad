#pragma once
// K-fold cross-validation of measurement predictors on the ANSUR II survey: the subjects of one
// gender are shuffled deterministically (mt19937_64 with a fixed seed, our own Fisher-Yates so the
// folds are the same with every standard library), split into k folds, and each fold is predicted
// by a predictor fitted on the other k - 1 from the fold's values of a known set. Errors are
// absolute differences in the survey's units (mm; kg for weightkg).

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "core/body/anthropometric_survey.h"
#include "core/body/measurement_predictor.h"
#include "core/util/cancel_token.h"

namespace tryon::body {

struct KnownSet {
  std::string id;           // "a", "b", "c"
  std::string description;  // one line
  std::vector<std::string> measurements;
};

// (a) the paper's depth-camera subset: stature, shoulder breadth (biacromialbreadth), waist
//     breadth (waistbreadth), hip breadth (hipbreadth), upper-arm length (acromionradialelength),
//     forearm length (radialestylionlength), thigh length (buttockkneelength) and calf length
//     (tibialheight: floor to the knee joint line; ANSUR II has no knee-to-ankle column).
KnownSet DepthCameraKnownSet();
// (b) stature + weightkg.
KnownSet StatureWeightKnownSet();
// (c) a shop's usual four: stature, chestcircumference, waistcircumference, buttockcircumference.
KnownSet ShopFourKnownSet();
// {a, b, c}.
std::vector<KnownSet> StandardKnownSets();

// The measurements the body adaptation (issue 6, item 2) uses, each with the ANSUR II column it
// maps to; `column` is empty where ANSUR II has none (underbust).
struct BodyMeasurementColumn {
  std::string measurement;  // e.g. "hip girth"
  std::string column;       // e.g. "buttockcircumference"
  std::string note;         // why this column, when it is not obvious
};
const std::vector<BodyMeasurementColumn>& BodyAdaptationColumns();

// Fits a predictor on a training survey (a single-gender survey in cross-validation).
using PredictorFactory = std::function<absl::StatusOr<std::unique_ptr<MeasurementPredictor>>(
    const AnthropometricSurvey& train)>;

struct CrossValidationOptions {
  int folds = 5;
  uint64_t seed = 20120601;  // fixed: the tables in docs/BODY_PREDICTION.md use it
};

// The k folds of [0, n): a deterministic permutation cut into k nearly equal parts.
std::vector<std::vector<int>> KFoldSplit(int n, int folds, uint64_t seed);

struct CrossValidationResult {
  std::string method;     // the predictor's name()
  std::string known_set;  // KnownSet::id
  Gender gender = Gender::kFemale;
  int folds = 0;
  int num_subjects = 0;
  std::vector<std::string> names;  // survey measurement order
  std::vector<bool> given;         // measurement is in the known set (its error is 0)
  Eigen::VectorXd mae;             // per measurement
  Eigen::VectorXd rmse;
  Eigen::VectorXd mean_stddev;    // mean predicted uncertainty, to compare with rmse
  Eigen::VectorXd mae_mean_only;  // the error of predicting the training mean, for scale
  // Mean of `mae` over the predicted (not given) millimetre measurements (weightkg excluded).
  double mean_mae_mm = 0.0;
  double mean_mae_mean_only_mm = 0.0;  // the same for the training-mean prediction
  // Height-chain segments (HeightChainSegments names): MAE of each segment's length, and the
  // shortest predicted length of each over all predictions.
  std::vector<std::string> segment_names;
  Eigen::VectorXd segment_mae;
  Eigen::VectorXd segment_min;

  // MAE of a measurement; NaN if unknown.
  double Mae(const std::string& name) const;
};

// Cross-validates one predictor on one gender's table for one known set. INVALID_ARGUMENT if a
// known name is not a survey column or the table has fewer subjects than folds; CANCELLED /
// DEADLINE_EXCEEDED from `cancel`; errors of the factory or of Predict are returned as they are.
absl::StatusOr<CrossValidationResult> CrossValidate(
    const SurveyTable& table, const KnownSet& known_set, const PredictorFactory& factory,
    const CrossValidationOptions& options = {},
    const util::CancelToken& cancel = util::NeverCancelled());

// "gauss", "gauss-log", "svd", "svd-raw" for the predictors' names (others unchanged).
std::string ShortMethodName(const std::string& method);

// Markdown table: one row per `rows` entry (survey column names), one column per result (its
// header "set:ShortMethodName(method)"), values the MAE with one decimal ("given" for a known
// measurement), then a final row with mean_mae_mm. With `labels` (one per row) the first column
// reads "label (`column`)".
std::string FormatMaeTable(const std::vector<const CrossValidationResult*>& results,
                           const std::vector<std::string>& rows,
                           const std::vector<std::string>& labels = {});

}  // namespace tryon::body
