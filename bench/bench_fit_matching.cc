// Garment fitting part 1 (segmentation, binding, body matching, transfer) at job scale: the
// MakeHuman body (13,380 vertices) as reference, its female macro morph as target, and a ~10.7k
// vertex garment (the female suit subdivided once, 8.6k vertices, plus the male suit, 2.1k),
// placed on the base body by the .mhclo refit. Target: part 1 <= 0.25 s (the whole fit job with
// relaxation <= 0.5 s on 2 cores; the paper takes 8.4-14.8 s).
//  - BM_Segment/0: skin-weight segmentation; /1: Morse segmentation (heat-method geodesics).
//  - BM_Bind: binding the garment to the reference body.
//  - BM_Match/0: shared topology; /1: the Morse-band parameterised match.
//  - BM_FitPart1/0: the whole part 1 with skin-weight segmentations and the shared-topology
//    match (a body made from the template); /1: Morse segmentation of both bodies and the
//    parameterised match (a body of other topology).

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <string>
#include <utility>

#include <benchmark/benchmark.h>

#include "core/body/makehuman_template.h"
#include "core/body/mhclo.h"
#include "core/body/morph_target.h"
#include "core/fitting/garment_binding.h"
#include "core/mesh/obj_io.h"

namespace {

using namespace tryon;  // NOLINT: a benchmark's brevity

std::string Data(const std::string& relative) {
  const char* env = std::getenv("TRYON_DATA");
  return std::string(env != nullptr ? env : TRYON_DATA_DIR) + "/" + relative;
}

// 4-1 midpoint subdivision (positions only; the fitting needs no UVs).
mesh::TriMesh Subdivide(const mesh::TriMesh& in) {
  mesh::TriMesh out;
  out.name = in.name + "_subdivided";
  std::map<std::pair<int, int>, int> midpoint;
  std::vector<Eigen::RowVector3d> points;
  for (int v = 0; v < in.num_vertices(); ++v) points.push_back(in.positions.row(v));
  auto mid = [&](int a, int b) {
    const auto key = std::minmax(a, b);
    auto [it, inserted] = midpoint.try_emplace(key, static_cast<int>(points.size()));
    if (inserted) points.push_back(0.5 * (in.positions.row(a) + in.positions.row(b)));
    return it->second;
  };
  out.faces.resize(4 * in.num_faces(), 3);
  for (int f = 0; f < in.num_faces(); ++f) {
    const int a = in.faces(f, 0), b = in.faces(f, 1), c = in.faces(f, 2);
    const int ab = mid(a, b), bc = mid(b, c), ca = mid(c, a);
    out.faces.row(4 * f) << a, ab, ca;
    out.faces.row(4 * f + 1) << ab, b, bc;
    out.faces.row(4 * f + 2) << ca, bc, c;
    out.faces.row(4 * f + 3) << ab, bc, ca;
  }
  out.positions.resize(points.size(), 3);
  for (size_t i = 0; i < points.size(); ++i) out.positions.row(i) = points[i];
  return out;
}

mesh::TriMesh Concatenate(const mesh::TriMesh& a, const mesh::TriMesh& b) {
  mesh::TriMesh out;
  out.name = "suits";
  out.positions.resize(a.num_vertices() + b.num_vertices(), 3);
  out.positions << a.positions, b.positions;
  out.faces.resize(a.num_faces() + b.num_faces(), 3);
  out.faces << a.faces, (b.faces.array() + a.num_vertices()).matrix();
  return out;
}

struct Fixture {
  body::BodyTemplate mh;
  mesh::TriMesh reference, target, garment;
  fitting::BodySegmentation reference_weights, target_weights, reference_morse, target_morse;
  bool ok = false;
};

const Fixture& GetFixture() {
  static const Fixture* fixture = [] {
    auto* f = new Fixture;
    auto mh = body::LoadMakeHumanTemplate(Data("makehuman"));
    auto base = mesh::ReadObj(Data("makehuman/base.obj"));
    auto morph =
        body::ReadMorphTarget(Data("makehuman/targets/macrodetails/caucasian-female-young.target"));
    if (!mh.ok() || !base.ok() || !morph.ok()) return f;
    f->mh = *std::move(mh);
    const mesh::Positions base_mm = 100.0 * base->positions;  // decimetres -> mm
    mesh::Positions target_mm = base_mm;
    if (!body::ApplyMorphTarget(*morph, 100.0, target_mm).ok()) return f;
    f->reference = f->mh.mesh;
    f->target = body::TemplateAtSourcePositions(f->mh, target_mm, "female");
    mesh::TriMesh suits[2];
    int i = 0;
    for (const char* suit : {"female_casualsuit01", "male_casualsuit02"}) {
      auto garment = body::ReadMhcloGarment(
          Data(std::string("makehuman/clothes/") + suit + "/" + suit + ".mhclo"));
      if (!garment.ok()) return f;
      auto placed = body::RefitMhclo(garment->binding, base_mm);
      if (!placed.ok()) return f;
      suits[i] = garment->mesh;
      suits[i++].positions = *placed;
    }
    f->garment = Concatenate(Subdivide(suits[0]), suits[1]);
    auto rw = fitting::SegmentBodyBySkinWeights(f->reference, f->mh.skeleton, f->mh.weights);
    auto tw = fitting::SegmentBodyBySkinWeights(f->target, f->mh.skeleton, f->mh.weights);
    auto rm = fitting::SegmentBodyByMorse(f->reference);
    auto tm = fitting::SegmentBodyByMorse(f->target);
    if (!rw.ok() || !tw.ok() || !rm.ok() || !tm.ok()) return f;
    f->reference_weights = *rw;
    f->target_weights = *tw;
    f->reference_morse = *rm;
    f->target_morse = *tm;
    f->ok = true;
    std::printf("garment %d vertices, bodies %d vertices\n", f->garment.num_vertices(),
                f->reference.num_vertices());
    return f;
  }();
  return *fixture;
}

#define REQUIRE_FIXTURE(state, f)                                   \
  if (!(f).ok) {                                                    \
    (state).SkipWithError("shared data missing or failed to load"); \
    return;                                                         \
  }

void BM_Segment(benchmark::State& state) {
  const Fixture& f = GetFixture();
  REQUIRE_FIXTURE(state, f);
  for (auto _ : state) {
    if (state.range(0) == 0) {
      benchmark::DoNotOptimize(
          fitting::SegmentBodyBySkinWeights(f.target, f.mh.skeleton, f.mh.weights));
    } else {
      benchmark::DoNotOptimize(fitting::SegmentBodyByMorse(f.target));
    }
  }
}
BENCHMARK(BM_Segment)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_Bind(benchmark::State& state) {
  const Fixture& f = GetFixture();
  REQUIRE_FIXTURE(state, f);
  for (auto _ : state) {
    benchmark::DoNotOptimize(fitting::BindGarment(f.garment, f.reference, f.reference_weights));
  }
}
BENCHMARK(BM_Bind)->Unit(benchmark::kMillisecond);

void BM_Match(benchmark::State& state) {
  const Fixture& f = GetFixture();
  REQUIRE_FIXTURE(state, f);
  fitting::BodyMatchingOptions options;
  options.force_parameterised = state.range(0) == 1;
  const auto& rs = options.force_parameterised ? f.reference_morse : f.reference_weights;
  const auto& ts = options.force_parameterised ? f.target_morse : f.target_weights;
  for (auto _ : state) {
    benchmark::DoNotOptimize(fitting::MatchBodies(f.reference, rs, f.target, ts, options));
  }
}
BENCHMARK(BM_Match)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_FitPart1(benchmark::State& state) {
  const Fixture& f = GetFixture();
  REQUIRE_FIXTURE(state, f);
  const bool parameterised = state.range(0) == 1;
  fitting::TransferOptions options;
  options.matching.force_parameterised = parameterised;
  fitting::TransferStats last;
  double segmentation = 0;
  for (auto _ : state) {
    const auto start = std::chrono::steady_clock::now();
    // Both bodies segmented in the job (a request brings both).
    auto rs = parameterised
                  ? fitting::SegmentBodyByMorse(f.reference)
                  : fitting::SegmentBodyBySkinWeights(f.reference, f.mh.skeleton, f.mh.weights);
    auto ts = parameterised
                  ? fitting::SegmentBodyByMorse(f.target)
                  : fitting::SegmentBodyBySkinWeights(f.target, f.mh.skeleton, f.mh.weights);
    segmentation = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    auto out = fitting::TransferGarment(f.garment, f.reference, *rs, f.target, *ts, options);
    if (!out.ok()) {
      state.SkipWithError(std::string(out.status().message()).c_str());
      return;
    }
    last = out->stats;
  }
  state.counters["seg_ms"] = 1e3 * segmentation;
  state.counters["bind_ms"] = 1e3 * last.seconds_binding;
  state.counters["match_ms"] = 1e3 * last.seconds_matching;
  state.counters["transfer_ms"] = 1e3 * last.seconds_transfer;
  state.counters["valid"] = last.num_valid;
  state.counters["garment_v"] = last.num_vertices;
}
BENCHMARK(BM_FitPart1)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
