// Deformation transfer (Sumner & Popovic 2004) at garment scale: Prepare (assembly + sparse
// LDLT factorisation, once per target), Apply (one later pose: right-hand side + back-
// substitution) and ComputeDeformationGradients, on closed torus meshes of ~100k and ~400k
// triangles with a smooth bend-and-twist pose. Second argument: 1 = fourth vertices eliminated
// (the default, V unknowns), 0 = Sumner's V + F unknowns.
// Targets (issue): 100k triangles factor <= 0.5 s, a later pose <= 50 ms.

#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <utility>

#include <benchmark/benchmark.h>

#include "bench/bench_data.h"
#include "core/geometry/primitives.h"
#include "core/mesh/obj_io.h"
#include "core/transfer/deformation_transfer.h"

namespace {

using tryon::mesh::Positions;
using tryon::mesh::TriMesh;
using tryon::transfer::DeformationGradients;
using tryon::transfer::DeformationTransfer;
using tryon::transfer::DeformationTransferOptions;

struct Fixture {
  TriMesh mesh;
  Positions deformed;
};

const Fixture& GetFixture(int triangles) {
  static std::map<int, std::unique_ptr<Fixture>> fixtures;
  auto& slot = fixtures[triangles];
  if (!slot) {
    slot = std::make_unique<Fixture>();
    slot->mesh = tryon::geometry::MakeMeshWithTriangles(triangles);
    slot->deformed = tryon::bench::BendAndTwist(slot->mesh.positions);
  }
  return *slot;
}

std::shared_ptr<const DeformationTransfer> GetPrepared(int triangles, bool eliminate) {
  static std::map<std::pair<int, bool>, std::shared_ptr<const DeformationTransfer>> prepared;
  auto& slot = prepared[{triangles, eliminate}];
  if (!slot) {
    slot = *DeformationTransfer::Prepare(GetFixture(triangles).mesh, {},
                                         {.eliminate_fourth_vertices = eliminate});
  }
  return slot;
}

void SetCounters(benchmark::State& state, const DeformationTransfer& dt) {
  state.counters["vertices"] = dt.num_vertices();
  state.counters["faces"] = dt.num_faces();
  state.counters["unknowns"] = dt.num_unknowns();
  state.counters["factor_nnz"] = static_cast<double>(dt.factor_nonzeros());
  state.counters["memory_MB"] = static_cast<double>(dt.memory_bytes()) / 1e6;
}

void BM_Prepare(benchmark::State& state) {
  const Fixture& fixture = GetFixture(static_cast<int>(state.range(0)));
  const DeformationTransferOptions options{.eliminate_fourth_vertices = state.range(1) != 0};
  std::shared_ptr<const DeformationTransfer> dt;
  for (auto _ : state) {
    auto prepared = DeformationTransfer::Prepare(fixture.mesh, {}, options);
    if (!prepared.ok()) {
      state.SkipWithError(std::string(prepared.status().message()).c_str());
      return;
    }
    dt = *std::move(prepared);
    benchmark::DoNotOptimize(dt.get());
  }
  SetCounters(state, *dt);
}

void BM_Apply(benchmark::State& state) {
  const int triangles = static_cast<int>(state.range(0));
  const Fixture& fixture = GetFixture(triangles);
  const auto dt = GetPrepared(triangles, state.range(1) != 0);
  const DeformationGradients gradients = *tryon::transfer::ComputeDeformationGradients(
      fixture.mesh.positions, fixture.deformed, fixture.mesh.faces);
  for (auto _ : state) {
    auto result = dt->Apply(gradients);
    if (!result.ok()) {
      state.SkipWithError(std::string(result.status().message()).c_str());
      return;
    }
    benchmark::DoNotOptimize(result->data());
  }
  SetCounters(state, *dt);
}

// Apply including the source gradients and component offsets (what a same-topology job does).
void BM_ApplySameTopology(benchmark::State& state) {
  const int triangles = static_cast<int>(state.range(0));
  const Fixture& fixture = GetFixture(triangles);
  const auto dt = GetPrepared(triangles, state.range(1) != 0);
  for (auto _ : state) {
    auto result = dt->ApplySameTopology(fixture.mesh.positions, fixture.deformed);
    if (!result.ok()) {
      state.SkipWithError(std::string(result.status().message()).c_str());
      return;
    }
    benchmark::DoNotOptimize(result->data());
  }
}

void BM_ComputeDeformationGradients(benchmark::State& state) {
  const Fixture& fixture = GetFixture(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    auto gradients = tryon::transfer::ComputeDeformationGradients(
        fixture.mesh.positions, fixture.deformed, fixture.mesh.faces);
    benchmark::DoNotOptimize(gradients->data());
  }
  state.counters["faces"] = fixture.mesh.num_faces();
}

// The real MakeHuman body (19k vertices, 37k triangles, 154 components), skipped when the shared
// data is missing. Units do not matter for the timing (base.obj is in decimetres).
void BM_MakeHumanPrepare(benchmark::State& state) {
  const std::string path = std::string(TRYON_DATA_DIR) + "/makehuman/base.obj";
  if (!std::filesystem::exists(path)) {
    state.SkipWithError(("shared data missing: " + path).c_str());
    return;
  }
  const auto base = tryon::mesh::ReadObj(path);
  if (!base.ok()) {
    state.SkipWithError(std::string(base.status().message()).c_str());
    return;
  }
  std::shared_ptr<const DeformationTransfer> dt;
  for (auto _ : state) {
    dt = *DeformationTransfer::Prepare(*base);
    benchmark::DoNotOptimize(dt.get());
  }
  SetCounters(state, *dt);
  state.counters["components"] = dt->num_components();
}

BENCHMARK(BM_Prepare)
    ->ArgsProduct({{100000, 400000}, {1, 0}})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0);
BENCHMARK(BM_Apply)->ArgsProduct({{100000, 400000}, {1, 0}})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ApplySameTopology)
    ->ArgsProduct({{100000, 400000}, {1}})
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MakeHumanPrepare)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ComputeDeformationGradients)->Arg(100000)->Arg(400000)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
