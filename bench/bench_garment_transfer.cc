// The pattern-driven transfer job (core/jobs/transfer_job.h, pattern mode) on the Korosteleva
// tee pair: tee A posed by the synthetic pose, transferred onto tee B. Sizes: as is (22.6k / 39.6k
// triangles), both subdivided once (90k / 158k: the issue's ~100k pair) and twice (361k / 634k:
// the ~400k pair). BM_GarmentTransferUncached: the whole job, correspondence included, no cache.
// BM_GarmentTransferNextPose: a new pose from the prepared correspondence (what a cache hit costs).
// Each stage's wall time is printed once per size. Issue goals on this 2-core machine: 100k
// uncached <= 4 s, next pose <= 150 ms; 400k uncached <= 30 s. The paper (Table 1, i7-7700K):
// trousers 116.9k / 86k faces 60.5 s; gowns 403.8k / 364.5k faces 507 s.

#include <chrono>
#include <cstdio>
#include <map>
#include <memory>

#include <benchmark/benchmark.h>

#include "bench/bench_data.h"
#include "core/geometry/subdivision.h"
#include "core/jobs/transfer_job.h"
#include "core/pattern/synthetic_pose.h"

namespace {

using tryon::jobs::MeshPtr;
using tryon::mesh::TriMesh;
namespace jobs = tryon::jobs;

struct Case {
  MeshPtr source, target, pose;
};

const Case* GetCase(int subdivisions) {
  static std::map<int, std::unique_ptr<Case>> cache;
  auto& slot = cache[subdivisions];
  if (slot) return slot.get();
  auto a = tryon::bench::LoadTee(tryon::bench::kTeeA);
  auto b = tryon::bench::LoadTee(tryon::bench::kTeeB);
  if (!a || !b) return nullptr;
  for (int i = 0; i < subdivisions; ++i) {
    *a = tryon::geometry::SubdivideMidpoint(*a);
    *b = tryon::geometry::SubdivideMidpoint(*b);
  }
  auto pose = std::make_shared<TriMesh>(*a);
  pose->positions = *tryon::pattern::SyntheticGarmentPose(*a);
  slot = std::make_unique<Case>(Case{std::make_shared<const TriMesh>(*std::move(a)),
                                     std::make_shared<const TriMesh>(*std::move(b)), pose});
  return slot.get();
}

jobs::TransferJobOptions Options() {
  jobs::TransferJobOptions options;
  options.mode = jobs::TransferMode::kPattern;
  return options;  // the mode's default smoothing (HC), as the service runs it
}

// `total_ms`: the job's wall time; what the stages do not cover (the quality figures computed
// between them, copies) is printed as "outside".
void PrintStages(const char* what, const jobs::RecordingObserver& observer, const Case& c,
                 double total_ms) {
  std::printf("%s: %d -> %d triangles:", what, c.source->num_faces(), c.target->num_faces());
  double staged = 0;
  for (const jobs::StageReport& r : observer.reports) {
    std::printf(" %s %.0f ms", r.name.c_str(), r.wall_ms);
    staged += r.wall_ms;
  }
  std::printf(" | total %.0f ms, outside the stages %.0f ms\n", total_ms, total_ms - staged);
  for (const jobs::StageReport& r : observer.reports) {
    if (r.name != "icp" && r.name != "pattern" && r.name != "match_triangles") continue;
    std::printf("  %s:", r.name.c_str());
    for (const auto& [k, v] : r.stats) std::printf(" %s=%g", k.c_str(), v);
    std::printf("\n");
  }
}

void BM_GarmentTransferUncached(benchmark::State& state) {
  const Case* c = GetCase(static_cast<int>(state.range(0)));
  if (c == nullptr) {
    state.SkipWithError("shared data missing: garments/korosteleva2021_tees");
    return;
  }
  jobs::TransferJobInput input;
  input.references.source_reference = c->source;
  input.references.target = c->target;
  input.source_deformed = {c->pose};
  bool printed = false;
  for (auto _ : state) {
    jobs::RecordingObserver observer;
    jobs::StageRunner runner(observer, tryon::util::NeverCancelled());
    const auto start = std::chrono::steady_clock::now();
    auto out = jobs::RunTransferJob(input, Options(), {}, runner);
    const double total_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    if (!out.ok()) {
      state.SkipWithError(std::string(out.status().message()).c_str());
      return;
    }
    if (!printed) PrintStages("uncached", observer, *c, total_ms);
    printed = true;
  }
  state.counters["source_tris"] = c->source->num_faces();
  state.counters["target_tris"] = c->target->num_faces();
}
BENCHMARK(BM_GarmentTransferUncached)
    ->Arg(0)
    ->Arg(1)
    ->Arg(2)
    ->ArgName("subdivisions")
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1)
    ->UseRealTime();

void BM_GarmentTransferNextPose(benchmark::State& state) {
  const Case* c = GetCase(static_cast<int>(state.range(0)));
  if (c == nullptr) {
    state.SkipWithError("shared data missing: garments/korosteleva2021_tees");
    return;
  }
  jobs::RecordingObserver observer;
  jobs::StageRunner runner(observer, tryon::util::NeverCancelled());
  jobs::TransferReferences references;
  references.source_reference = c->source;
  references.target = c->target;
  auto prepared = jobs::PrepareTransfer(references, Options(), {}, runner);
  if (!prepared.ok()) {
    state.SkipWithError(std::string(prepared.status().message()).c_str());
    return;
  }
  for (auto _ : state) {
    auto out = jobs::ApplyTransfer(*prepared, {c->pose}, Options(), runner);
    benchmark::DoNotOptimize(out);
  }
}
BENCHMARK(BM_GarmentTransferNextPose)
    ->Arg(0)
    ->Arg(1)
    ->ArgName("subdivisions")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
