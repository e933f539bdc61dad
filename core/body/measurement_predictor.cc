#include "core/body/measurement_predictor.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include <Eigen/Cholesky>
#include <Eigen/SVD>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"

namespace tryon::body {

namespace {

// Plausible input range: the survey range widened on each side by 8 SD, but never below half the
// minimum or above twice the maximum.
constexpr double kRangeSdMargin = 8.0;
// A chain segment may not be shorter than this fraction of the survey's shortest one.
constexpr double kMinSegmentFraction = 0.5;

std::string ToLower(std::string_view text) {
  std::string out(text);
  for (char& c : out) {
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  }
  return out;
}

int EditDistance(std::string_view a, std::string_view b) {
  std::vector<int> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = static_cast<int>(j);
  for (size_t i = 1; i <= a.size(); ++i) {
    int diagonal = row[0];
    row[0] = static_cast<int>(i);
    for (size_t j = 1; j <= b.size(); ++j) {
      const int above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = above;
    }
  }
  return row[b.size()];
}

bool ValidGender(Gender gender) {
  const int g = static_cast<int>(gender);
  return g >= 0 && g < kNumGenders;
}

// Non-decreasing least-squares fit (pool-adjacent-violators, equal weights).
std::vector<double> IsotonicRegression(const std::vector<double>& targets) {
  struct Block {
    double sum;
    int count;
    double mean() const { return sum / count; }
  };
  std::vector<Block> blocks;
  for (double t : targets) {
    blocks.push_back({t, 1});
    while (blocks.size() >= 2 && blocks[blocks.size() - 2].mean() > blocks.back().mean()) {
      blocks[blocks.size() - 2].sum += blocks.back().sum;
      blocks[blocks.size() - 2].count += blocks.back().count;
      blocks.pop_back();
    }
  }
  std::vector<double> out;
  out.reserve(targets.size());
  for (const Block& b : blocks) out.insert(out.end(), b.count, b.mean());
  return out;
}

std::string FormatValue(double value) { return absl::StrFormat("%.6g", value); }

}  // namespace

const std::string& SourceName(MeasurementSource source) {
  static const std::string given = "given", predicted = "predicted";
  return source == MeasurementSource::kGiven ? given : predicted;
}

const PredictedMeasurement* Prediction::Find(std::string_view name) const {
  for (const PredictedMeasurement& m : measurements) {
    if (m.name == name) return &m;
  }
  return nullptr;
}

const std::vector<std::string>& HeightChainColumns() {
  static const std::vector<std::string> columns = {"lateralmalleolusheight", "tibialheight",
                                                   "crotchheight",           "waistheightomphalion",
                                                   "cervicaleheight",        "stature"};
  return columns;
}

std::vector<HeightSegment> HeightChainSegments(const Prediction& prediction) {
  static const std::vector<std::string> segment_names = {"foot",        "calf",        "thigh",
                                                         "under trunk", "upper trunk", "head+neck"};
  const std::vector<std::string>& columns = HeightChainColumns();
  std::vector<HeightSegment> segments;
  double below = 0.0;
  std::string lower;
  for (size_t i = 0; i < columns.size(); ++i) {
    const PredictedMeasurement* m = prediction.Find(columns[i]);
    if (m == nullptr) return {};
    segments.push_back({segment_names[i], lower, columns[i], m->value - below});
    below = m->value;
    lower = columns[i];
  }
  return segments;
}

absl::Status ProjectOntoHeightChain(std::vector<double>& heights, const std::vector<bool>& given,
                                    const std::vector<double>& min_segment) {
  const int m = static_cast<int>(heights.size());
  if (given.size() != heights.size() || min_segment.size() != heights.size()) {
    return absl::InvalidArgumentError("height chain: heights, given and minima differ in size");
  }
  double below = 0.0;
  for (int i = 0; i < m; ++i) {
    if (!given[i]) continue;
    if (!(heights[i] > below)) {
      return absl::InvalidArgumentError(
          absl::StrCat("height chain: given height ", i, " (", FormatValue(heights[i]),
                       ") is not above the one below it (", FormatValue(below), ")"));
    }
    below = heights[i];
  }
  // Gaps between consecutive anchors: the floor (position -1, height 0) and the given heights.
  // In a gap, with c[i] the minima accumulated from its lower anchor, g[i] = h[i] - c[i] must be
  // non-decreasing, >= the lower anchor and (when there is an upper anchor at hi) <= h[hi] - c[hi]:
  // a bounded isotonic regression, whose solution is the clipped unbounded one.
  int lo = -1;
  double lo_value = 0.0;
  for (int hi = 0; hi <= m; ++hi) {
    if (hi < m && !given[hi]) continue;
    const int first = lo + 1;  // free positions first..hi-1
    if (hi > first) {
      std::vector<double> mins;
      for (int i = first; i <= std::min(hi, m - 1); ++i) mins.push_back(min_segment[i]);
      double upper = std::numeric_limits<double>::infinity();
      if (hi < m) {
        double total = 0.0;
        for (double v : mins) total += v;
        const double room = heights[hi] - lo_value;  // > 0, checked above
        if (total > room) {
          for (double& v : mins) v *= room / total;
          total = room;
        }
        upper = heights[hi] - total;
      }
      std::vector<double> cumulative, targets;
      double c = 0.0;
      for (int i = first; i < hi; ++i) {
        c += mins[i - first];
        cumulative.push_back(c);
        targets.push_back(heights[i] - c);
      }
      const std::vector<double> fitted = IsotonicRegression(targets);
      for (int i = first; i < hi; ++i) {
        heights[i] = std::clamp(fitted[i - first], lo_value, std::max(lo_value, upper)) +
                     cumulative[i - first];
      }
    }
    if (hi < m) {
      lo = hi;
      lo_value = heights[hi];
    }
  }
  return absl::OkStatus();
}

// ---------------------------------------------------------------------------------------------
// MeasurementPredictor

absl::StatusOr<std::vector<MeasurementPredictor::GenderStats>> MeasurementPredictor::ComputeStats(
    const AnthropometricSurvey& survey) {
  const int p = survey.num_measurements();
  if (p == 0) return absl::InvalidArgumentError("the survey has no measurement columns");
  std::vector<int> chain;
  for (const std::string& name : HeightChainColumns()) {
    const int index = survey.MeasurementIndex(name);
    if (index >= 0) chain.push_back(index);
  }
  if (survey.MeasurementIndex("stature") < 0 || chain.size() < 2) chain.clear();

  std::vector<GenderStats> all(kNumGenders);
  for (int g = 0; g < kNumGenders; ++g) {
    const Gender gender = static_cast<Gender>(g);
    if (!survey.has(gender)) continue;
    const Eigen::MatrixXd& x = survey.table(gender).values;
    const int n = static_cast<int>(x.rows());
    if (n < 3) {
      return absl::FailedPreconditionError(
          absl::StrCat("the ", GenderName(gender), " survey has ", n,
                       " subjects; at least 3 are needed to fit a predictor"));
    }
    GenderStats& s = all[g];
    s.present = true;
    s.num_subjects = n;
    s.mean = x.colwise().mean().transpose();
    const Eigen::MatrixXd centered = x.rowwise() - s.mean.transpose();
    s.covariance = (centered.transpose() * centered) / static_cast<double>(n - 1);
    s.stddev = s.covariance.diagonal().cwiseSqrt();
    s.min = x.colwise().minCoeff().transpose();
    s.max = x.colwise().maxCoeff().transpose();
    s.range_min.resize(p);
    s.range_max.resize(p);
    for (int j = 0; j < p; ++j) {
      if (!(s.stddev[j] > 0.0)) {
        return absl::FailedPreconditionError(
            absl::StrCat("measurement '", survey.measurement_names()[j], "' does not vary in the ",
                         GenderName(gender), " survey"));
      }
      s.range_min[j] = std::max(0.5 * s.min[j], s.min[j] - kRangeSdMargin * s.stddev[j]);
      s.range_max[j] = std::min(2.0 * s.max[j], s.max[j] + kRangeSdMargin * s.stddev[j]);
    }
    s.chain_min_segment = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(chain.size()));
    for (size_t c = 0; c < chain.size(); ++c) {
      double shortest = std::numeric_limits<double>::infinity();
      for (int r = 0; r < n; ++r) {
        const double below = c == 0 ? 0.0 : x(r, chain[c - 1]);
        shortest = std::min(shortest, x(r, chain[c]) - below);
      }
      s.chain_min_segment[static_cast<Eigen::Index>(c)] =
          std::max(0.0, kMinSegmentFraction * shortest);
    }
  }
  return all;
}

