#pragma once
// Predicting a full set of body measurements from a few known ones (issue 6, item 3), trained on
// the ANSUR II survey (core/body/anthropometric_survey.h). Names are the ANSUR II column names
// (lower case; the lookup ignores letter case), values in the survey's units: millimetres, and
// kilograms for `weightkg`.
//
// Two predictors share the validation, caching and consistency logic of MeasurementPredictor:
//  - ConditionalGaussianPredictor: a multivariate normal per gender; the prediction is the
//    conditional mean  mu_u + S_uk S_kk^-1 (x_k - mu_k), the uncertainty the square root of the
//    diagonal of the conditional covariance  S_uu - S_uk S_kk^-1 S_ku.
//  - CorrelationSvdPredictor: the baseline, the correlation/SVD method of Zhang, Zheng and
//    Magnenat-Thalmann (virtual try-on with Kinect based on body adaptation, §3.2). See the class
//    comment for how the paper's rough text is read.
// Both are affine in the known values once the set of known NAMES is fixed: the per-name-set
// matrices (a Cholesky or SVD factorisation) are computed on first use and cached, so repeated
// requests with the same names cost one small matrix-vector product.
//
// Validation (INVALID_ARGUMENT, every message naming the measurement):
//  - an unknown name, with the closest names by edit distance;
//  - a value that is not finite, is <= 0, or lies outside the measurement's plausible range for the
//    gender. The plausible range is the survey range widened by a wide margin on each side:
//        [max(min / 2, min - 8 SD), min(2 max, max + 8 SD)]
//    (e.g. female stature [893, 2345] mm, female weightkg [17.9, 208] kg): it rejects unit slips
//    (centimetres, inches, metres) and absurd inputs, but accepts every real adult body.
//  - an unknown gender, or one the predictor has no survey rows for;
//  - given heights of the height chain that are not strictly increasing (e.g. crotchheight above
//    stature).
//
// Height constraint (the paper's constraint C: the segment lengths head+neck, upper trunk, under
// trunk, thigh, calf and foot sum to the stature). ANSUR II records these segments as heights
// above the floor, so the chain is the columns (bottom to top)
//     lateralmalleolusheight < tibialheight < crotchheight < waistheightomphalion
//         < cervicaleheight < stature
// whose segments are  foot = lateralmalleolusheight,  calf = tibialheight - lateralmalleolusheight,
// thigh = crotchheight - tibialheight,  under trunk = waistheightomphalion - crotchheight,
// upper trunk = cervicaleheight - waistheightomphalion,  head+neck = stature - cervicaleheight.
// With heights, "the segments sum to the stature" holds exactly when every segment is a real
// (positive) length: the constraint that can break is a segment of impossible length (a predicted
// cervicaleheight above a given stature, say). After prediction every segment is made at least
// half the shortest such segment in the survey by the minimal-Euclidean-norm change of the
// PREDICTED chain heights (given values never move): a bounded isotonic regression between
// consecutive given heights, solved exactly. HeightChainSegments() reports the segments.

#include <cstddef>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/body/anthropometric_survey.h"

namespace tryon::body {

// Known measurements: name -> value (mm; kg for weightkg).
using MeasurementMap = std::map<std::string, double, std::less<>>;

enum class MeasurementSource { kGiven, kPredicted };
// "given" / "predicted".
const std::string& SourceName(MeasurementSource source);

struct PredictedMeasurement {
  std::string name;
  double value = 0.0;
  MeasurementSource source = MeasurementSource::kPredicted;
  // Uncertainty of the value (same unit): 0 for a given value. ConditionalGaussianPredictor: the
  // conditional standard deviation; CorrelationSvdPredictor: the root-mean-square error its
  // (linear) rule would make on the survey population, computed from the survey covariance.
  double stddev = 0.0;
};

struct Prediction {
  std::string method;  // the predictor's name()
  Gender gender = Gender::kFemale;
  // Every survey measurement, in survey order (AnsurMeasurementNames() for the real survey).
  std::vector<PredictedMeasurement> measurements;

