// Correspondence between meshes of different topology (Sumner & Popovic 2004, section 5) and the
// transfer through it: NonRigidIcp + BuildTriangleCorrespondence + CorrespondenceTransfer::
// Prepare once per (source, target) pair ("correspondence"), then one Apply per pose.
// Meshes: closed tori of different resolutions (so different vertex counts and triangulations);
// the target is the torus stretched, sheared and waved by a smooth map, the markers are source
// vertices spread evenly and the target vertex nearest to where that map sends them.
// Arguments: source triangles, target triangles, markers, and for the correspondence the
// fourth-vertex mode (0 = Sumner's unknowns, 1 = kFromPositions).
// Targets: 14k -> 10k triangles with 55 markers (the size of Sumner's cat -> lion): correspondence
// <= 0.6 s, pose <= 25 ms (issue 14); 20k -> 45k triangles with ~100 markers: correspondence
// <= 3 s, pose <= 50 ms; garment-sized 100k -> 100k with dense markers: the whole thing <= ~2 s.
// The real-data counterpart (accuracy, and the ICP time of each mode) is
// tests/core/correspondence/marker_fidelity_test.cc.

#include <time.h>

#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <string>
#include <tuple>

#include <benchmark/benchmark.h>

#include "bench/bench_data.h"
#include "core/correspondence/correspondence_transfer.h"
#include "core/correspondence/nonrigid_icp.h"
#include "core/correspondence/triangle_correspondence.h"
#include "core/geometry/point_index.h"
#include "core/geometry/primitives.h"