MeasurementPredictor::MeasurementPredictor(const AnthropometricSurvey& survey,
                                           std::vector<GenderStats> stats, PredictorOptions options)
    : names_(survey.measurement_names()), stats_(std::move(stats)), options_(options) {
  for (size_t j = 0; j < names_.size(); ++j) index_.emplace(names_[j], static_cast<int>(j));
  for (const std::string& name : HeightChainColumns()) {
    const int index = survey.MeasurementIndex(name);
    if (index >= 0) chain_.push_back(index);
  }
  if (survey.MeasurementIndex("stature") < 0 || chain_.size() < 2) chain_.clear();
}

int MeasurementPredictor::MeasurementIndex(std::string_view name) const {
  auto it = index_.find(name);
  if (it == index_.end()) it = index_.find(ToLower(name));
  return it == index_.end() ? -1 : it->second;
}

bool MeasurementPredictor::has(Gender gender) const {
  return ValidGender(gender) && stats_[static_cast<int>(gender)].present;
}

absl::StatusOr<PlausibleRange> MeasurementPredictor::Range(std::string_view name,
                                                           Gender gender) const {
  if (!has(gender)) return absl::InvalidArgumentError("no survey data for that gender");
  const int j = MeasurementIndex(name);
  if (j < 0) return absl::InvalidArgumentError(UnknownNameMessage(name));
  return PlausibleRange{stats(gender).range_min[j], stats(gender).range_max[j]};
}