  // The entry of `name` (exact), or nullptr.
  const PredictedMeasurement* Find(std::string_view name) const;
};

struct PlausibleRange {
  double min = 0.0;
  double max = 0.0;
};

// The height chain columns, bottom to top (see the file comment).
const std::vector<std::string>& HeightChainColumns();

struct HeightSegment {
  std::string name;   // "foot", "calf", "thigh", "under trunk", "upper trunk", "head+neck"
  std::string lower;  // the chain column at its lower end ("" for the floor)
  std::string upper;  // the chain column at its upper end
  double length = 0.0;
};
// The chain segments of a prediction (empty if it lacks a chain column); their lengths sum to the
// prediction's stature.
std::vector<HeightSegment> HeightChainSegments(const Prediction& prediction);

// The projection the predictors apply, exposed for testing and for callers with their own chain
// values: `heights` bottom to top (the floor, height 0, is implied below the first), `given`
// marks the ones that must not move, `min_segment[i]` is the least allowed heights[i] -
// heights[i - 1] (heights[0] - 0 for i = 0). Moves the free heights by the least Euclidean norm so
// that every segment reaches its minimum; where two given heights leave less room than the minima
// between them, those minima shrink proportionally. INVALID_ARGUMENT if the sizes differ or the
// given heights are not strictly increasing (and above the floor).
absl::Status ProjectOntoHeightChain(std::vector<double>& heights, const std::vector<bool>& given,
                                    const std::vector<double>& min_segment);

struct PredictorOptions {
  // Known-name sets whose factorisation is kept (per gender); 0 disables the cache.
  size_t cache_capacity = 256;
  // Apply the height-chain adjustment. Off only to measure what it changes.
  bool enforce_height_chain = true;
};

class MeasurementPredictor {
 public:
  virtual ~MeasurementPredictor() = default;
  MeasurementPredictor(const MeasurementPredictor&) = delete;
  MeasurementPredictor& operator=(const MeasurementPredictor&) = delete;

  // A short identifier: "conditional_gaussian", "conditional_gaussian_log", "correlation_svd".
  virtual std::string name() const = 0;

  // Predicts every survey measurement from `known` (which may be empty: the survey mean). Given
  // values are returned exactly, with source kGiven and stddev 0. Thread-safe.
  absl::StatusOr<Prediction> Predict(const MeasurementMap& known, Gender gender) const;
  // The same with the gender as text ("female" / "male"); INVALID_ARGUMENT for anything else.
  absl::StatusOr<Prediction> Predict(const MeasurementMap& known, std::string_view gender) const;

  const std::vector<std::string>& measurement_names() const { return names_; }
  // Index in measurement_names() of `name` (letter case ignored), or -1.
  int MeasurementIndex(std::string_view name) const;
  bool has(Gender gender) const;
  // The accepted input range of a measurement for a gender (see the file comment).
  absl::StatusOr<PlausibleRange> Range(std::string_view name, Gender gender) const;

  void ClearCache() const;
  size_t cache_size() const;

 protected:
  // Survey statistics every predictor needs, per gender, in the survey's units.
  struct GenderStats {
    bool present = false;
    int num_subjects = 0;
    Eigen::VectorXd mean, stddev, min, max;
    Eigen::VectorXd range_min, range_max;  // plausible input range
    Eigen::MatrixXd covariance;            // sample covariance (n - 1), no ridge
    Eigen::VectorXd chain_min_segment;     // per chain position: the minimum segment below it
  };

  // The prediction rule for one (gender, set of known indices): in the predictor's feature space
  // (identity, or log when log_space), features_u = center_u + gain (features_k - center_k).
  struct LinearModel {
    std::vector<int> known;    // sorted measurement indices
    std::vector<int> unknown;  // the others, sorted
    Eigen::VectorXd center_known, center_unknown;
    Eigen::MatrixXd gain;    // unknown x known
    Eigen::VectorXd spread;  // per unknown: stddev in feature units
    bool log_space = false;
  };

  // INVALID_ARGUMENT / FAILED_PRECONDITION if the survey cannot be fitted (fewer than 3 rows of a
  // gender, a column without variation).
  static absl::StatusOr<std::vector<GenderStats>> ComputeStats(const AnthropometricSurvey& survey);

  MeasurementPredictor(const AnthropometricSurvey& survey, std::vector<GenderStats> stats,
                       PredictorOptions options);

  const GenderStats& stats(Gender gender) const { return stats_[static_cast<int>(gender)]; }
  // Builds the rule for a known set (indices sorted, possibly empty, never all measurements).
  virtual absl::StatusOr<LinearModel> BuildModel(Gender gender,
                                                 const std::vector<int>& known) const = 0;

