// The whole `fit` job (validate, segment, transfer, smooth_field, push_out, relax, repair,
// unfold, quality) on
// real data: the Korosteleva tee (11.4k vertices, draped on the SMPL template body, 6.9k
// vertices) onto
//  - BM_FitJob/0: the same body 8% wider and deeper (shared topology: the direct vertex match);
//  - BM_FitJob/1: the MakeHuman body (13.4k vertices; other topology and pose: Morse
//    segmentation of both, the parameterised match and the body registration);
//  - BM_FitJob/2: the size: MakeHuman's female suit midpoint-subdivided once (8.6k
//    vertices), placed on the base body by its .mhclo, onto the female macro body (13.4k
//    vertices, shared topology).
// A second argument of 1 passes a relaxation cache (the server's): every iteration after the
// first takes the garment's prepared relaxation from it, as a shop's next body would.
// Goal (issue 4): <= 0.5 s for a 10k-vertex garment and 13-20k-vertex bodies; the paper's Table 1
// gives 8.4-14.8 s. Counters: each stage's wall time in ms (of the last iteration), and the
// flipped triangles before and after the fold opening.

#include <cstdio>
#include <memory>
#include <string>

#include <benchmark/benchmark.h>

#include "bench/bench_data.h"
#include "core/body/makehuman_template.h"
#include "core/body/mhclo.h"
#include "core/body/morph_target.h"
#include "core/geometry/subdivision.h"
#include "core/jobs/fit_job.h"
#include "core/jobs/stage_runner.h"

namespace {

using namespace tryon;  // NOLINT: a benchmark's brevity

struct Inputs {
  std::shared_ptr<const mesh::TriMesh> smpl, tee, wider, makehuman;
  std::shared_ptr<const mesh::TriMesh> base, suit, female;  // BM_FitJob/2
};

// The template's body mesh with its vertices from all of base.obj's (same order as `full`).
std::shared_ptr<const mesh::TriMesh> BodyFrom(const body::BodyTemplate& mh,
                                              const mesh::Positions& full, const char* name) {
  return std::make_shared<const mesh::TriMesh>(body::TemplateAtSourcePositions(mh, full, name));
}

const Inputs* Load() {
  static const Inputs* inputs = []() -> const Inputs* {
    const std::string data = TRYON_DATA_DIR;
    auto smpl = mesh::ReadObj(data + "/garments/pattern_generator/bodies/f_smpl_template.obj");
    auto tee = bench::LoadTee(bench::kTeeA);
    auto mh = body::LoadMakeHumanTemplate(data + "/makehuman");
    if (!smpl.ok() || tee == nullptr || !mh.ok()) return nullptr;
    smpl->name = "f_smpl_template";
    smpl->positions *= 1000.0;  // metres -> mm
    tee->positions *= 10.0;     // cm -> mm
    auto wider = std::make_shared<mesh::TriMesh>(*smpl);
    const Eigen::RowVector3d centre = wider->positions.colwise().mean();
    for (int axis : {0, 2}) {
      wider->positions.col(axis) =
          (wider->positions.col(axis).array() - centre[axis]) * 1.08 + centre[axis];
    }
    auto base = mesh::ReadObj(data + "/makehuman/base.obj");
    auto morph = body::ReadMorphTarget(
        data + "/makehuman/targets/macrodetails/caucasian-female-young.target");
    auto suit = body::ReadMhcloGarment(
        data + "/makehuman/clothes/female_casualsuit01/female_casualsuit01.mhclo");
    if (!base.ok() || !morph.ok() || !suit.ok()) return nullptr;
    const mesh::Positions base_mm = 100.0 * base->positions;  // decimetres -> mm
    mesh::Positions female_mm = base_mm;
    auto placed = body::RefitMhclo(suit->binding, base_mm);
    if (!body::ApplyMorphTarget(*morph, 100.0, female_mm).ok() || !placed.ok()) return nullptr;
    mesh::TriMesh suit_on_base = suit->mesh;
    suit_on_base.positions = *placed;
    auto* out = new Inputs;
    out->base = BodyFrom(*mh, base_mm, "makehuman_base");
    out->female = BodyFrom(*mh, female_mm, "female");
    out->suit = std::make_shared<const mesh::TriMesh>(geometry::SubdivideMidpoint(suit_on_base));
    out->smpl = std::make_shared<const mesh::TriMesh>(*std::move(smpl));
    out->tee = std::move(tee);
    out->wider = std::move(wider);
    out->makehuman = std::make_shared<const mesh::TriMesh>(mh->mesh);
    return out;
  }();
  return inputs;
}

void BM_FitJob(benchmark::State& state) {
  const Inputs* in = Load();
  if (in == nullptr) {
    state.SkipWithError("shared data missing");
    return;
  }
  const jobs::FitJobInput input =
      state.range(0) == 0   ? jobs::FitJobInput{in->smpl, in->tee, in->wider}
      : state.range(0) == 1 ? jobs::FitJobInput{in->smpl, in->tee, in->makehuman}
                            : jobs::FitJobInput{in->base, in->suit, in->female};
  jobs::RecordingObserver observer;
  jobs::RelaxationCache cache(256 << 20);
  jobs::FitCaches caches;
  if (state.range(1) == 1) caches.relaxations = &cache;
  for (auto _ : state) {
    observer.reports.clear();
    jobs::StageRunner runner(observer, util::NeverCancelled());
    auto out = jobs::RunFitJob(input, {}, runner, caches);
    if (!out.ok()) {
      state.SkipWithError(std::string(out.status().message()).c_str());
      return;
    }
    benchmark::DoNotOptimize(out->garment.positions.data());
  }
  for (const jobs::StageReport& r : observer.reports) {
    state.counters[r.name] = r.wall_ms;
    // What the repair stages found and left: the flips behind their cost.
    if (r.name == "unfold") {
      for (const auto& [key, value] : r.stats) {
        if (key == "flipped_before" || key == "flipped_after") state.counters[key] = value;
      }
    }
  }
  state.counters["relaxation_cache_hits"] = static_cast<double>(cache.stats().hits);
  state.counters["garment_vertices"] = input.garment->num_vertices();
  state.counters["target_vertices"] = input.target_body->num_vertices();
}
BENCHMARK(BM_FitJob)
    ->Args({0, 0})
    ->Args({1, 0})
    ->Args({2, 0})
    ->Args({2, 1})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0);

}  // namespace

BENCHMARK_MAIN();
