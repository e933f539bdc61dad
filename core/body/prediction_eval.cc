#include "core/body/prediction_eval.h"

#include <cmath>
#include <limits>
#include <random>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/status_macros.h"

namespace tryon::body {

KnownSet DepthCameraKnownSet() {
  return {"a",
          "depth camera (paper): stature, shoulder/waist/hip breadths, arm and leg lengths",
          {"stature", "biacromialbreadth", "waistbreadth", "hipbreadth", "acromionradialelength",
           "radialestylionlength", "buttockkneelength", "tibialheight"}};
}

KnownSet StatureWeightKnownSet() { return {"b", "stature and weight", {"stature", "weightkg"}}; }

KnownSet ShopFourKnownSet() {
  return {"c",
          "a shop's four: stature, chest, waist and hip (buttock) girths",
          {"stature", "chestcircumference", "waistcircumference", "buttockcircumference"}};
}

std::vector<KnownSet> StandardKnownSets() {
  return {DepthCameraKnownSet(), StatureWeightKnownSet(), ShopFourKnownSet()};
}

const std::vector<BodyMeasurementColumn>& BodyAdaptationColumns() {
  static const std::vector<BodyMeasurementColumn> columns = {
      {"stature", "stature", ""},
      {"neck girth", "neckcircumference", "mid-neck, below the larynx"},
      {"neck base girth", "neckcircumferencebase", "the collar line"},
      {"chest / bust girth", "chestcircumference", "at the bust points (women), nipples (men)"},
      {"underbust girth", "", "no ANSUR II column; nearest is chestcircumference"},
      {"waist girth", "waistcircumference", "at the omphalion (navel)"},
      {"hip girth", "buttockcircumference", "at the maximum buttock protrusion"},
      {"thigh girth", "thighcircumference", "at the gluteal furrow"},
      {"knee girth", "lowerthighcircumference",
       "no knee girth in ANSUR II; the lower thigh is just above the knee"},
      {"calf girth", "calfcircumference", ""},
      {"ankle girth", "anklecircumference", "minimum girth above the malleoli"},
      {"upper arm girth", "bicepscircumferenceflexed",
       "the only upper-arm girth in ANSUR II (biceps flexed)"},
      {"wrist girth", "wristcircumference", ""},
      {"shoulder breadth", "biacromialbreadth", ""},
      {"upper arm length", "acromionradialelength", "acromion to radiale (elbow)"},
      {"forearm length", "radialestylionlength", "radiale to stylion (wrist)"},
      {"thigh length", "buttockkneelength",
       "seated, buttock to knee front; the standing segment is crotchheight - tibialheight"},
      {"calf length", "tibialheight",
       "floor to knee joint; the segment to the ankle is tibialheight - lateralmalleolusheight"},
      {"crotch height", "crotchheight", ""},
      {"weight", "weightkg", "kg"},
  };
  return columns;
}

std::vector<std::vector<int>> KFoldSplit(int n, int folds, uint64_t seed) {
  std::vector<int> order(std::max(n, 0));
  for (int i = 0; i < n; ++i) order[i] = i;
  std::mt19937_64 rng(seed);  // the engine's output sequence is fixed by the standard
  for (int i = n - 1; i > 0; --i) {
    const int j = static_cast<int>(rng() % static_cast<uint64_t>(i + 1));
    std::swap(order[i], order[j]);
  }
  std::vector<std::vector<int>> out(std::max(folds, 1));
  for (int i = 0; i < n; ++i) out[static_cast<size_t>(i) % out.size()].push_back(order[i]);
  return out;
}

double CrossValidationResult::Mae(const std::string& name) const {
  for (size_t j = 0; j < names.size(); ++j) {
    if (names[j] == name) return mae[static_cast<Eigen::Index>(j)];
  }
  return std::numeric_limits<double>::quiet_NaN();
}

absl::StatusOr<CrossValidationResult> CrossValidate(const SurveyTable& table,
                                                    const KnownSet& known_set,
                                                    const PredictorFactory& factory,
                                                    const CrossValidationOptions& options,
                                                    const util::CancelToken& cancel) {
  const int n = table.num_subjects();
  const int p = table.num_measurements();
  if (options.folds < 2 || n < options.folds) {
    return absl::InvalidArgumentError(absl::StrCat("cross-validation needs 2 <= folds (",
                                                   options.folds, ") <= subjects (", n, ")"));
  }
  std::vector<int> known_columns;
  for (const std::string& name : known_set.measurements) {
    const int c = table.ColumnIndex(name);
    if (c < 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("known set '", known_set.id, "': no survey column '", name, "'"));
    }
    known_columns.push_back(c);
  }

  CrossValidationResult result;
  result.known_set = known_set.id;
  result.gender = table.gender;
  result.folds = options.folds;
  result.num_subjects = n;
  result.names = table.columns;
  result.given.assign(p, false);
  for (int c : known_columns) result.given[c] = true;
  Eigen::VectorXd abs_sum = Eigen::VectorXd::Zero(p);
  Eigen::VectorXd sq_sum = Eigen::VectorXd::Zero(p);
  Eigen::VectorXd sd_sum = Eigen::VectorXd::Zero(p);
  Eigen::VectorXd mean_abs_sum = Eigen::VectorXd::Zero(p);
  Eigen::VectorXd segment_sum;

