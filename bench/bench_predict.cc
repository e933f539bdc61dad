// Measurement prediction (core/body/measurement_predictor.h) on the ANSUR II train files: loading
// the survey, fitting each predictor (both genders), and one Predict for the known sets of
// core/body/prediction_eval.h (a: depth camera, 8 values; b: stature + weight; c: stature and
// three girths), with the per-name-set factorisation cached (the steady state of a server) and
// uncached (the first request with a new set of names).
// Target (issue 6): prediction <= 1 ms.

#include <cstdlib>
#include <memory>
#include <string>

#include <benchmark/benchmark.h>

#include "core/body/anthropometric_survey.h"
#include "core/body/measurement_predictor.h"
#include "core/body/prediction_eval.h"

namespace {

using tryon::body::AnthropometricSurvey;
using tryon::body::ConditionalGaussianOptions;
using tryon::body::ConditionalGaussianPredictor;
using tryon::body::CorrelationSvdOptions;
using tryon::body::CorrelationSvdPredictor;
using tryon::body::Gender;
using tryon::body::KnownSet;
using tryon::body::MeasurementMap;
using tryon::body::MeasurementPredictor;

std::string AnsurDir() {
  const char* env = std::getenv("TRYON_DATA");
  return std::string(env != nullptr && *env != '\0' ? env : TRYON_DATA_DIR) + "/ansur2";
}

const AnthropometricSurvey* Survey() {
  static const std::unique_ptr<AnthropometricSurvey> survey = [] {
    auto loaded = tryon::body::LoadAnsur(AnsurDir());
    return loaded.ok() ? std::make_unique<AnthropometricSurvey>(*std::move(loaded)) : nullptr;
  }();
  return survey.get();
}

std::unique_ptr<MeasurementPredictor> MakePredictor(int method, bool cached) {
  const AnthropometricSurvey* survey = Survey();
  if (survey == nullptr) return nullptr;
  if (method == 0) {
    ConditionalGaussianOptions options;
    options.base.cache_capacity = cached ? 256 : 0;
    auto p = ConditionalGaussianPredictor::Fit(*survey, options);
    return p.ok() ? std::move(*p) : nullptr;
  }
  CorrelationSvdOptions options;
  options.base.cache_capacity = cached ? 256 : 0;
  auto p = CorrelationSvdPredictor::Fit(*survey, options);
  return p.ok() ? std::move(*p) : nullptr;
}

void BM_LoadAnsur(benchmark::State& state) {
  for (auto _ : state) {
    auto survey = tryon::body::LoadAnsur(AnsurDir());
    if (!survey.ok()) {
      state.SkipWithError(std::string(survey.status().message()).c_str());
      return;
    }
    benchmark::DoNotOptimize(survey);
  }
}
BENCHMARK(BM_LoadAnsur)->Unit(benchmark::kMillisecond);

// Argument: 0 = conditional Gaussian, 1 = correlation/SVD.
void BM_Fit(benchmark::State& state) {
  if (Survey() == nullptr) {
    state.SkipWithError("ANSUR II data missing");
    return;
  }
  for (auto _ : state) {
    auto predictor = MakePredictor(static_cast<int>(state.range(0)), true);
    benchmark::DoNotOptimize(predictor);
  }
  state.SetLabel(state.range(0) == 0 ? "conditional_gaussian" : "correlation_svd");
}
BENCHMARK(BM_Fit)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// Arguments: method (0 Gaussian, 1 SVD), known set (0 a, 1 b, 2 c), cached (1) or not (0).
void BM_Predict(benchmark::State& state) {
  const int method = static_cast<int>(state.range(0));
  const KnownSet set = tryon::body::StandardKnownSets()[state.range(1)];
  const bool cached = state.range(2) != 0;
  std::unique_ptr<MeasurementPredictor> predictor = MakePredictor(method, cached);
  if (predictor == nullptr) {
    state.SkipWithError("ANSUR II data missing");
    return;
  }
  // A real subject's values (the first female of the train file).
  const tryon::body::SurveyTable& table = Survey()->table(Gender::kFemale);
  MeasurementMap known;
  for (const std::string& name : set.measurements) {
    known[name] = table.values(0, table.ColumnIndex(name));
  }
  if (!predictor->Predict(known, Gender::kFemale).ok()) {
    state.SkipWithError("prediction failed");
    return;
  }
  for (auto _ : state) {
    auto prediction = predictor->Predict(known, Gender::kFemale);
    benchmark::DoNotOptimize(prediction);
  }
  state.SetLabel(predictor->name() + " set " + set.id + (cached ? " cached" : " uncached"));
}
BENCHMARK(BM_Predict)->ArgsProduct({{0, 1}, {0, 1, 2}, {1, 0}})->Unit(benchmark::kMicrosecond);

// Worst case for the factorisation: every other measurement known (47 of 93), uncached.
void BM_PredictHalfKnownUncached(benchmark::State& state) {
  std::unique_ptr<MeasurementPredictor> predictor =
      MakePredictor(static_cast<int>(state.range(0)), false);
  if (predictor == nullptr) {
    state.SkipWithError("ANSUR II data missing");
    return;
  }
  const tryon::body::SurveyTable& table = Survey()->table(Gender::kMale);
  MeasurementMap known;
  for (int c = 0; c < table.num_measurements(); c += 2)
    known[table.columns[c]] = table.values(0, c);
  if (!predictor->Predict(known, Gender::kMale).ok()) {
    state.SkipWithError("prediction failed");
    return;
  }
  for (auto _ : state) {
    auto prediction = predictor->Predict(known, Gender::kMale);
    benchmark::DoNotOptimize(prediction);
  }
  state.SetLabel(predictor->name() + " 47 known uncached");
}
BENCHMARK(BM_PredictHalfKnownUncached)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
