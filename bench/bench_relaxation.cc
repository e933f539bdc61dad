// Abnormality resolution of the fitting job (part 2), stage by stage, at the job's target size:
// the MakeHuman casual suit, placed on the base body with its .mhclo binding and subdivided once
// (2,197 -> 8,630 vertices, 16,944 triangles), on the 13,380-vertex base body (26,756 triangles)
// widened by measure-waist-circ-incr, so that about a third of it is inside. 2% of its vertices are
// flagged invalid and scrambled by up to 30 mm. Budget (brief): the whole fit job <= 0.5 s for a
// 10k-vertex garment on 2 cores, so <= ~0.2 s for these stages together.

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <memory>
#include <numeric>
#include <random>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <benchmark/benchmark.h>

#include "core/body/makehuman_template.h"
#include "core/body/morph_target.h"
#include "core/fitting/cloth_relaxation.h"
#include "core/fitting/field_smoothing.h"
#include "core/fitting/fit_quality.h"
#include "core/fitting/penetration.h"
#include "core/geometry/triangle_index.h"
#include "core/mesh/obj_io.h"

namespace {

using tryon::mesh::Positions;
using tryon::mesh::TriMesh;
namespace fitting = tryon::fitting;

const std::string kMakeHuman = std::string(TRYON_DATA_DIR) + "/makehuman";
const std::string kSuitDir = "/clothes/female_casualsuit01/";

// The .mhclo binding placement of a MakeHuman clothes OBJ on the base body (as in the relaxation
// test): vertex = sum_k w_k base[a_k] + offset * scale, scale per axis from the `?_scale` lines.
// `base` holds every base.obj vertex (decimetres). Empty on a malformed file.
Positions RefitWithBinding(const std::string& path, const Positions& base, int num_vertices) {
  std::ifstream in(path);
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();
  Positions out(num_vertices, 3);
  int row = 0;
  bool in_verts = false;
  std::string line;
  while (in && std::getline(in, line)) {
    std::istringstream words(line);
    std::string key;
    if (!(words >> key)) continue;
    const int axis = key == "x_scale" ? 0 : key == "y_scale" ? 1 : key == "z_scale" ? 2 : -1;
    if (axis >= 0) {
      int a, b;
      double d;
      words >> a >> b >> d;
      scale[axis] = std::abs(base(a, axis) - base(b, axis)) / d;
    } else if (key == "verts") {
      in_verts = true;
    } else if (in_verts) {
      std::istringstream all(line);
      int idx[3];
      double w[3], o[3];
      if (!(all >> idx[0] >> idx[1] >> idx[2] >> w[0] >> w[1] >> w[2] >> o[0] >> o[1] >> o[2])) {
        break;
      }
      if (row >= num_vertices) return Positions();
      Eigen::RowVector3d p = Eigen::RowVector3d::Zero();
      for (int k = 0; k < 3; ++k) p += w[k] * base.row(idx[k]);
      for (int d = 0; d < 3; ++d) p[d] += o[d] * scale[d];
      out.row(row++) = p;
    }
  }
  return row == num_vertices ? out : Positions();
}

// One midpoint subdivision (each triangle into four), applied to two position sets alike.
void Subdivide(TriMesh& mesh, Positions& other) {
  std::map<std::pair<int, int>, int> midpoint;
  std::vector<Eigen::RowVector3d> p(mesh.positions.rows()), q(other.rows());
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    p[v] = mesh.positions.row(v);
    q[v] = other.row(v);
  }
  auto mid = [&](int a, int b) {
    auto key = std::minmax(a, b);
    auto [it, inserted] = midpoint.try_emplace({key.first, key.second}, static_cast<int>(p.size()));
    if (inserted) {
      p.push_back(0.5 * (p[a] + p[b]));
      q.push_back(0.5 * (q[a] + q[b]));
    }
    return it->second;
  };
  tryon::mesh::Triangles faces(4 * mesh.num_faces(), 3);
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const int a = mesh.faces(f, 0), b = mesh.faces(f, 1), c = mesh.faces(f, 2);
    const int ab = mid(a, b), bc = mid(b, c), ca = mid(c, a);
    faces.row(4 * f) << a, ab, ca;
    faces.row(4 * f + 1) << ab, b, bc;
    faces.row(4 * f + 2) << ca, bc, c;
    faces.row(4 * f + 3) << ab, bc, ca;
  }
  mesh.faces = faces;
  mesh.positions.resize(static_cast<int>(p.size()), 3);
  other.resize(static_cast<int>(q.size()), 3);
  for (size_t v = 0; v < p.size(); ++v) {
    mesh.positions.row(v) = p[v];
    other.row(v) = q[v];
  }
  mesh.uvs.resize(0, 2);
  mesh.uv_faces.resize(0, 3);
  mesh.face_labels.clear();
}