  const std::vector<std::vector<int>> folds = KFoldSplit(n, options.folds, options.seed);
  for (size_t f = 0; f < folds.size(); ++f) {
    RETURN_IF_ERROR(cancel.Check());
    std::vector<int> train_rows;
    for (size_t g = 0; g < folds.size(); ++g) {
      if (g != f) train_rows.insert(train_rows.end(), folds[g].begin(), folds[g].end());
    }
    std::vector<SurveyTable> train_tables;
    train_tables.push_back(table.SelectRows(train_rows));
    const Eigen::VectorXd train_mean = train_tables.front().values.colwise().mean().transpose();
    ASSIGN_OR_RETURN(AnthropometricSurvey train,
                     AnthropometricSurvey::Create(std::move(train_tables)));
    ASSIGN_OR_RETURN(std::unique_ptr<MeasurementPredictor> predictor, factory(train));
    if (predictor == nullptr) return absl::InternalError("predictor factory returned null");
    result.method = predictor->name();
    if (predictor->measurement_names() != table.columns) {
      return absl::InternalError("predictor measurement names differ from the survey columns");
    }

    int count = 0;
    for (int row : folds[f]) {
      if (++count % 256 == 0) RETURN_IF_ERROR(cancel.Check());
      MeasurementMap known;
      for (int c : known_columns) known[table.columns[c]] = table.values(row, c);
      ASSIGN_OR_RETURN(Prediction prediction, predictor->Predict(known, table.gender));
      for (int j = 0; j < p; ++j) {
        const double error = prediction.measurements[j].value - table.values(row, j);
        abs_sum[j] += std::abs(error);
        sq_sum[j] += error * error;
        sd_sum[j] += prediction.measurements[j].stddev;
        mean_abs_sum[j] += std::abs(train_mean[j] - table.values(row, j));
      }
      const std::vector<HeightSegment> segments = HeightChainSegments(prediction);
      if (!segments.empty()) {
        if (result.segment_names.empty()) {
          for (const HeightSegment& s : segments) result.segment_names.push_back(s.name);
          segment_sum = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(segments.size()));
          result.segment_min = Eigen::VectorXd::Constant(static_cast<Eigen::Index>(segments.size()),
                                                         std::numeric_limits<double>::infinity());
        }
        double below_actual = 0.0;
        for (size_t i = 0; i < segments.size(); ++i) {
          const int c = table.ColumnIndex(segments[i].upper);
          const double actual = table.values(row, c) - below_actual;
          below_actual = table.values(row, c);
          const Eigen::Index s = static_cast<Eigen::Index>(i);
          segment_sum[s] += std::abs(segments[i].length - actual);
          result.segment_min[s] = std::min(result.segment_min[s], segments[i].length);
        }
      }
    }
  }
  result.mae = abs_sum / n;
  result.rmse = (sq_sum / n).cwiseSqrt();
  result.mean_stddev = sd_sum / n;
  result.mae_mean_only = mean_abs_sum / n;
  if (segment_sum.size() > 0) result.segment_mae = segment_sum / n;
  double total = 0.0, total_mean_only = 0.0;
  int counted = 0;
  for (int j = 0; j < p; ++j) {
    if (result.given[j] || MeasurementUnit(table.columns[j]) != "mm") continue;
    total += result.mae[j];
    total_mean_only += result.mae_mean_only[j];
    ++counted;
  }
  if (counted > 0) {
    result.mean_mae_mm = total / counted;
    result.mean_mae_mean_only_mm = total_mean_only / counted;
  }
  return result;
}

std::string ShortMethodName(const std::string& method) {
  if (method == "conditional_gaussian") return "gauss";
  if (method == "conditional_gaussian_log") return "gauss-log";
  if (method == "correlation_svd") return "svd";
  if (method == "correlation_svd_raw") return "svd-raw";
  return method;
}

std::string FormatMaeTable(const std::vector<const CrossValidationResult*>& results,
                           const std::vector<std::string>& rows,
                           const std::vector<std::string>& labels) {
  std::string out = "| measurement |";
  std::string rule = "|---|";
  for (const CrossValidationResult* r : results) {
    absl::StrAppend(&out, " ", r->known_set, ":", ShortMethodName(r->method), " |");
    absl::StrAppend(&rule, "---:|");
  }
  absl::StrAppend(&out, "\n", rule, "\n");
  for (size_t row = 0; row < rows.size(); ++row) {
    const std::string& name = rows[row];
    if (row < labels.size()) {
      absl::StrAppend(&out, "| ", labels[row], " (`", name, "`) |");
    } else {
      absl::StrAppend(&out, "| ", name, " |");
    }
    for (const CrossValidationResult* r : results) {
      int j = -1;
      for (size_t c = 0; c < r->names.size(); ++c) {
        if (r->names[c] == name) j = static_cast<int>(c);
      }
      if (j < 0) {
        absl::StrAppend(&out, " - |");
      } else if (r->given[j]) {
        absl::StrAppend(&out, " given |");
      } else {
        absl::StrAppend(&out, absl::StrFormat(" %.1f |", r->mae[j]));
      }
    }
    absl::StrAppend(&out, "\n");
  }
  absl::StrAppend(&out, "| **mean (mm columns)** |");
  for (const CrossValidationResult* r : results) {
    absl::StrAppend(&out, absl::StrFormat(" **%.2f** |", r->mean_mae_mm));
  }
  absl::StrAppend(&out, "\n");
  return out;
}

}  // namespace tryon::body
