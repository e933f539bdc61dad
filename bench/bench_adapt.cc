// Body adaptation (core/body/body_adaptation.h) on MakeHuman's 13,380-vertex body morphed by its
// young-female target: the one-off per-template preparation (measurements and landmarks, skeleton
// binding, length Jacobian, Laplacian factorisation), one Adapt to the full measurement set of an
// ANSUR II subject (the argument: a row of ANSUR_II_FEMALE_train.csv; row 16 is the heaviest of
// the first 20 and needs the most correction rounds), and MeasureBody.
// Target (issue 6): one adaptation <= 50 ms after the one-off preparation.

#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "core/body/anthropometric_survey.h"
#include "core/body/body_adaptation.h"
#include "core/body/makehuman_template.h"
#include "core/body/measurements.h"
#include "core/body/morph_target.h"

namespace {

using tryon::body::AdaptedBody;
using tryon::body::BodyAdapter;
using tryon::body::BodyTemplate;
using tryon::body::MeasurementMap;

std::string DataDir() {
  const char* env = std::getenv("TRYON_DATA");
  return std::string(env != nullptr && *env != '\0' ? env : TRYON_DATA_DIR);
}

// The female-morphed template (nullptr when the data is missing).
const BodyTemplate* Female() {
  static const std::unique_ptr<BodyTemplate> body = []() -> std::unique_ptr<BodyTemplate> {
    auto base = tryon::body::LoadMakeHumanTemplate(DataDir() + "/makehuman");
    if (!base.ok()) return nullptr;
    auto target = tryon::body::ReadMorphTarget(
        DataDir() + "/makehuman/targets/macrodetails/caucasian-female-young.target");
    if (!target.ok()) return nullptr;
    std::vector<int> body_vertex(20000, -1);
    for (size_t v = 0; v < base->original_vertex_index.size(); ++v) {
      body_vertex[base->original_vertex_index[v]] = static_cast<int>(v);
    }
    tryon::mesh::Positions p = base->mesh.positions;
    for (const auto& o : target->offsets) {
      const int v = o.vertex < static_cast<int>(body_vertex.size()) ? body_vertex[o.vertex] : -1;
      if (v >= 0) p.row(v) += 100.0 * o.offset.transpose();  // decimetres -> mm
    }
    auto female = tryon::body::DeformTemplate(*base, p);
    return female.ok() ? std::make_unique<BodyTemplate>(*std::move(female)) : nullptr;
  }();
  return body.get();
}

const BodyAdapter* Adapter() {
  static const std::shared_ptr<const BodyAdapter> adapter =
      []() -> std::shared_ptr<const BodyAdapter> {
    if (Female() == nullptr) return nullptr;
    auto prepared = BodyAdapter::Prepare(*Female());
    return prepared.ok() ? *prepared : nullptr;
  }();
  return adapter.get();
}

// Every measurement Adapt accepts, from one subject of the survey.
MeasurementMap SubjectTargets(int row) {
  static const std::unique_ptr<tryon::body::SurveyTable> table = [] {
    auto t = tryon::body::ReadAnsurCsv(DataDir() + "/ansur2/ANSUR_II_FEMALE_train.csv",
                                       tryon::body::Gender::kFemale);
    return t.ok() ? std::make_unique<tryon::body::SurveyTable>(*std::move(t)) : nullptr;
  }();
  MeasurementMap targets;
  if (table == nullptr || Adapter() == nullptr || row >= table->num_subjects()) return targets;
  for (const std::string& name : Adapter()->AcceptedNames()) {
    const int column = table->ColumnIndex(name);
    if (column >= 0) targets[name] = table->values(row, column);
  }
  return targets;
}

void BM_PrepareAdapter(benchmark::State& state) {
  if (Female() == nullptr) {
    state.SkipWithError("MakeHuman data missing");
    return;
  }
  for (auto _ : state) {
    auto adapter = BodyAdapter::Prepare(*Female());
    if (!adapter.ok()) {
      state.SkipWithError(std::string(adapter.status().message()).c_str());
      return;
    }
    benchmark::DoNotOptimize(adapter);
  }
}
BENCHMARK(BM_PrepareAdapter)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_Adapt(benchmark::State& state) {
  const BodyAdapter* adapter = Adapter();
  const MeasurementMap targets = SubjectTargets(static_cast<int>(state.range(0)));
  if (adapter == nullptr || targets.empty()) {
    state.SkipWithError("MakeHuman or ANSUR II data missing");
    return;
  }
  int rounds = 0;
  for (auto _ : state) {
    auto result = adapter->Adapt(targets);
    if (!result.ok()) {
      state.SkipWithError(std::string(result.status().message()).c_str());
      return;
    }
    rounds = result->iterations + 1;
    benchmark::DoNotOptimize(result);
  }
  state.counters["solves"] = rounds;
  state.SetLabel(std::to_string(targets.size()) + " targets, subject " +
                 std::to_string(state.range(0)));
}
BENCHMARK(BM_Adapt)->Arg(0)->Arg(1)->Arg(16)->Unit(benchmark::kMillisecond);

void BM_MeasureBody(benchmark::State& state) {
  const BodyAdapter* adapter = Adapter();
  if (adapter == nullptr) {
    state.SkipWithError("MakeHuman data missing");
    return;
  }
  for (auto _ : state) {
    auto measured = tryon::body::MeasureBody(Female()->mesh.positions, adapter->measurements());
    benchmark::DoNotOptimize(measured);
  }
}
BENCHMARK(BM_MeasureBody)->Unit(benchmark::kMicrosecond);

void BM_DefineMeasurements(benchmark::State& state) {
  if (Female() == nullptr) {
    state.SkipWithError("MakeHuman data missing");
    return;
  }
  for (auto _ : state) {
    auto set = tryon::body::DefineMeasurements(*Female());
    benchmark::DoNotOptimize(set);
  }
}
BENCHMARK(BM_DefineMeasurements)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