void MeasurementPredictor::ClearCache() const {
  std::lock_guard<std::mutex> lock(cache_mutex_);
  cache_.clear();
  cache_order_.clear();
}

size_t MeasurementPredictor::cache_size() const {
  std::lock_guard<std::mutex> lock(cache_mutex_);
  return cache_.size();
}

std::string MeasurementPredictor::UnknownNameMessage(std::string_view name) const {
  const std::string lower = ToLower(name);
  std::vector<std::pair<int, std::string>> candidates;
  const int limit = std::max(2, static_cast<int>(lower.size()) / 3);
  for (const std::string& known : names_) {
    int distance = EditDistance(lower, known);
    // A fragment of a name ("waist", "chest") is close to every name that contains it.
    if (lower.size() >= 4 && known.find(lower) != std::string::npos)
      distance = std::min(distance, 1);
    if (distance <= limit) candidates.emplace_back(distance, known);
  }
  std::sort(candidates.begin(), candidates.end());
  if (candidates.size() > 6) candidates.resize(6);
  std::string message = absl::StrCat("unknown measurement '", std::string(name), "'");
  if (candidates.empty()) {
    absl::StrAppend(&message, " (no close ANSUR II name; names are like stature, ",
                    "chestcircumference, waistcircumference, buttockcircumference, weightkg)");
  } else {
    std::vector<std::string> close;
    for (const auto& [distance, known] : candidates) close.push_back(known);
    absl::StrAppend(&message, " (did you mean ", absl::StrJoin(close, ", "), "?)");
  }
  return message;
}

absl::StatusOr<Prediction> MeasurementPredictor::Predict(const MeasurementMap& known,
                                                         std::string_view gender) const {
  auto parsed = ParseGender(gender);
  if (!parsed.ok()) return parsed.status();
  return Predict(known, *parsed);
}

