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

#include "core/mesh/obj_io.h"
#include "core/pattern/pattern_correspondence.h"
#include "core/pattern/vertex_labels.h"

namespace {

using tryon::mesh::TriMesh;
namespace pattern = tryon::pattern;

// One 1-to-4 midpoint subdivision of positions and of the UV wedges (each UV edge split at its
// own midpoint, so seams stay seams); children keep their parent's face label.
TriMesh Subdivide(const TriMesh& m) {
  TriMesh out;
  out.name = m.name + "_x4";
  out.label_names = m.label_names;
  std::map<std::pair<int, int>, int> vertex_mid, uv_mid;
  std::vector<Eigen::RowVector3d> positions;
  std::vector<Eigen::RowVector2d> uvs;
  for (int v = 0; v < m.num_vertices(); ++v) positions.push_back(m.positions.row(v));
  for (int u = 0; u < m.uvs.rows(); ++u) uvs.push_back(m.uvs.row(u));
  auto mid = [](auto& table, auto& points, int a, int b) {
    const std::pair<int, int> key(std::min(a, b), std::max(a, b));
    auto it = table.find(key);
    if (it != table.end()) return it->second;
    points.push_back(0.5 * (points[a] + points[b]));
    return table[key] = static_cast<int>(points.size()) - 1;
  };
  std::vector<std::array<int, 3>> faces, uv_faces;
  for (int f = 0; f < m.num_faces(); ++f) {
    const int a = m.faces(f, 0), b = m.faces(f, 1), c = m.faces(f, 2);
    const int ab = mid(vertex_mid, positions, a, b), bc = mid(vertex_mid, positions, b, c),
              ca = mid(vertex_mid, positions, c, a);
    const int ua = m.uv_faces(f, 0), ub = m.uv_faces(f, 1), uc = m.uv_faces(f, 2);
    const int uab = mid(uv_mid, uvs, ua, ub), ubc = mid(uv_mid, uvs, ub, uc),
              uca = mid(uv_mid, uvs, uc, ua);
    faces.insert(faces.end(), {{a, ab, ca}, {ab, b, bc}, {ca, bc, c}, {ab, bc, ca}});
    uv_faces.insert(uv_faces.end(),
                    {{ua, uab, uca}, {uab, ub, ubc}, {uca, ubc, uc}, {uab, ubc, uca}});
    for (int k = 0; k < 4; ++k) out.face_labels.push_back(m.face_labels[f]);
  }
  out.positions.resize(static_cast<Eigen::Index>(positions.size()), 3);
  for (size_t i = 0; i < positions.size(); ++i) out.positions.row(i) = positions[i];
  out.uvs.resize(static_cast<Eigen::Index>(uvs.size()), 2);
  for (size_t i = 0; i < uvs.size(); ++i) out.uvs.row(i) = uvs[i];
  out.faces.resize(static_cast<Eigen::Index>(faces.size()), 3);
  out.uv_faces.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t i = 0; i < faces.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      out.faces(i, k) = faces[i][k];
      out.uv_faces(i, k) = uv_faces[i][k];
    }
  }
  return out;
}

struct Pair {
  TriMesh source, target;
};

const Pair* GetPair(bool subdivided) {
  static std::map<bool, std::unique_ptr<Pair>> cache;
  auto& slot = cache[subdivided];
  if (slot) return slot.get();
  auto load = [](const std::string& id) -> std::unique_ptr<TriMesh> {
    const std::string base =
        std::string(TRYON_DATA_DIR) + "/garments/korosteleva2021_tees/" + id + "/" + id;
    auto mesh = tryon::mesh::ReadObj(base + "_sim.obj");  // centimetres, as its UVs
    auto labels = pattern::ReadVertexLabels(base + "_sim_segmentation.txt");
    if (!mesh.ok() || !labels.ok()) return nullptr;
    if (!pattern::ApplyVertexLabels(*labels, &*mesh).ok()) return nullptr;
    return std::make_unique<TriMesh>(*std::move(mesh));
  };
  auto a = load("tee_0ADQ2LDQJA");
  auto b = load("tee_0AZKWACRSY");
  if (!a || !b) return nullptr;
  slot = std::make_unique<Pair>();
  slot->source = subdivided ? Subdivide(*a) : *a;
  slot->target = subdivided ? Subdivide(*b) : *b;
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