struct Fixture {
  TriMesh body;  // base body + measure-waist-circ-incr, mm
  std::unique_ptr<tryon::geometry::TriangleIndex> body_index;
  TriMesh rest;           // C_R: the subdivided suit bound to the base body, mm
  Positions transferred;  // P: the suit left where it was, 2% of it scrambled
  std::vector<uint8_t> valid;
  Positions smoothed, pushed;  // outputs of the earlier stages, inputs of the later ones
  Positions relaxed;
};

const Fixture* GetFixture() {
  static const Fixture* fixture = []() -> Fixture* {
    auto body = tryon::body::LoadMakeHumanTemplate(kMakeHuman);
    auto base_obj = tryon::mesh::ReadObj(kMakeHuman + "/base.obj");
    auto suit = tryon::mesh::ReadObj(kMakeHuman + kSuitDir + "female_casualsuit01.obj");
    auto morph = tryon::body::ReadMorphTarget(kMakeHuman +
                                              "/targets/measure/measure-waist-circ-incr.target");
    if (!body.ok() || !base_obj.ok() || !suit.ok() || !morph.ok()) return nullptr;
    Positions bound = RefitWithBinding(kMakeHuman + kSuitDir + "female_casualsuit01.mhclo",
                                       base_obj->positions, suit->num_vertices());
    if (bound.rows() == 0) return nullptr;
    auto* f = new Fixture;
    f->body = body->mesh;
    std::vector<int> body_index(base_obj->num_vertices(), -1);
    for (size_t v = 0; v < body->original_vertex_index.size(); ++v) {
      body_index[body->original_vertex_index[v]] = static_cast<int>(v);
    }
    for (const auto& o : morph->offsets) {
      if (o.vertex < static_cast<int>(body_index.size()) && body_index[o.vertex] >= 0) {
        f->body.positions.row(body_index[o.vertex]) += 100.0 * o.offset.transpose();  // dm -> mm
      }
    }
    f->body_index =
        std::make_unique<tryon::geometry::TriangleIndex>(f->body.positions, f->body.faces);
    f->rest = *std::move(suit);
    f->rest.name = "female_casualsuit01 x4";
    f->rest.positions = bound * 100.0;  // dm -> mm
    Positions unused = f->rest.positions;
    Subdivide(f->rest, unused);
    f->transferred = f->rest.positions;
    const int nv = f->rest.num_vertices();
    f->valid.assign(nv, 1);
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> noise(-30, 30);
    for (int v = 0; v < nv; ++v) {
      if (rng() % 50 == 0) {
        f->valid[v] = 0;
        f->transferred.row(v) += Eigen::RowVector3d(noise(rng), noise(rng), noise(rng));
      }
    }
    f->smoothed = fitting::SmoothTranslationField(f->rest, f->transferred, f->valid)->positions;
    f->pushed = f->smoothed;
    (void)fitting::PushOutOfBody(*f->body_index, f->rest.faces, f->pushed);
    f->relaxed = fitting::RelaxCloth(f->rest, f->pushed, f->body_index.get())->positions;
    return f;
  }();
  return fixture;
}

const Fixture* FixtureOrSkip(benchmark::State& state) {
  const Fixture* f = GetFixture();
  if (f == nullptr) state.SkipWithError(("MakeHuman data missing: " + kMakeHuman).c_str());
  return f;
}

void SetSizes(benchmark::State& state, const Fixture& f) {
  state.counters["garment_vertices"] = f.rest.num_vertices();
  state.counters["garment_faces"] = f.rest.num_faces();
  state.counters["body_vertices"] = f.body.num_vertices();
}

void BM_BodyIndexBuild(benchmark::State& state) {
  const Fixture* f = FixtureOrSkip(state);
  if (f == nullptr) return;
  for (auto _ : state) {
    tryon::geometry::TriangleIndex index(f->body.positions, f->body.faces);
    benchmark::DoNotOptimize(index.num_faces());
  }
  SetSizes(state, *f);
}

