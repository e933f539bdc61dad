// Contour refinement (core/body/contour_refinement.h, the paper's §3.4) on MakeHuman's
// 13,380-vertex base body: the base template is adapted to the measurements of another MakeHuman
// body (the young-female target with a slimmer waist and fuller hips and bust, as in
// tests/core/body/contour_refinement_test.cc), then refined to that body's silhouette at the five
// named levels (chest, underbust, waist, hip, thigh) plus the two levels between thigh, hip and
// waist: the argument is the number of levels used (the lowest ones first by name order: 1 =
// chest only, 5 = the named levels, 7 = all). Reported: the time per refinement (the Laplacian
// system is the adapter's, prefactored), the solves, the widths' worst error before and after.
// Also MeasureSilhouette at seven levels.

#include <algorithm>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "core/body/body_adaptation.h"
#include "core/body/contour_refinement.h"
#include "core/body/makehuman_template.h"
#include "core/body/measurements.h"
#include "core/body/morph_target.h"

namespace {

using tryon::body::AdaptedBody;
using tryon::body::BodyAdapter;
using tryon::body::BodyTemplate;
using tryon::body::SilhouetteLevel;

std::string DataDir() {
  const char* env = std::getenv("TRYON_DATA");
  return std::string(env != nullptr && *env != '\0' ? env : TRYON_DATA_DIR);
}

struct Setup {
  std::shared_ptr<const BodyAdapter> adapter;
  BodyTemplate other;
  AdaptedBody adapted;
  std::vector<SilhouetteLevel> silhouette;  // named levels first, then the two in between
};

// nullptr when the data is missing or a step fails.
const Setup* TheSetup() {
  static const std::unique_ptr<Setup> setup = []() -> std::unique_ptr<Setup> {
    auto base = tryon::body::LoadMakeHumanTemplate(DataDir() + "/makehuman");
    if (!base.ok()) return nullptr;
    auto s = std::make_unique<Setup>();
    auto adapter = BodyAdapter::Prepare(*base);
    if (!adapter.ok()) return nullptr;
    s->adapter = *adapter;
    std::vector<int> body_vertex(20000, -1);
    for (size_t v = 0; v < base->original_vertex_index.size(); ++v) {
      body_vertex[base->original_vertex_index[v]] = static_cast<int>(v);
    }
    tryon::mesh::Positions p = base->mesh.positions;
    for (const auto& [file, weight] : std::vector<std::pair<std::string, double>>{
             {"macrodetails/caucasian-female-young.target", 1.0},
             {"measure/measure-waist-circ-decr.target", 0.7},
             {"measure/measure-hips-circ-incr.target", 0.6},
             {"measure/measure-bust-circ-incr.target", 0.5}}) {
      auto target = tryon::body::ReadMorphTarget(DataDir() + "/makehuman/targets/" + file);
      if (!target.ok()) return nullptr;
      for (const auto& o : target->offsets) {
        const int v = o.vertex < static_cast<int>(body_vertex.size()) ? body_vertex[o.vertex] : -1;
        if (v >= 0) p.row(v) += 100.0 * weight * o.offset.transpose();  // decimetres -> mm
      }
    }
    auto other = tryon::body::DeformTemplate(*base, p);
    if (!other.ok()) return nullptr;
    s->other = *std::move(other);
    auto measured = tryon::body::MeasureBody(s->other.mesh.positions, s->adapter->measurements());
    if (!measured.ok()) return nullptr;
    tryon::body::MeasurementMap targets;
    for (const std::string& name : s->adapter->AcceptedNames()) targets[name] = measured->at(name);
    auto adapted = s->adapter->Adapt(targets);
    if (!adapted.ok()) return nullptr;
    s->adapted = *std::move(adapted);
    std::vector<SilhouetteLevel> named;
    for (const std::string& name : BodyAdapter::SilhouetteLevelNames()) named.push_back({name});
    auto widths = s->adapter->MeasureSilhouette(s->other.mesh.positions, named);
    if (!widths.ok()) return nullptr;
    std::vector<double> heights;
    for (const auto& w : *widths) heights.push_back(w.height);
    std::vector<double> sorted = heights;
    std::sort(sorted.begin(), sorted.end());
    heights.push_back(0.5 * (sorted[0] + sorted[1]));
    heights.push_back(0.5 * (sorted[1] + sorted[2]));
    for (double h : heights) s->silhouette.push_back({"", h});
    auto camera = s->adapter->MeasureSilhouette(s->other.mesh.positions, s->silhouette);
    if (!camera.ok()) return nullptr;
    for (size_t i = 0; i < heights.size(); ++i) {
      s->silhouette[i].front_width = (*camera)[i].front_width;
      s->silhouette[i].side_width = (*camera)[i].side_width;
    }
    return s;
  }();
  return setup.get();
}

void BM_RefineContours(benchmark::State& state) {
  const Setup* s = TheSetup();
  if (s == nullptr) {
    state.SkipWithError("MakeHuman data missing");
    return;
  }
  const std::vector<SilhouetteLevel> levels(s->silhouette.begin(),
                                            s->silhouette.begin() + state.range(0));
  tryon::body::ContourRefinement last;
  for (auto _ : state) {
    auto refined = s->adapter->RefineContours(s->adapted, levels);
    if (!refined.ok()) {
      state.SkipWithError(std::string(refined.status().message()).c_str());
      return;
    }
    last = refined->contour;
    benchmark::DoNotOptimize(refined);
  }
  state.counters["solves"] = last.iterations;
  state.counters["max_err_before_mm"] = last.max_error_before;
  state.counters["max_err_after_mm"] = last.max_error_after;
  state.SetLabel(std::to_string(levels.size()) + " levels");
}
BENCHMARK(BM_RefineContours)->Arg(1)->Arg(5)->Arg(7)->Unit(benchmark::kMillisecond);

void BM_MeasureSilhouette(benchmark::State& state) {
  const Setup* s = TheSetup();
  if (s == nullptr) {
    state.SkipWithError("MakeHuman data missing");
    return;
  }
  for (auto _ : state) {
    auto widths = s->adapter->MeasureSilhouette(s->adapted.positions, s->silhouette);
    benchmark::DoNotOptimize(widths);
  }
}
BENCHMARK(BM_MeasureSilhouette)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