absl::StatusOr<Prediction> MeasurementPredictor::Predict(const MeasurementMap& known,
                                                         Gender gender) const {
  if (!ValidGender(gender)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "unknown gender (value ", static_cast<int>(gender), "): expected female or male"));
  }
  if (!has(gender)) {
    return absl::InvalidArgumentError(
        absl::StrCat("this predictor has no ", GenderName(gender), " survey data"));
  }
  const GenderStats& s = stats(gender);
  const int p = static_cast<int>(names_.size());
  std::vector<double> values(p, 0.0);
  std::vector<bool> given(p, false);
  std::vector<std::string> errors;
  for (const auto& [name, value] : known) {
    const int j = MeasurementIndex(name);
    if (j < 0) {
      errors.push_back(UnknownNameMessage(name));
      continue;
    }
    const std::string& canonical = names_[j];
    const std::string& unit = MeasurementUnit(canonical);
    if (given[j]) {
      errors.push_back(absl::StrCat("measurement '", canonical, "' is given twice"));
      continue;
    }
    if (!std::isfinite(value) || value <= 0.0 || value < s.range_min[j] || value > s.range_max[j]) {
      const std::string why = !std::isfinite(value) ? "is not a finite number"
                              : value <= 0.0        ? "must be positive"
                                                    : "is implausible";
      errors.push_back(absl::StrCat("measurement '", canonical, "' = ", FormatValue(value), " ",
                                    unit, " ", why, ": the plausible range for ",
                                    GenderName(gender), " is [", FormatValue(s.range_min[j]), ", ",
                                    FormatValue(s.range_max[j]), "] ", unit, " (survey ",
                                    FormatValue(s.min[j]), "..", FormatValue(s.max[j]), ")"));
      continue;
    }
    values[j] = value;
    given[j] = true;
  }
  if (!errors.empty()) return absl::InvalidArgumentError(absl::StrJoin(errors, "; "));

  // Given heights of the chain must leave room for every segment between them.
  {
    double below = 0.0;
    std::string below_name = "the floor";
    for (int j : chain_) {
      if (!given[j]) continue;
      if (!(values[j] > below)) {
        return absl::InvalidArgumentError(
            absl::StrCat("inconsistent heights: ", names_[j], " = ", FormatValue(values[j]),
                         " mm must be above ", below_name, " (", FormatValue(below), " mm)"));
      }
      below = values[j];
      below_name = names_[j];
    }
  }

  std::vector<int> known_indices;
  for (int j = 0; j < p; ++j) {
    if (given[j]) known_indices.push_back(j);
  }
  Prediction prediction;
  prediction.method = name();
  prediction.gender = gender;
  prediction.measurements.resize(p);
  std::vector<double> spread(p, 0.0);
  if (static_cast<int>(known_indices.size()) < p) {
    auto model_or = GetModel(gender, known_indices);
    if (!model_or.ok()) return model_or.status();
    const LinearModel& model = **model_or;
    const Eigen::Index k = static_cast<Eigen::Index>(model.known.size());
    Eigen::VectorXd offset(k);
    for (Eigen::Index i = 0; i < k; ++i) {
      const double x = values[model.known[i]];
      offset[i] = (model.log_space ? std::log(x) : x) - model.center_known[i];
    }
    Eigen::VectorXd features = model.center_unknown;
    if (k > 0) features.noalias() += model.gain * offset;
    for (size_t i = 0; i < model.unknown.size(); ++i) {
      const int j = model.unknown[i];
      const double f = features[static_cast<Eigen::Index>(i)];
      values[j] = model.log_space ? std::exp(f) : f;
      spread[j] = model.log_space ? values[j] * model.spread[static_cast<Eigen::Index>(i)]
                                  : model.spread[static_cast<Eigen::Index>(i)];
    }
  }
  if (options_.enforce_height_chain) EnforceHeightChain(gender, given, values);
  for (int j = 0; j < p; ++j) {
    PredictedMeasurement& m = prediction.measurements[j];
    m.name = names_[j];
    m.value = values[j];
    m.source = given[j] ? MeasurementSource::kGiven : MeasurementSource::kPredicted;
    m.stddev = given[j] ? 0.0 : spread[j];
  }
  return prediction;
}

absl::StatusOr<std::shared_ptr<const MeasurementPredictor::LinearModel>>
MeasurementPredictor::GetModel(Gender gender, const std::vector<int>& known) const {
  std::pair<int, std::vector<int>> key(static_cast<int>(gender), known);
  if (options_.cache_capacity > 0) {
    std::lock_guard<std::mutex> lock(cache_mutex_);
    auto it = cache_.find(key);
    if (it != cache_.end()) return it->second;
  }
  auto built = BuildModel(gender, known);
  if (!built.ok()) return built.status();
  auto model = std::make_shared<const LinearModel>(*std::move(built));
  if (options_.cache_capacity > 0) {
    std::lock_guard<std::mutex> lock(cache_mutex_);
    auto [it, inserted] = cache_.emplace(key, model);
    if (!inserted) return it->second;  // another thread built it meanwhile
    cache_order_.push_back(std::move(key));
    while (cache_.size() > options_.cache_capacity) {
      cache_.erase(cache_order_.front());
      cache_order_.pop_front();
    }
  }
  return model;
}