void BM_SmoothTranslationField(benchmark::State& state) {
  const Fixture* f = FixtureOrSkip(state);
  if (f == nullptr) return;
  int solved = 0;
  for (auto _ : state) {
    auto result = fitting::SmoothTranslationField(f->rest, f->transferred, f->valid);
    solved = result->solved_vertices;
    benchmark::DoNotOptimize(result->positions.data());
  }
  SetSizes(state, *f);
  state.counters["solved_vertices"] = solved;
}

void BM_PushOutOfBody(benchmark::State& state) {
  const Fixture* f = FixtureOrSkip(state);
  if (f == nullptr) return;
  fitting::PenetrationReport report;
  for (auto _ : state) {
    Positions p = f->smoothed;
    report = *fitting::PushOutOfBody(*f->body_index, f->rest.faces, p,
                                     {.threads = static_cast<int>(state.range(0))});
    benchmark::DoNotOptimize(p.data());
  }
  SetSizes(state, *f);
  state.counters["inside_before"] = report.inside_before;
  state.counters["inside_after"] = report.inside_after;
  state.counters["moved"] = report.moved;
}

void BM_RelaxationPrepare(benchmark::State& state) {
  const Fixture* f = FixtureOrSkip(state);
  if (f == nullptr) return;
  for (auto _ : state) {
    auto prepared = fitting::ClothRelaxation::Prepare(f->rest);
    benchmark::DoNotOptimize((*prepared)->num_springs());
  }
  SetSizes(state, *f);
}

void BM_RelaxationSolve(benchmark::State& state) {
  const Fixture* f = FixtureOrSkip(state);
  if (f == nullptr) return;
  auto prepared = fitting::ClothRelaxation::Prepare(f->rest);
  fitting::ClothRelaxationOptions options;
  options.iterations = static_cast<int>(state.range(0));
  options.threads = static_cast<int>(state.range(1));
  fitting::ClothRelaxationResult result;
  for (auto _ : state) {
    result = *(*prepared)->Relax(f->pushed, f->body_index.get(), options);
    benchmark::DoNotOptimize(result.positions.data());
  }
  SetSizes(state, *f);
  state.counters["body_queries"] = static_cast<double>(result.body_queries);
  state.counters["refactorizations"] = result.refactorizations;
  auto q = fitting::MeasureFitQuality(f->rest, result.positions, f->smoothed, f->body_index.get());
  state.counters["inside_after"] = q->inside;
  state.counters["within10_pct"] = 100 * q->stretch_within_share;
  state.counters["flipped"] = q->flipped;
}

void BM_FitQuality(benchmark::State& state) {
  const Fixture* f = FixtureOrSkip(state);
  if (f == nullptr) return;
  for (auto _ : state) {
    auto q = fitting::MeasureFitQuality(f->rest, f->relaxed, f->smoothed, f->body_index.get());
    benchmark::DoNotOptimize(q->inside);
  }
  SetSizes(state, *f);
}

// The whole part 2 as the job runs it: smoothing, push-out, relaxation (prepare + solve) and the
// quality before and after (the body index is the job's, built for part 1).
void BM_AbnormalityResolution(benchmark::State& state) {
  const Fixture* f = FixtureOrSkip(state);
  if (f == nullptr) return;
  fitting::FitQuality before, after;
  for (auto _ : state) {
    before =
        *fitting::MeasureFitQuality(f->rest, f->transferred, f->transferred, f->body_index.get());
    Positions p = fitting::SmoothTranslationField(f->rest, f->transferred, f->valid)->positions;
    (void)fitting::PushOutOfBody(*f->body_index, f->rest.faces, p);
    auto relaxed = fitting::RelaxCloth(f->rest, p, f->body_index.get());
    after =
        *fitting::MeasureFitQuality(f->rest, relaxed->positions, f->smoothed, f->body_index.get());
  }
  SetSizes(state, *f);
  state.counters["inside_before"] = before.inside;
  state.counters["inside_after"] = after.inside;
  state.counters["within10_pct_before"] = 100 * before.stretch_within_share;
  state.counters["within10_pct_after"] = 100 * after.stretch_within_share;
  state.counters["flipped_after"] = after.flipped;
  state.counters["mean_dist_before_mm"] = before.mean_body_distance;
  state.counters["mean_dist_after_mm"] = after.mean_body_distance;
}

BENCHMARK(BM_BodyIndexBuild)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SmoothTranslationField)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PushOutOfBody)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RelaxationPrepare)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RelaxationSolve)
    ->Args({30, 1})
    ->Args({30, 2})
    ->Args({10, 2})
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FitQuality)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_AbnormalityResolution)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
