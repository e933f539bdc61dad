// Body template and posing on the MakeHuman base body (13,380 vertices, 163 bones, up to 9
// influences): LoadMakeHumanTemplate (OBJ + two JSON files), Encode/DecodeTemplate (the project's
// Draco template file), linear blend skinning (bone transforms + skinning; target: <= 2 ms), and
// one walk1.bvh frame to a Pose.

#include <memory>
#include <string>

#include <benchmark/benchmark.h>

#include "core/body/bvh.h"
#include "core/body/makehuman_template.h"
#include "core/body/skinning.h"
#include "core/body/template_file.h"

namespace {

using tryon::body::BodyTemplate;

const std::string kMakeHuman = std::string(TRYON_DATA_DIR) + "/makehuman";

// The template, loaded once; nullptr (and the error in `error`) when the data is missing.
const BodyTemplate* GetBody(std::string& error) {
  static std::unique_ptr<BodyTemplate> body;
  static std::string load_error;
  static bool tried = false;
  if (!tried) {
    tried = true;
    auto loaded = tryon::body::LoadMakeHumanTemplate(kMakeHuman);
    if (loaded.ok()) {
      body = std::make_unique<BodyTemplate>(*std::move(loaded));
    } else {
      load_error = std::string(loaded.status().message());
    }
  }
  error = load_error;
  return body.get();
}

// The template, or nullptr after marking the benchmark skipped with the load error.
const BodyTemplate* BodyOrSkip(benchmark::State& state) {
  std::string error;
  const BodyTemplate* body = GetBody(error);
  if (body == nullptr) state.SkipWithError(error.c_str());
  return body;
}

void BM_LoadMakeHumanTemplate(benchmark::State& state) {
  for (auto _ : state) {
    auto body = tryon::body::LoadMakeHumanTemplate(kMakeHuman);
    if (!body.ok()) {
      state.SkipWithError(std::string(body.status().message()).c_str());
      return;
    }
    benchmark::DoNotOptimize(body->mesh.positions.data());
  }
}

void BM_EncodeTemplate(benchmark::State& state) {
  const BodyTemplate* body = BodyOrSkip(state);
  if (body == nullptr) return;
  size_t bytes = 0;
  for (auto _ : state) {
    auto encoded = tryon::body::EncodeTemplate(*body);
    bytes = encoded->size();
    benchmark::DoNotOptimize(encoded->data());
  }
  state.counters["bytes"] = static_cast<double>(bytes);
}

void BM_DecodeTemplate(benchmark::State& state) {
  const BodyTemplate* body = BodyOrSkip(state);
  if (body == nullptr) return;
  const std::string bytes = *tryon::body::EncodeTemplate(*body);
  for (auto _ : state) {
    auto decoded = tryon::body::DecodeTemplate(bytes, "makehuman.drc");
    if (!decoded.ok()) {
      state.SkipWithError(std::string(decoded.status().message()).c_str());
      return;
    }
    benchmark::DoNotOptimize(decoded->mesh.positions.data());
  }
}

// A walk frame's pose: bone transforms + skinning of all vertices per iteration.
void BM_SkinBody(benchmark::State& state) {
  const BodyTemplate* body = BodyOrSkip(state);
  if (body == nullptr) return;
  auto bvh = tryon::body::ReadBvh(kMakeHuman + "/poses/walk1.bvh");
  if (!bvh.ok()) {
    state.SkipWithError(std::string(bvh.status().message()).c_str());
    return;
  }
  const tryon::body::Pose pose = tryon::body::PoseFromBvhFrame(*bvh, 7, body->skeleton)->pose;
  tryon::mesh::Positions out;
  for (auto _ : state) {
    auto transforms = tryon::body::ComputeBoneTransforms(body->skeleton, pose);
    const absl::Status status =
        tryon::body::SkinPositions(body->mesh.positions, body->weights, *transforms, out);
    benchmark::DoNotOptimize(status.ok());
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["vertices"] = body->mesh.num_vertices();
}

void BM_BvhFrameToPose(benchmark::State& state) {
  const BodyTemplate* body = BodyOrSkip(state);
  if (body == nullptr) return;
  auto bvh = tryon::body::ReadBvh(kMakeHuman + "/poses/walk1.bvh");
  if (!bvh.ok()) {
    state.SkipWithError(std::string(bvh.status().message()).c_str());
    return;
  }
  const auto retargeter = tryon::body::BvhRetargeter::Create(*bvh, body->skeleton);
  int frame = 0;
  for (auto _ : state) {
    auto pose = retargeter->PoseAt(frame);
    frame = (frame + 1) % bvh->num_frames();
    benchmark::DoNotOptimize(pose->rotations.data());
  }
}

}  // namespace

BENCHMARK(BM_LoadMakeHumanTemplate)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_EncodeTemplate)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_DecodeTemplate)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SkinBody)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_BvhFrameToPose)->Unit(benchmark::kMicrosecond);

BENCHMARK_MAIN();