void MeasurementPredictor::EnforceHeightChain(Gender gender, const std::vector<bool>& given,
                                              std::vector<double>& values) const {
  if (chain_.empty()) return;
  const Eigen::VectorXd& min_segment = stats(gender).chain_min_segment;
  std::vector<double> heights, mins;
  std::vector<bool> fixed;
  for (size_t c = 0; c < chain_.size(); ++c) {
    heights.push_back(values[chain_[c]]);
    fixed.push_back(given[chain_[c]]);
    mins.push_back(min_segment[static_cast<Eigen::Index>(c)]);
  }
  // The given heights were checked in Predict, so this cannot fail.
  if (!ProjectOntoHeightChain(heights, fixed, mins).ok()) return;
  for (size_t c = 0; c < chain_.size(); ++c) values[chain_[c]] = heights[c];
}

// ---------------------------------------------------------------------------------------------
// ConditionalGaussianPredictor

ConditionalGaussianPredictor::ConditionalGaussianPredictor(const AnthropometricSurvey& survey,
                                                           std::vector<GenderStats> stats,
                                                           ConditionalGaussianOptions options)
    : MeasurementPredictor(survey, std::move(stats), options.base), options_(options) {}

absl::StatusOr<std::unique_ptr<ConditionalGaussianPredictor>> ConditionalGaussianPredictor::Fit(
    const AnthropometricSurvey& survey, ConditionalGaussianOptions options) {
  if (!(options.ridge >= 0.0) || !std::isfinite(options.ridge)) {
    return absl::InvalidArgumentError("ridge must be finite and >= 0");
  }
  auto stats = ComputeStats(survey);
  if (!stats.ok()) return stats.status();
  std::vector<FeatureModel> features(kNumGenders);
  for (int g = 0; g < kNumGenders; ++g) {
    const GenderStats& s = (*stats)[g];
    if (!s.present) continue;
    FeatureModel& f = features[g];
    if (options.log_space) {
      const Eigen::MatrixXd& x = survey.table(static_cast<Gender>(g)).values;
      if ((x.array() <= 0.0).any()) {
        return absl::InvalidArgumentError("log-space fit needs every survey value positive");
      }
      const Eigen::MatrixXd logs = x.array().log().matrix();
      f.mean = logs.colwise().mean().transpose();
      const Eigen::MatrixXd centered = logs.rowwise() - f.mean.transpose();
      f.covariance = (centered.transpose() * centered) / static_cast<double>(x.rows() - 1);
    } else {
      f.mean = s.mean;
      f.covariance = s.covariance;
    }
    f.covariance.diagonal() *= 1.0 + options.ridge;
  }
  std::unique_ptr<ConditionalGaussianPredictor> predictor(
      new ConditionalGaussianPredictor(survey, *std::move(stats), options));
  predictor->features_ = std::move(features);
  return predictor;
}

std::string ConditionalGaussianPredictor::name() const {
  return options_.log_space ? "conditional_gaussian_log" : "conditional_gaussian";
}

absl::StatusOr<MeasurementPredictor::LinearModel> ConditionalGaussianPredictor::BuildModel(
    Gender gender, const std::vector<int>& known) const {
  const FeatureModel& f = features_[static_cast<int>(gender)];
  const int p = static_cast<int>(f.mean.size());
  LinearModel model;
  model.log_space = options_.log_space;
  model.known = known;
  std::vector<bool> is_known(p, false);
  for (int j : known) is_known[j] = true;
  for (int j = 0; j < p; ++j) {
    if (!is_known[j]) model.unknown.push_back(j);
  }
  model.center_known = f.mean(known);
  model.center_unknown = f.mean(model.unknown);
  const Eigen::VectorXd var_u = f.covariance.diagonal()(model.unknown);
  if (known.empty()) {
    model.gain.resize(static_cast<Eigen::Index>(model.unknown.size()), 0);
    model.spread = var_u.cwiseSqrt();
    return model;
  }
  const Eigen::MatrixXd s_kk = f.covariance(known, known);
  const Eigen::MatrixXd s_ku = f.covariance(known, model.unknown);
  const Eigen::LLT<Eigen::MatrixXd> llt(s_kk);
  if (llt.info() != Eigen::Success) {
    return absl::FailedPreconditionError(
        "the covariance of the known measurements is not positive definite; fit with a ridge");
  }
  const Eigen::MatrixXd x = llt.solve(s_ku);  // S_kk^-1 S_ku, k x u
  model.gain = x.transpose();
  const Eigen::VectorXd explained = s_ku.cwiseProduct(x).colwise().sum().transpose();
  model.spread = (var_u - explained).cwiseMax(0.0).cwiseSqrt();
  return model;
}

