#include "core/fitting/fit_quality.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "core/geometry/mesh_normals.h"
#include "core/util/parallel_for.h"

namespace tryon::fitting {
namespace {

constexpr int kChunk = 1024;

// Value at quantile q in [0, 1] of sorted values (nearest rank).
double Quantile(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return 0;
  const size_t i = static_cast<size_t>(std::lround(q * static_cast<double>(sorted.size() - 1)));
  return sorted[std::min(i, sorted.size() - 1)];
}

// Cosine of the angle between two face normals at `p` (0 when either face is degenerate).
double NormalCosine(const mesh::Positions& p, const mesh::Triangles& faces, int f, int g) {
  const Eigen::Vector3d m = geometry::FaceAreaVector(p, faces, f),
                        n = geometry::FaceAreaVector(p, faces, g);
  const double norms = m.norm() * n.norm();
  return norms > 0 ? m.dot(n) / norms : 0.0;
}

}  // namespace

std::vector<std::array<int, 2>> FoldCandidates(const mesh::TriMesh& rest,
                                               const FitQualityOptions& options) {
  // Face sides bucketed by their lower vertex (counting sort), each bucket sorted by the higher
  // one: an interior manifold edge is a run of exactly two. Buckets are a few entries long, so
  // this is several times faster than sorting all the sides at once.
  const int n = rest.num_vertices();
  std::vector<int> start(n + 1, 0);
  for (int f = 0; f < rest.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = rest.faces(f, k), b = rest.faces(f, (k + 1) % 3);
      if (a != b) ++start[std::min(a, b) + 1];
    }
  }
  for (int v = 0; v < n; ++v) start[v + 1] += start[v];
  struct Side {
    int hi, face;
    bool operator<(const Side& o) const { return hi != o.hi ? hi < o.hi : face < o.face; }
  };
  std::vector<Side> sides(start[n]);
  std::vector<int> fill(start.begin(), start.end() - 1);
  for (int f = 0; f < rest.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = rest.faces(f, k), b = rest.faces(f, (k + 1) % 3);
      if (a != b) sides[fill[std::min(a, b)]++] = {std::max(a, b), f};
    }
  }
  std::vector<std::array<int, 2>> candidates;
  for (int v = 0; v < n; ++v) {
    const auto begin = sides.begin() + start[v], end = sides.begin() + start[v + 1];
    std::sort(begin, end);
    for (auto it = begin; it != end;) {
      auto run = it + 1;
      while (run != end && run->hi == it->hi) ++run;
      if (run - it == 2) {
        const int f = it->face, g = (it + 1)->face;
        if (NormalCosine(rest.positions, rest.faces, f, g) > options.fold_rest_cosine) {
          candidates.push_back({f, g});
        }
      }
      it = run;
    }
  }
  return candidates;
}

bool PairFlipped(const mesh::Triangles& faces, const mesh::Positions& fitted,
                 const std::array<int, 2>& pair, const FitQualityOptions& options) {
  return NormalCosine(fitted, faces, pair[0], pair[1]) < options.fold_cosine;
}

std::vector<uint8_t> FlippedFaces(const mesh::TriMesh& rest,
                                  const std::vector<std::array<int, 2>>& candidates,
                                  const mesh::Positions& fitted, const FitQualityOptions& options) {
  std::vector<uint8_t> flipped(rest.num_faces(), 0);
  for (const auto& [f, g] : candidates) {
    if (PairFlipped(rest.faces, fitted, {f, g}, options)) flipped[f] = flipped[g] = 1;
  }
  return flipped;
}

std::vector<uint8_t> FlippedFaces(const mesh::TriMesh& rest, const mesh::Positions& fitted,
                                  const FitQualityOptions& options) {
  return FlippedFaces(rest, FoldCandidates(rest, options), fitted, options);
}

absl::StatusOr<FitQuality> MeasureFitQuality(const mesh::TriMesh& rest,
                                             const mesh::Positions& fitted,
                                             const mesh::Positions& reference,
                                             const geometry::TriangleIndex* body,
                                             const FitQualityOptions& options) {
  const int n = rest.num_vertices();
  if (fitted.rows() != n || reference.rows() != n) {
    return absl::InvalidArgumentError(absl::StrCat("mesh '", rest.name, "': fit quality got ",
                                                   fitted.rows(), " fitted and ", reference.rows(),
                                                   " reference positions for ", n, " vertices"));
  }
  if (rest.num_faces() > 0 && (rest.faces.minCoeff() < 0 || rest.faces.maxCoeff() >= n)) {
    return absl::InvalidArgumentError(
        absl::StrCat("mesh '", rest.name, "': a face index is outside [0, ", n, ")"));
  }
  FitQuality q;
  q.vertices = n;
  q.faces = rest.num_faces();

  // Body distances, in parallel chunks.
  if (body != nullptr && body->num_faces() > 0 && n > 0) {
    std::vector<double> distance(n);
    const int chunks = (n + kChunk - 1) / kChunk;
    util::ParallelFor(chunks, std::max(1, options.threads), [&](int c) {
      const int end = std::min(n, (c + 1) * kChunk);
      for (int v = c * kChunk; v < end; ++v) {
        distance[v] = body->SignedDistance(fitted.row(v).transpose());
      }
    });
    double sum = 0;
    for (double d : distance) {
      q.inside += d < 0;
      sum += std::abs(d);
      q.max_body_distance = std::max(q.max_body_distance, std::abs(d));
    }
    q.inside_share = static_cast<double>(q.inside) / n;
    q.mean_body_distance = sum / n;
  }

  // Unique edges and their stretch ratios.
  std::vector<std::pair<int, int>> edges;
  edges.reserve(3 * rest.num_faces());
  for (int f = 0; f < rest.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = rest.faces(f, k), b = rest.faces(f, (k + 1) % 3);
      if (a != b) edges.emplace_back(std::min(a, b), std::max(a, b));
    }
  }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  std::vector<double> ratios;
  ratios.reserve(edges.size());
  int within = 0;
  double sum_ratio = 0;
  for (const auto& [a, b] : edges) {
    const double rest_length = (rest.positions.row(a) - rest.positions.row(b)).norm();
    if (!(rest_length > 0)) continue;  // a zero-length rest edge has no ratio
    const double r = (fitted.row(a) - fitted.row(b)).norm() / rest_length;
    ratios.push_back(r);
    sum_ratio += r;
    within += std::abs(r - 1.0) <= options.stretch_tolerance;
  }
  q.edges = static_cast<int>(ratios.size());
  if (!ratios.empty()) {
    std::sort(ratios.begin(), ratios.end());
    q.stretch_within_share = static_cast<double>(within) / ratios.size();
    q.stretch_min = ratios.front();
    q.stretch_max = ratios.back();
    q.stretch_mean = sum_ratio / ratios.size();
    q.stretch_p05 = Quantile(ratios, 0.05);
    q.stretch_p50 = Quantile(ratios, 0.5);
    q.stretch_p95 = Quantile(ratios, 0.95);
  }

  // Turned relative to the reference configuration; flipped against a neighbour.
  for (int f = 0; f < rest.num_faces(); ++f) {
    const Eigen::Vector3d now = geometry::FaceAreaVector(fitted, rest.faces, f),
                          before = geometry::FaceAreaVector(reference, rest.faces, f);
    if (!(now.squaredNorm() > 0) || !(before.squaredNorm() > 0)) {
      ++q.degenerate;
    } else if (now.dot(before) < 0) {
      ++q.turned;
    }
  }
  for (uint8_t flag : FlippedFaces(rest, fitted, options)) q.flipped += flag;
  return q;
}

}  // namespace tryon::fitting
