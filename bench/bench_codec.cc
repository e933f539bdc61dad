// Codec benchmarks: what the service spends moving a mesh in and out (Draco decode/encode of
// order-preserving lossless meshes, glTF binaries for the web) and what the CLI spends reading OBJ.

#include <benchmark/benchmark.h>

#include "core/geometry/mesh_normals.h"
#include "core/geometry/primitives.h"
#include "core/mesh/draco_codec.h"
#include "core/mesh/gltf_codec.h"
#include "core/mesh/obj_io.h"

namespace {

using tryon::mesh::TriMesh;

// A sleeve-like tube with per-wedge UVs and labels, 2 x around x along triangles.
TriMesh Tube(int64_t triangles) {
  const int along = static_cast<int>(std::sqrt(static_cast<double>(triangles) / 2.0 * 1.25));
  const int around = static_cast<int>(triangles / (2 * along));
  return tryon::geometry::MakeTube(around, along, 50, 600);
}

void BM_DracoEncode(benchmark::State& state) {
  const TriMesh mesh = Tube(state.range(0));
  tryon::mesh::DracoEncodeOptions options;
  options.sequential = state.range(1) == 1;
  size_t bytes = 0;
  for (auto _ : state) {
    auto encoded = tryon::mesh::EncodeDraco(mesh, options);
    bytes = encoded->size();
    benchmark::DoNotOptimize(encoded);
  }
  state.counters["faces"] = mesh.num_faces();
  state.counters["bytes"] = static_cast<double>(bytes);
}
BENCHMARK(BM_DracoEncode)
    ->ArgsProduct({{100'000, 400'000}, {1, 0}})
    ->ArgNames({"tris", "sequential"})
    ->Unit(benchmark::kMillisecond);

void BM_DracoDecode(benchmark::State& state) {
  const TriMesh mesh = Tube(state.range(0));
  tryon::mesh::DracoEncodeOptions options;
  options.sequential = state.range(1) == 1;
  const std::string bytes = *tryon::mesh::EncodeDraco(mesh, options);
  for (auto _ : state) {
    auto decoded = tryon::mesh::DecodeDraco(bytes, "bench");
    benchmark::DoNotOptimize(decoded);
  }
  state.counters["faces"] = mesh.num_faces();
}
BENCHMARK(BM_DracoDecode)
    ->ArgsProduct({{100'000, 400'000}, {1, 0}})
    ->ArgNames({"tris", "sequential"})
    ->Unit(benchmark::kMillisecond);

// A result as the server writes it for MESH_FORMAT_GLB: normals computed (a deformed result has
// none), then Draco's glTF encoder, compressed (arg 1) or plain.
void BM_GlbEncode(benchmark::State& state) {
  const TriMesh mesh = Tube(state.range(0));
  tryon::mesh::GlbOptions options;
  options.draco = state.range(1) == 1;
  size_t bytes = 0;
  for (auto _ : state) {
    TriMesh shaded = mesh;
    shaded.normals = tryon::geometry::VertexNormals(mesh.positions, mesh.faces);
    auto encoded = tryon::mesh::EncodeGlb(shaded, options);
    bytes = encoded->size();
    benchmark::DoNotOptimize(encoded);
  }
  state.counters["faces"] = mesh.num_faces();
  state.counters["bytes"] = static_cast<double>(bytes);
}
BENCHMARK(BM_GlbEncode)
    ->ArgsProduct({{100'000}, {1, 0}})
    ->ArgNames({"tris", "draco"})
    ->Unit(benchmark::kMillisecond);

void BM_GlbDecode(benchmark::State& state) {
  const TriMesh mesh = Tube(state.range(0));
  const std::string bytes = *tryon::mesh::EncodeGlb(mesh);
  for (auto _ : state) {
    auto decoded = tryon::mesh::DecodeGlb(bytes, "bench");
    benchmark::DoNotOptimize(decoded);
  }
  state.counters["faces"] = mesh.num_faces();
}
BENCHMARK(BM_GlbDecode)->Arg(100'000)->ArgName("tris")->Unit(benchmark::kMillisecond);

void BM_ParseObj(benchmark::State& state) {
  const std::string text = tryon::mesh::FormatObj(Tube(state.range(0)));
  for (auto _ : state) {
    auto parsed = tryon::mesh::ParseObj(text, "bench");
    benchmark::DoNotOptimize(parsed);
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * text.size()));
}
BENCHMARK(BM_ParseObj)->Arg(100'000)->ArgName("tris")->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