// ---------------------------------------------------------------------------------------------
// CorrelationSvdPredictor

CorrelationSvdPredictor::CorrelationSvdPredictor(const AnthropometricSurvey& survey,
                                                 std::vector<GenderStats> stats,
                                                 CorrelationSvdOptions options)
    : MeasurementPredictor(survey, std::move(stats), options.base), options_(options) {}

absl::StatusOr<std::unique_ptr<CorrelationSvdPredictor>> CorrelationSvdPredictor::Fit(
    const AnthropometricSurvey& survey, CorrelationSvdOptions options) {
  if (!std::isfinite(options.singular_value_threshold)) {
    return absl::InvalidArgumentError("singular_value_threshold must be finite");
  }
  auto stats = ComputeStats(survey);
  if (!stats.ok()) return stats.status();
  std::vector<Eigen::MatrixXd> correlation(kNumGenders);
  for (int g = 0; g < kNumGenders; ++g) {
    const GenderStats& s = (*stats)[g];
    if (!s.present) continue;
    const Eigen::VectorXd inv = s.stddev.cwiseInverse();
    correlation[g] = inv.asDiagonal() * s.covariance * inv.asDiagonal();
  }
  std::unique_ptr<CorrelationSvdPredictor> predictor(
      new CorrelationSvdPredictor(survey, *std::move(stats), options));
  predictor->correlation_ = std::move(correlation);
  return predictor;
}

std::string CorrelationSvdPredictor::name() const {
  return options_.standardize ? "correlation_svd" : "correlation_svd_raw";
}

absl::StatusOr<MeasurementPredictor::LinearModel> CorrelationSvdPredictor::BuildModel(
    Gender gender, const std::vector<int>& known) const {
  const GenderStats& s = stats(gender);
  const Eigen::MatrixXd& r = correlation_[static_cast<int>(gender)];
  const int p = static_cast<int>(s.mean.size());
  LinearModel model;
  model.known = known;
  std::vector<bool> is_known(p, false);
  for (int j : known) is_known[j] = true;
  for (int j = 0; j < p; ++j) {
    if (!is_known[j]) model.unknown.push_back(j);
  }
  const std::vector<int>& unknown = model.unknown;
  const Eigen::Index k = static_cast<Eigen::Index>(known.size());
  const Eigen::Index u = static_cast<Eigen::Index>(unknown.size());
  model.center_known = s.mean(known);
  model.center_unknown = s.mean(unknown);
  model.gain = Eigen::MatrixXd::Zero(u, k);
  if (k > 0 && u > 0) {
    const Eigen::MatrixXd cor = r(known, unknown);  // k x u
    const Eigen::BDCSVD<Eigen::MatrixXd> svd(cor, Eigen::ComputeThinU | Eigen::ComputeThinV);
    const Eigen::VectorXd& sigma = svd.singularValues();
    Eigen::MatrixXd gain_z = Eigen::MatrixXd::Zero(u, k);  // in standardised units
    for (Eigen::Index i = 0; i < sigma.size(); ++i) {
      if (sigma[i] > options_.singular_value_threshold) {
        gain_z.noalias() += svd.matrixV().col(i) * svd.matrixU().col(i).transpose();
      }
    }
    if (options_.standardize) {
      model.gain =
          s.stddev(unknown).asDiagonal() * gain_z * s.stddev(known).cwiseInverse().asDiagonal();
    } else {
      model.gain = gain_z;
    }
  }
  // RMS error of this linear rule on the survey population (the rule is unbiased at the mean):
  // diag(S_uu - G S_ku - S_uk G^T + G S_kk G^T).
  const Eigen::VectorXd var_u = s.covariance.diagonal()(unknown);
  if (k == 0) {
    model.spread = var_u.cwiseSqrt();
    return model;
  }
  const Eigen::MatrixXd s_uk = s.covariance(unknown, known);
  const Eigen::MatrixXd s_kk = s.covariance(known, known);
  const Eigen::MatrixXd gs = model.gain * s_kk;
  const Eigen::VectorXd error_var = var_u - 2.0 * model.gain.cwiseProduct(s_uk).rowwise().sum() +
                                    gs.cwiseProduct(model.gain).rowwise().sum();
  model.spread = error_var.cwiseMax(0.0).cwiseSqrt();
  return model;
}

}  // namespace tryon::body