 private:
  absl::StatusOr<std::shared_ptr<const LinearModel>> GetModel(Gender gender,
                                                              const std::vector<int>& known) const;
  void EnforceHeightChain(Gender gender, const std::vector<bool>& given,
                          std::vector<double>& values) const;
  std::string UnknownNameMessage(std::string_view name) const;

  std::vector<std::string> names_;
  std::map<std::string, int, std::less<>> index_;
  std::vector<GenderStats> stats_;
  std::vector<int> chain_;  // measurement indices of the height chain, bottom to top; may be empty
  PredictorOptions options_;

  mutable std::mutex cache_mutex_;
  mutable std::map<std::pair<int, std::vector<int>>, std::shared_ptr<const LinearModel>> cache_;
  mutable std::deque<std::pair<int, std::vector<int>>> cache_order_;  // insertion order (FIFO)
};

struct ConditionalGaussianOptions {
  PredictorOptions base;
  // Ridge added to the covariance diagonal, relative to each variance: S + ridge * diag(S). It
  // keeps S_kk well conditioned when known measurements are nearly collinear.
  double ridge = 1e-3;
  // Fit the normal to log(values): predictions are exp of the conditional mean (the conditional
  // median), stddev value * conditional log-stddev (delta method).
  bool log_space = false;
};

class ConditionalGaussianPredictor final : public MeasurementPredictor {
 public:
  static absl::StatusOr<std::unique_ptr<ConditionalGaussianPredictor>> Fit(
      const AnthropometricSurvey& survey, ConditionalGaussianOptions options = {});
  std::string name() const override;

 protected:
  absl::StatusOr<LinearModel> BuildModel(Gender gender,
                                         const std::vector<int>& known) const override;

 private:
  ConditionalGaussianPredictor(const AnthropometricSurvey& survey, std::vector<GenderStats> stats,
                               ConditionalGaussianOptions options);

  struct FeatureModel {
    Eigen::VectorXd mean;
    Eigen::MatrixXd covariance;  // ridged
  };
  ConditionalGaussianOptions options_;
  std::vector<FeatureModel> features_;  // per gender (empty when absent)
};

// The paper's method (§3.2), as read here (docs/BODY_PREDICTION.md has the full discussion):
//  1. Standardise every measurement by the survey mean and SD of the gender (the paper's Cor is
//     the correlation matrix, i.e. the covariance of standardised measurements), and take the
//     template to be the survey mean.
//  2. Cor_ku, the cross-correlation block between the known (w(1)) and unknown (w(2))
//     measurements, has the SVD Cor_ku = U Sigma V^T (U: k x r, V: u x r, r = min(k, u)).
//  3. du = U^T (z_k - z_tpl,k): the known offsets from the template in U coordinates (the paper's
//     "u u'" lost its minus sign: du = u' - u).
//  4. dv_i = du_i where sigma_i > threshold (0.5 in the paper), else 0.
//  5. z_u = z_tpl,u + V dv, mapped back to millimetres.
//  6. The height-chain adjustment (common to both predictors; the paper's proportional eq. (3)
//     step is replaced by the minimal-norm projection, see the file comment).
// The rule is linear in z_k with unit gain along each retained singular direction: it ignores
// Sigma's magnitudes and the correlations among the known measurements, which is why it shrinks
// or overshoots compared with the conditional mean.
struct CorrelationSvdOptions {
  PredictorOptions base;
  double singular_value_threshold = 0.5;
  // false: apply the rule to raw millimetres instead of standardised values (the paper's text can
  // be read either way; measured in docs/BODY_PREDICTION.md).
  bool standardize = true;
};

class CorrelationSvdPredictor final : public MeasurementPredictor {
 public:
  static absl::StatusOr<std::unique_ptr<CorrelationSvdPredictor>> Fit(
      const AnthropometricSurvey& survey, CorrelationSvdOptions options = {});
  std::string name() const override;

 protected:
  absl::StatusOr<LinearModel> BuildModel(Gender gender,
                                         const std::vector<int>& known) const override;

 private:
  CorrelationSvdPredictor(const AnthropometricSurvey& survey, std::vector<GenderStats> stats,
                          CorrelationSvdOptions options);

  CorrelationSvdOptions options_;
  std::vector<Eigen::MatrixXd> correlation_;  // per gender
};

}  // namespace tryon::body
