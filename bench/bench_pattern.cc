// Semantic sewing-pattern correspondence (core/pattern) on the Korosteleva tee pair (tee A:
// 11,442 v / 22,572 tris, tee B: 19,988 v / 39,595 tris, centimetres), as is and after one
// 1-to-4 midpoint subdivision of both (90,288 and 158,380 triangles: at or above the issue's
// 100k per garment). Stages: patterns from the UV charts (both garments), panel pairing, and
// per-panel matching (align with rotation search, corners, contour deformation, panel
// deformation, dense pairs), 2D -> 3D markers included in the total. Argument 2 = threads.
// Target (issue): the whole garment job <= 4 s at 100k, so this stage well under 1 s.

#include <chrono>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <utility>

#include <benchmark/benchmark.h>

#include "bench/bench_data.h"
#include "core/geometry/subdivision.h"
#include "core/pattern/pattern_correspondence.h"

namespace {

using tryon::mesh::TriMesh;
namespace pattern = tryon::pattern;

struct Pair {
  TriMesh source, target;
};

const Pair* GetPair(bool subdivided) {
  static std::map<bool, std::unique_ptr<Pair>> cache;
  auto& slot = cache[subdivided];
  if (slot) return slot.get();
  auto a = tryon::bench::LoadTee(tryon::bench::kTeeA);
  auto b = tryon::bench::LoadTee(tryon::bench::kTeeB);
  if (!a || !b) return nullptr;
  slot = std::make_unique<Pair>();
  slot->source = subdivided ? tryon::geometry::SubdivideMidpoint(*a) : *a;
  slot->target = subdivided ? tryon::geometry::SubdivideMidpoint(*b) : *b;
  return slot.get();
}

void BM_PatternCorrespondence(benchmark::State& state) {
  const Pair* pair = GetPair(state.range(0) != 0);
  if (pair == nullptr) {
    state.SkipWithError("shared data missing: garments/korosteleva2021_tees");
    return;
  }
  pattern::PatternCorrespondenceOptions options;
  options.max_threads = static_cast<int>(state.range(1));
  using Clock = std::chrono::steady_clock;
  auto seconds = [](Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double>(b - a).count();
  };
  double charts = 0, total = 0;
  pattern::PanelMatchSeconds stages;
  size_t markers = 0;
  for (auto _ : state) {
    const auto t0 = Clock::now();
    auto source = pattern::PatternFromUvCharts(pair->source);
    auto target = pattern::PatternFromUvCharts(pair->target);
    const auto t1 = Clock::now();
    auto result = pattern::ComputePatternCorrespondence(*source, *target, options);
    const auto t2 = Clock::now();
    if (!result.ok()) {
      state.SkipWithError(std::string(result.status().message()).c_str());
      return;
    }
    charts += seconds(t0, t1);
    total += seconds(t0, t2);
    for (const auto& m : result->matches) {
      stages.align += m.seconds.align;
      stages.corners += m.seconds.corners;
      stages.contour += m.seconds.contour;
      stages.panel_deform += m.seconds.panel_deform;
      stages.dense += m.seconds.dense;
    }
    markers = result->markers.size();
    benchmark::DoNotOptimize(result);
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["source_tris"] = pair->source.num_faces();
  state.counters["target_tris"] = pair->target.num_faces();
  state.counters["markers"] = static_cast<double>(markers);
  state.counters["charts_ms"] = 1e3 * charts / n;
  // Per-panel stages, summed over the six panel pairs (CPU time across threads when > 1).
  state.counters["align_ms"] = 1e3 * stages.align / n;
  state.counters["corners_ms"] = 1e3 * stages.corners / n;
  state.counters["contour_ms"] = 1e3 * stages.contour / n;
  state.counters["deform_ms"] = 1e3 * stages.panel_deform / n;
  state.counters["dense_ms"] = 1e3 * stages.dense / n;
  state.counters["total_ms"] = 1e3 * total / n;
}
BENCHMARK(BM_PatternCorrespondence)
    ->ArgsProduct({{0, 1}, {1, 2}})
    ->ArgNames({"subdivided", "threads"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