namespace {

using tryon::correspondence::CorrespondenceTransfer;
using tryon::correspondence::Marker;
using tryon::mesh::Positions;
using tryon::mesh::TriMesh;

// A torus of major radius 300 and minor radius 100 with about `triangles` triangles; `ratio`
// major segments per minor segment (changing it changes the triangulation, not just the count).
TriMesh Torus(int triangles, double ratio) {
  const int minor =
      std::max(3, static_cast<int>(std::lround(std::sqrt(triangles / (2.0 * ratio)))));
  const int major = std::max(3, static_cast<int>(std::lround(triangles / (2.0 * minor))));
  return tryon::geometry::MakeTorus(major, minor, 300.0, 100.0);
}

Eigen::RowVector3d Warp(const Eigen::RowVector3d& p) {
  return {1.15 * p.x() + 0.1 * p.y(), p.y() + 15.0 * std::sin(p.x() / 80.0), 0.9 * p.z()};
}

struct Fixture {
  TriMesh source, target;
  std::vector<Marker> markers;
  Positions posed;
};

const Fixture& GetFixture(int source_triangles, int target_triangles, int markers) {
  static std::map<std::tuple<int, int, int>, std::unique_ptr<Fixture>> fixtures;
  auto& slot = fixtures[{source_triangles, target_triangles, markers}];
  if (!slot) {
    slot = std::make_unique<Fixture>();
    slot->source = Torus(source_triangles, 2.0);
    slot->source.name = "source torus";
    slot->target = Torus(target_triangles, 2.6);
    slot->target.name = "target torus";
    for (int v = 0; v < slot->target.num_vertices(); ++v) {
      slot->target.positions.row(v) = Warp(slot->target.positions.row(v));
    }
    const tryon::geometry::PointIndex3 index(slot->target.positions);
    const int n = slot->source.num_vertices();
    const int count = std::min(markers, n);
    for (int k = 0; k < count; ++k) {
      const int v = static_cast<int>(static_cast<int64_t>(k) * n / count);
      const Eigen::Vector3d q = Warp(slot->source.positions.row(v)).transpose();
      slot->markers.push_back({v, index.Nearest(q)});
    }
    slot->posed = tryon::bench::BendAndTwist(slot->source.positions);
  }
  return *slot;
}

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

// Process CPU seconds (all threads): the figure that matters on a shared, oversubscribed machine.
double CpuNow() {
  timespec t;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

struct Prepared {
  std::shared_ptr<const CorrespondenceTransfer> transfer;
  tryon::correspondence::NonRigidIcpResult icp;
  tryon::correspondence::TriangleCorrespondence pairs;
  double icp_s = 0, pairs_s = 0, prepare_s = 0;
  double icp_cpu = 0, pairs_cpu = 0, prepare_cpu = 0;
};

absl::StatusOr<Prepared> Correspond(const Fixture& f, bool lagged) {
  Prepared out;
  auto t0 = std::chrono::steady_clock::now();
  double c0 = CpuNow();
  tryon::correspondence::NonRigidIcpOptions options;
  options.fourth_vertices = lagged ? tryon::correspondence::FourthVertices::kFromPositions
                                   : tryon::correspondence::FourthVertices::kUnknowns;
  auto icp = tryon::correspondence::NonRigidIcp(f.source, f.target, f.markers, options);
  if (!icp.ok()) return icp.status();
  out.icp = *std::move(icp);
  out.icp_s = Seconds(t0);
  out.icp_cpu = CpuNow() - c0;
  t0 = std::chrono::steady_clock::now();
  c0 = CpuNow();
  TriMesh deformed = f.source;
  deformed.positions = out.icp.deformed;
  auto pairs = tryon::correspondence::BuildTriangleCorrespondence(deformed, f.target);
  if (!pairs.ok()) return pairs.status();
  out.pairs = *std::move(pairs);
  out.pairs_s = Seconds(t0);
  out.pairs_cpu = CpuNow() - c0;
  t0 = std::chrono::steady_clock::now();
  c0 = CpuNow();
  auto transfer =
      CorrespondenceTransfer::Prepare(f.target, f.source.faces, f.source.num_vertices(), out.pairs);
  if (!transfer.ok()) return transfer.status();
  out.transfer = *std::move(transfer);
  out.prepare_s = Seconds(t0);
  out.prepare_cpu = CpuNow() - c0;
  return out;
}

void BM_Correspondence(benchmark::State& state) {
  const Fixture& f = GetFixture(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)),
                                static_cast<int>(state.range(2)));
  Prepared last;
  for (auto _ : state) {
    auto prepared = Correspond(f, state.range(3) != 0);
    if (!prepared.ok()) {
      state.SkipWithError(std::string(prepared.status().message()).c_str());
      return;
    }
    last = *std::move(prepared);
  }
  state.counters["src_tris"] = f.source.num_faces();
  state.counters["tgt_tris"] = f.target.num_faces();
  state.counters["markers"] = static_cast<double>(f.markers.size());
  state.counters["icp_s"] = last.icp_s;
  state.counters["pairs_s"] = last.pairs_s;
  state.counters["prepare_s"] = last.prepare_s;
  state.counters["icp_cpu"] = last.icp_cpu;
  state.counters["pairs_cpu"] = last.pairs_cpu;
  state.counters["prepare_cpu"] = last.prepare_cpu;
  state.counters["free"] = f.source.num_vertices() - static_cast<double>(f.markers.size());
  state.counters["factorizations"] = last.icp.factorizations;
  state.counters["cg_iters"] = last.icp.cg_iterations;
  state.counters["dist0_mm"] = last.icp.mean_distance.front();
  state.counters["dist_mm"] = last.icp.mean_distance.back();
  state.counters["unmatched_tgt"] = last.pairs.unmatched_target_faces;
  state.counters["pairs"] = static_cast<double>(last.pairs.pairs.size());
  state.counters["memory_MB"] = static_cast<double>(last.transfer->memory_bytes()) / 1e6;
}

void BM_Apply(benchmark::State& state) {
  const Fixture& f = GetFixture(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)),
                                static_cast<int>(state.range(2)));
  static std::map<const Fixture*, std::shared_ptr<const CorrespondenceTransfer>> cache;
  auto& transfer = cache[&f];
  if (!transfer) {
    auto prepared = Correspond(f, false);  // the default mode: Sumner's unknowns
    if (!prepared.ok()) {
      state.SkipWithError(std::string(prepared.status().message()).c_str());
      return;
    }
    transfer = prepared->transfer;
  }
  for (auto _ : state) {
    auto out = transfer->Apply(f.source.positions, f.posed);
    if (!out.ok()) {
      state.SkipWithError(std::string(out.status().message()).c_str());
      return;
    }
    benchmark::DoNotOptimize(out->data());
  }
}

BENCHMARK(BM_Correspondence)
    ->Args({14000, 10000, 55, 0})
    ->Args({14000, 10000, 55, 1})
    ->Args({20000, 45000, 100, 0})
    ->Args({20000, 45000, 100, 1})
    ->Args({100000, 100000, 45000, 0})
    ->Args({100000, 100000, 45000, 1})
    ->Args({100000, 100000, 5000, 0})
    ->Args({100000, 100000, 5000, 1})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1);
BENCHMARK(BM_Apply)
    ->Args({14000, 10000, 55})
    ->Args({20000, 45000, 100})
    ->Args({100000, 100000, 5000})
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
