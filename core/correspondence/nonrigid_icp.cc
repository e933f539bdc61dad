#include "core/correspondence/nonrigid_icp.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <utility>

#include <Eigen/Dense>
#include <Eigen/SparseCore>

#include "absl/strings/str_cat.h"
#include "core/correspondence/mesh_checks.h"
#include "core/geometry/connected_components.h"
#include "core/geometry/mesh_normals.h"
#include "core/geometry/triangle_index.h"
#include "core/status_macros.h"
#include "core/transfer/deformation_transfer.h"
#include "core/util/parallel_for.h"
#include "core/util/sparse_cholesky.h"

namespace tryon::correspondence {
namespace {

// Same degeneracy rule as the transfer phase: doubled area below this fraction of the longest
// squared edge makes the frame numerically singular.
constexpr double kDegenerateRatio = 1e-12;
constexpr int kCancelStride = 4096;
constexpr int kMaxThreads = 2;
constexpr double kCgTolerance = 1e-10;
constexpr int kCgMaxIterations = 1000;
constexpr int kMarkersOnlyCgIterations = 300;

using SparseMatrix = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;
using Rows3 = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
using Triplet = Eigen::Triplet<double, int>;

std::string Describe(const mesh::TriMesh& m, const char* role) {
  return absl::StrCat(role, " mesh '", m.name, "'");
}

absl::Status CheckMesh(const mesh::TriMesh& m, const char* role) {
  return CheckCorrespondenceMesh(m, role);
}

}  // namespace

absl::Status ValidateNonRigidIcpOptions(const NonRigidIcpOptions& o) {
  auto bad = [](const char* field, double value, const char* rule) {
    return absl::InvalidArgumentError(
        absl::StrCat("non-rigid ICP options: ", field, " = ", value, " must be ", rule));
  };
  if (!(o.smoothness_weight > 0.0) || !std::isfinite(o.smoothness_weight)) {
    return bad("smoothness_weight", o.smoothness_weight, "finite and > 0");
  }
  if (!(o.identity_weight > 0.0) || !std::isfinite(o.identity_weight)) {
    return bad("identity_weight", o.identity_weight, "finite and > 0");
  }
  if (!(o.closest_weight_start > 0.0) || !std::isfinite(o.closest_weight_start)) {
    return bad("closest_weight_start", o.closest_weight_start, "finite and > 0");
  }
  if (!(o.closest_weight_end >= o.closest_weight_start) || !std::isfinite(o.closest_weight_end)) {
    return bad("closest_weight_end", o.closest_weight_end, "finite and >= closest_weight_start");
  }
  if (o.closest_weight_steps < 0 || o.closest_weight_steps > 100) {
    return bad("closest_weight_steps", o.closest_weight_steps, "in [0, 100]");
  }
  if (o.iterations_per_step < 1 || o.iterations_per_step > 1000) {
    return bad("iterations_per_step", o.iterations_per_step, "in [1, 1000]");
  }
  if (!(o.length_scale >= 0.0) || !std::isfinite(o.length_scale)) {
    return bad("length_scale", o.length_scale, "finite and >= 0 (0 = automatic)");
  }
  if (!(o.max_distance >= 0.0) || !std::isfinite(o.max_distance)) {
    return bad("max_distance", o.max_distance, "finite and >= 0 (0 = no limit)");
  }
  if (!(o.max_normal_angle_degrees > 0.0 && o.max_normal_angle_degrees <= 180.0)) {
    return bad("max_normal_angle_degrees", o.max_normal_angle_degrees, "in (0, 180]");
  }
  return absl::OkStatus();
}

namespace {

// Markers: in range, no duplicates, no source vertex with two targets.
absl::Status CheckMarkers(const mesh::TriMesh& source, const mesh::TriMesh& target,
                          const std::vector<Marker>& markers) {
  std::vector<int> target_of(source.num_vertices(), -1);
  std::vector<int> marker_of(source.num_vertices(), -1);
  for (size_t m = 0; m < markers.size(); ++m) {
    const Marker& marker = markers[m];
    if (marker.source < 0 || marker.source >= source.num_vertices()) {
      return absl::InvalidArgumentError(
          absl::StrCat("marker ", m, ": source vertex ", marker.source, " is out of range [0, ",
                       source.num_vertices(), ") of ", Describe(source, "source")));
    }
    if (marker.target < 0 || marker.target >= target.num_vertices()) {
      return absl::InvalidArgumentError(
          absl::StrCat("marker ", m, ": target vertex ", marker.target, " is out of range [0, ",
                       target.num_vertices(), ") of ", Describe(target, "target")));
    }
    const int previous = marker_of[marker.source];
    if (previous >= 0) {
      if (target_of[marker.source] == marker.target) {
        return absl::InvalidArgumentError(absl::StrCat("marker ", m, " duplicates marker ",
                                                       previous, " (source vertex ", marker.source,
                                                       " -> target vertex ", marker.target, ")"));
      }
      return absl::InvalidArgumentError(
          absl::StrCat("marker ", m, " contradicts marker ", previous, ": source vertex ",
                       marker.source, " is sent to target vertex ", marker.target,
                       " and to target vertex ", target_of[marker.source]));
    }
    marker_of[marker.source] = static_cast<int>(m);
    target_of[marker.source] = marker.target;
  }
  return absl::OkStatus();
}

bool IsDegenerate(const Eigen::Vector3d& p1, const Eigen::Vector3d& p2, const Eigen::Vector3d& p3) {
  const double doubled_area = (p2 - p1).cross(p3 - p1).norm();
  const double longest_sq =
      std::max({(p2 - p1).squaredNorm(), (p3 - p2).squaredNorm(), (p1 - p3).squaredNorm()});
  return !(doubled_area > kDegenerateRatio * longest_sq);
}

// Pairs of faces that share an edge (every pair around a non-manifold edge).
std::vector<std::pair<int, int>> AdjacentFacePairs(const mesh::Triangles& faces) {
  struct Edge {
    int a, b, face;
  };
  std::vector<Edge> edges;
  edges.reserve(faces.rows() * 3);
  for (int f = 0; f < static_cast<int>(faces.rows()); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int u = faces(f, k), w = faces(f, (k + 1) % 3);
      if (u == w) continue;
      edges.push_back({std::min(u, w), std::max(u, w), f});
    }
  }
  std::sort(edges.begin(), edges.end(), [](const Edge& x, const Edge& y) {
    return x.a != y.a ? x.a < y.a : x.b != y.b ? x.b < y.b : x.face < y.face;
  });
  std::vector<std::pair<int, int>> pairs;
  pairs.reserve(edges.size() / 2 + 16);
  for (size_t i = 0; i < edges.size();) {
    size_t j = i;
    while (j < edges.size() && edges[j].a == edges[i].a && edges[j].b == edges[i].b) ++j;
    for (size_t p = i; p < j; ++p) {
      for (size_t q = p + 1; q < j; ++q) {
        if (edges[p].face != edges[q].face) pairs.emplace_back(edges[p].face, edges[q].face);
      }
    }
    i = j;
  }
  // Two faces sharing two edges (folded duplicates) would appear twice; once is enough.
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  return pairs;
}

// `vertices` sorted along a Z-order curve of their positions (10 bits per axis over their
// bounding box).
std::vector<int> MortonOrder(const mesh::Positions& positions, const std::vector<int>& vertices) {
  Eigen::RowVector3d lo = Eigen::RowVector3d::Constant(HUGE_VAL), hi = -lo;
  for (int v : vertices) {
    lo = lo.cwiseMin(positions.row(v));
    hi = hi.cwiseMax(positions.row(v));
  }
  const Eigen::RowVector3d extent = (hi - lo).cwiseMax(1e-300);
  auto spread = [](uint64_t x) {  // 10 bits -> every third of 30 bits
    x &= 0x3ff;
    x = (x | (x << 16)) & 0x30000ff;
    x = (x | (x << 8)) & 0x300f00f;
    x = (x | (x << 4)) & 0x30c30c3;
    x = (x | (x << 2)) & 0x9249249;
    return x;
  };
  std::vector<std::pair<uint64_t, int>> keyed;
  keyed.reserve(vertices.size());
  for (int v : vertices) {
    uint64_t code = 0;
    for (int k = 0; k < 3; ++k) {
      const double t = (positions(v, k) - lo[k]) / extent[k];
      code |= spread(static_cast<uint64_t>(std::clamp(t, 0.0, 1.0) * 1023.0)) << k;
    }
    keyed.emplace_back(code, v);
  }
  std::sort(keyed.begin(), keyed.end());
  std::vector<int> order;
  order.reserve(keyed.size());
  for (const auto& [code, v] : keyed) order.push_back(v);
  return order;
}

// The assembled problem: unknowns are free vertices then fourth vertices.
struct System {
  std::vector<int> unknown_of_vertex;  // -1 fixed by a marker, -2 used by no face
  std::vector<int> free_vertices;      // unknown u < free_vertices.size() is free_vertices[u]
  int num_unknowns = 0;
  SparseMatrix matrix;            // lower triangle of ws Ls + wi Li (+ structural diagonal)
  std::vector<int> vertex_diag;   // value index of each free vertex's diagonal entry
  std::vector<double> base_diag;  // its value without the closest-point term
  Rows3 rhs;                      // constant part: identity term minus the fixed columns
};

// y = A x for a symmetric matrix in full storage: column j is also row j, so each output row is
// one column's dot product with x, with the three coordinates together (row-major x). Serial:
// splitting it over threads spawned per product (util::ParallelFor) cost more than it saved at
// 10k-40k unknowns (bench_nicp 20k: ICP 0.60-0.69 s against 0.41-0.43 s).
void MultiplySymmetric(const SparseMatrix& a, const Rows3& x, Rows3& y) {
  const int n = static_cast<int>(a.cols());
  const int* outer = a.outerIndexPtr();
  const int* inner = a.innerIndexPtr();
  const double* values = a.valuePtr();
  for (int j = 0; j < n; ++j) {
    double s0 = 0.0, s1 = 0.0, s2 = 0.0;
    for (int k = outer[j]; k < outer[j + 1]; ++k) {
      const double* xi = x.data() + 3 * static_cast<int64_t>(inner[k]);
      s0 += values[k] * xi[0];
      s1 += values[k] * xi[1];
      s2 += values[k] * xi[2];
    }
    y(j, 0) = s0;
    y(j, 1) = s1;
    y(j, 2) = s2;
  }
}

Eigen::Array3d ColumnDots(const Rows3& a, const Rows3& b) {
  return (a.array() * b.array()).colwise().sum().transpose();
}

// Conjugate gradients on `matrix` (symmetric, full storage) for the three columns of `rhs` at
// once, from `x`, preconditioned by Jacobi on the first vertex_jacobi.size() unknowns and by
// `fourth_block` (an exact factor) on the rest. True when every column reaches kCgTolerance;
// x is then the solution (otherwise a partial iterate, which the callers replace by a direct
// solve).
bool Pcg(const SparseMatrix& matrix, const Eigen::VectorXd& vertex_jacobi,
         const util::SparseCholesky* fourth_block, const Rows3& rhs, int max_iterations, Rows3& x,
         int* iterations) {
  const Eigen::Index nv = vertex_jacobi.size();
  const Eigen::Index n = rhs.rows();
  Rows3 r(n, 3), z(n, 3), p(n, 3), ap(n, 3);
  auto precondition = [&]() {
    z.topRows(nv) = vertex_jacobi.asDiagonal() * r.topRows(nv);
    if (n > nv) z.bottomRows(n - nv) = fourth_block->Solve(Rows3(r.bottomRows(n - nv)));
  };
  MultiplySymmetric(matrix, x, ap);
  r = rhs - ap;
  const Eigen::Array3d limit = kCgTolerance * rhs.colwise().norm().transpose().array();
  precondition();
  p = z;
  Eigen::Array3d rz = ColumnDots(r, z);
  for (int k = 0; k < max_iterations; ++k) {
    if ((r.colwise().norm().transpose().array() <= limit).all()) return x.allFinite();
    ++*iterations;
    MultiplySymmetric(matrix, p, ap);
    const Eigen::Array3d pap = ColumnDots(p, ap);
    // A column whose residual is exactly zero has p = 0: leave it (alpha = 0). A negative
    // curvature means the matrix is not positive definite: give up (the caller factors).
    if ((pap < 0.0).any() || !pap.allFinite()) break;
    const Eigen::Array3d alpha = (pap > 0.0).select(rz / pap, 0.0);
    x += p * alpha.matrix().asDiagonal();
    r -= ap * alpha.matrix().asDiagonal();
    precondition();
    const Eigen::Array3d rz_next = ColumnDots(r, z);
    const Eigen::Array3d beta = (rz > 0.0).select(rz_next / rz, 0.0);
    rz = rz_next;
    p = z + p * beta.matrix().asDiagonal();
  }
  return false;
}

}  // namespace

absl::StatusOr<NonRigidIcpResult> NonRigidIcp(const mesh::TriMesh& source_reference,
                                              const mesh::TriMesh& target,
                                              const std::vector<Marker>& markers,
                                              const NonRigidIcpOptions& options,
                                              const util::CancelToken& cancel) {
  if (absl::Status s = CheckMesh(source_reference, "source"); !s.ok()) return s;
  if (absl::Status s = CheckMesh(target, "target"); !s.ok()) return s;
  if (absl::Status s = ValidateNonRigidIcpOptions(options); !s.ok()) return s;
  if (!options.source_vertex_groups.empty() &&
      (static_cast<int>(options.source_vertex_groups.size()) != source_reference.num_vertices() ||
       static_cast<int>(options.target_face_groups.size()) != target.num_faces())) {
    return absl::InvalidArgumentError(
        absl::StrCat("non-rigid ICP: ", options.source_vertex_groups.size(),
                     " source vertex groups and ", options.target_face_groups.size(),
                     " target face groups for ", source_reference.num_vertices(),
                     " source vertices and ", target.num_faces(), " target faces"));
  }
  if (absl::Status s = CheckMarkers(source_reference, target, markers); !s.ok()) return s;

  // The target's tree for the closest points. The panel and normal rules go in as a FaceFilter:
  // the tree skips whole subtrees of other panels or facing away, where a predicate would test
  // every such face closer than the answer (at 90k triangles ~700 rejected faces per query, 96%
  // of the faces visited). It does not depend on the solves, so a second thread builds it while
  // this one assembles and runs the markers-only solve (single-threaded work); declared before
  // the thread, it outlives it on every return path.
  const bool use_groups =
      !options.source_vertex_groups.empty() && !options.target_face_groups.empty();
  std::optional<geometry::TriangleIndex> target_tree;
  std::jthread tree_builder([&] {
    target_tree.emplace(target.positions, target.faces,
                        use_groups ? options.target_face_groups : std::vector<int>{});
  });

  const mesh::Positions& ref = source_reference.positions;
  const mesh::Triangles& faces = source_reference.faces;
  const int num_vertices = source_reference.num_vertices();
  const int num_faces = source_reference.num_faces();

  // Fixed vertices and their positions; every component with faces needs a marker.
  mesh::Positions current = ref;
  std::vector<bool> fixed(num_vertices, false);
  for (const Marker& m : markers) {
    fixed[m.source] = true;
    current.row(m.source) = target.positions.row(m.target);
  }
  std::vector<bool> used(num_vertices, false);
  for (int f = 0; f < num_faces; ++f) {
    for (int k = 0; k < 3; ++k) used[faces(f, k)] = true;
  }
  {
    const geometry::Components components = geometry::ConnectedComponents(num_vertices, faces);
    std::vector<int> first_vertex(components.count, -1), size(components.count, 0);
    std::vector<bool> marked(components.count, false);
    for (int v = 0; v < num_vertices; ++v) {
      const int c = components.vertex_component[v];
      if (first_vertex[c] < 0) first_vertex[c] = v;
      ++size[c];
      if (fixed[v]) marked[c] = true;
    }
    for (int c = 0; c < components.count; ++c) {
      if (!marked[c] && used[first_vertex[c]]) {
        return absl::InvalidArgumentError(
            absl::StrCat(Describe(source_reference, "source"), ": connected component ", c, " (",
                         size[c], " vertices, including vertex ", first_vertex[c],
                         ") has no marker; every component needs at least one, since the first, "
                         "markers-only solve can place a component only through its markers"));
      }
    }
  }

  // Length scale and per-face coefficient blocks G_f = E Q_f (rows v1, v2, v3, v4).
  double length_scale = options.length_scale;
  if (length_scale == 0.0) {
    double sum = 0.0;
    for (int f = 0; f < num_faces; ++f) {
      for (int k = 0; k < 3; ++k) {
        sum += (ref.row(faces(f, k)) - ref.row(faces(f, (k + 1) % 3))).norm();
      }
    }
    length_scale = sum / (3.0 * num_faces);
  }
  std::vector<Eigen::Matrix<double, 4, 3>> coefficients(num_faces);
  {
    Eigen::Matrix<double, 4, 3> e;
    e << -1, -1, -1, 1, 0, 0, 0, 1, 0, 0, 0, 1;
    for (int f = 0; f < num_faces; ++f) {
      const Eigen::Vector3d p1 = ref.row(faces(f, 0)), p2 = ref.row(faces(f, 1)),
                            p3 = ref.row(faces(f, 2));
      if (IsDegenerate(p1, p2, p3)) {
        return absl::InvalidArgumentError(absl::StrCat(
            Describe(source_reference, "source"), ": face ", f, " (vertices ", faces(f, 0), ", ",
            faces(f, 1), ", ", faces(f, 2), ") is degenerate (zero or near-zero area)"));
      }
      coefficients[f] = e * transfer::SumnerFrame(p1, p2, p3).inverse();
    }
  }
  if (absl::Status s = cancel.Check(); !s.ok()) return s;

  // Unknown numbering.
  System sys;
  sys.unknown_of_vertex.assign(num_vertices, -2);
  for (int v = 0; v < num_vertices; ++v) {
    if (!used[v]) continue;
    if (fixed[v]) {
      sys.unknown_of_vertex[v] = -1;
    } else {
      sys.unknown_of_vertex[v] = static_cast<int>(sys.free_vertices.size());
      sys.free_vertices.push_back(v);
    }
  }
  const int num_free = static_cast<int>(sys.free_vertices.size());
  const bool lagged = options.fourth_vertices == FourthVertices::kFromPositions;
  sys.num_unknowns = num_free + (lagged ? 0 : num_faces);
  sys.rhs = Rows3::Zero(sys.num_unknowns, 3);

  // Assembly. An element is a list of slots (an unknown, a fixed vertex, or with lagged fourth
  // vertices a fourth vertex known at solve time) with coefficient rows D and a weight; its normal
  // block w D D^T goes into the matrix, fixed vertices' columns into the constant right-hand
  // side, lagged fourth vertices' columns into `coupling` (applied to them at every solve).
  std::vector<Triplet> triplets, coupling_triplets;
  const std::vector<std::pair<int, int>> pairs = AdjacentFacePairs(faces);
  triplets.reserve(static_cast<size_t>(num_faces) * 10 + pairs.size() * 21 + num_free);
  struct Slot {
    int unknown;  // >= 0 unknown, -1 fixed vertex, -2 lagged fourth vertex
    int index;    // the vertex (fixed) or face (lagged)
  };
  auto slot_of = [&](int f, int k) -> Slot {
    if (k == 3) return lagged ? Slot{-2, f} : Slot{num_free + f, f};
    const int v = faces(f, k);
    return {sys.unknown_of_vertex[v], v};
  };
  // At most 8 slots (two triangles with their fourth vertices): fixed-capacity blocks, no heap.
  using Rows8 = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::ColMajor, 8, 3>;
  using Block8 = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, 8, 8>;
  auto add_element = [&](const Slot* slots, const Rows8& d, int n, double weight) {
    // Elements on fixed vertices only (most of them with dense markers) add nothing.
    bool any_unknown = false;
    for (int a = 0; a < n; ++a) any_unknown = any_unknown || slots[a].unknown >= 0;
    if (!any_unknown) return;
    const Block8 block = weight * d.topRows(n) * d.topRows(n).transpose();
    for (int a = 0; a < n; ++a) {
      const int ua = slots[a].unknown;
      if (ua < 0) continue;
      for (int b = 0; b < n; ++b) {
        const int ub = slots[b].unknown;
        if (ub == -1) {
          sys.rhs.row(ua) -= block(a, b) * current.row(slots[b].index);
        } else if (ub == -2) {
          coupling_triplets.emplace_back(ua, slots[b].index, block(a, b));
        } else if (ub <= ua) {
          triplets.emplace_back(ua, ub, block(a, b));
        }
      }
    }
  };
  Rows8 d(8, 3);
  Slot slots[8];
  for (int f = 0; f < num_faces; ++f) {
    if (f % kCancelStride == 0) {
      if (absl::Status s = cancel.Check(); !s.ok()) return s;
    }
    for (int k = 0; k < 4; ++k) slots[k] = slot_of(f, k);
    d.topRows(4) = coefficients[f];
    add_element(slots, d, 4, options.identity_weight);
    // Identity right-hand side: wi G_f (the target T = I, column c for coordinate c).
    for (int k = 0; k < 4; ++k) {
      if (slots[k].unknown >= 0) {
        sys.rhs.row(slots[k].unknown) += options.identity_weight * coefficients[f].row(k);
      }
    }
  }
  for (size_t p = 0; p < pairs.size(); ++p) {
    if (p % kCancelStride == 0) {
      if (absl::Status s = cancel.Check(); !s.ok()) return s;
    }
    const auto [fi, fj] = pairs[p];
    int n = 0;
    // T_i - T_j: +G_i on i's slots, -G_j on j's, merging shared vertices.
    for (int k = 0; k < 4; ++k) {
      slots[n] = slot_of(fi, k);
      d.row(n++) = coefficients[fi].row(k);
    }
    for (int k = 0; k < 4; ++k) {
      const int v = k < 3 ? faces(fj, k) : -1;
      int merged = -1;
      for (int a = 0; a < 3 && v >= 0; ++a) {
        if (faces(fi, a) == v) merged = a;
      }
      if (merged >= 0) {
        d.row(merged) -= coefficients[fj].row(k);
      } else {
        slots[n] = slot_of(fj, k);
        d.row(n++) = -coefficients[fj].row(k);
      }
    }
    add_element(slots, d, n, options.smoothness_weight);
  }
  for (int u = 0; u < num_free; ++u) triplets.emplace_back(u, u, 0.0);  // Ec's diagonal
  sys.matrix.resize(sys.num_unknowns, sys.num_unknowns);
  sys.matrix.setFromTriplets(triplets.begin(), triplets.end());
  triplets = {};
  SparseMatrix coupling(sys.num_unknowns, lagged ? num_faces : 0);
  coupling.setFromTriplets(coupling_triplets.begin(), coupling_triplets.end());
  coupling_triplets = {};
  // Lagged fourth vertices: v4 = v1 + n / sqrt(|n|) of the current positions, so T_f is the
  // deformation gradient of the current triangle (as ComputeDeformationGradients defines it).
  Rows3 fourth(lagged ? num_faces : 0, 3);
  auto base_rhs = [&]() -> Rows3 {
    if (!lagged) return sys.rhs;
    for (int f = 0; f < num_faces; ++f) {
      const Eigen::RowVector3d p1 = current.row(faces(f, 0));
      const Eigen::RowVector3d n = (Eigen::RowVector3d(current.row(faces(f, 1))) - p1)
                                       .cross(Eigen::RowVector3d(current.row(faces(f, 2))) - p1);
      const double length = n.norm();
      fourth.row(f) = length > 0.0 ? Eigen::RowVector3d(p1 + n / std::sqrt(length)) : p1;
    }
    return sys.rhs - coupling * fourth;
  };
  sys.vertex_diag.resize(num_free);
  sys.base_diag.resize(num_free);
  for (int u = 0; u < num_free; ++u) {
    // Lower storage, sorted rows: the diagonal is the column's first entry.
    const int index = sys.matrix.outerIndexPtr()[u];
    sys.vertex_diag[u] = index;
    sys.base_diag[u] = sys.matrix.valuePtr()[index];
  }
  if (absl::Status s = cancel.Check(); !s.ok()) return s;

  util::SparseCholesky solver;  // analysed on first use (CG may not need it)
  NonRigidIcpResult result;
  const double inv_l2 = 1.0 / (length_scale * length_scale);
  auto factor = [&](double wc) -> absl::Status {
    double* values = sys.matrix.valuePtr();
    for (int u = 0; u < num_free; ++u) values[sys.vertex_diag[u]] = sys.base_diag[u] + wc * inv_l2;
    if (!solver.analysed()) RETURN_IF_ERROR(solver.Analyze(sys.matrix));
    const absl::Status factored = solver.Factorize(sys.matrix);
    ++result.factorizations;
    if (absl::IsFailedPrecondition(factored)) {
      return absl::InvalidArgumentError(
          absl::StrCat(Describe(source_reference, "source"),
                       ": the correspondence system could not be factored (numerically "
                       "singular; look for near-degenerate triangles)"));
    }
    RETURN_IF_ERROR(factored);
    return cancel.Check();
  };
  Rows3 last_solution;  // all unknowns of the latest solve: the warm start of the next
  auto solve = [&](const Rows3& rhs) -> absl::Status {
    const Rows3 x = solver.Solve(rhs);
    last_solution = x;
    if (!x.allFinite()) {
      return absl::InternalError(absl::StrCat(Describe(source_reference, "source"),
                                              ": the correspondence solve is not finite"));
    }
    for (int u = 0; u < num_free; ++u) current.row(sys.free_vertices[u]) = x.row(u);
    return cancel.Check();
  };

  // The iterative solver's matrix (full storage) and preconditioner for a given wc.
  SparseMatrix full;
  Eigen::VectorXd vertex_jacobi;
  util::SparseCholesky fourth_block;
  bool fourth_block_ready = false, fourth_block_ok = false;
  auto setup_iterative = [&](double wc) -> bool {
    double* values = sys.matrix.valuePtr();
    for (int u = 0; u < num_free; ++u) values[sys.vertex_diag[u]] = sys.base_diag[u] + wc * inv_l2;
    full = sys.matrix.selfadjointView<Eigen::Lower>();
    vertex_jacobi.resize(num_free);
    for (int u = 0; u < num_free; ++u) vertex_jacobi[u] = 1.0 / values[sys.vertex_diag[u]];
    if (lagged) return true;
    if (!fourth_block_ready) {
      const SparseMatrix block = sys.matrix.bottomRightCorner(num_faces, num_faces);
      fourth_block_ok = fourth_block.Factorize(block).ok();
      fourth_block_ready = true;
    }
    return fourth_block_ok;
  };

  // Markers-only solve (with lagged fourth vertices, repeated so that they follow): factored or
  // by CG, whichever the symbolic analysis predicts to be cheaper. With dense markers (a
  // garment's pattern correspondence) the free vertices form small islands and the factor has
  // almost no fill: a factorisation costs a fraction of one CG solve, which at wc = 0 (no
  // closest-point diagonal) needs hundreds of iterations (90k tees: 22 ms against 290-430 ms;
  // at 361k CG did not converge in its budget and the system was factored after all). With
  // sparse markers the factor fills in and CG wins (100k torus, 5k markers: 0.56 s against
  // 1.4 s). Rule: factor when its multiply-adds are fewer than those of one CG solve's budget.
  // The analysis is kept for any later factorisation.
  // CG pays with lagged fourth vertices only (see the header).
  const bool use_cg = options.solves == IcpSolves::kConjugateGradients ||
                      (options.solves == IcpSolves::kAutomatic && lagged);
  bool iterative = use_cg && setup_iterative(0.0);
  if (iterative) {
    RETURN_IF_ERROR(solver.Analyze(sys.matrix));
    const double cg_flops = 6.0 * static_cast<double>(full.nonZeros()) * kMarkersOnlyCgIterations;
    result.markers_only_factor_flops = solver.factor_flops();
    result.markers_only_cg_flops = cg_flops;
    if (solver.factor_flops() < cg_flops) iterative = false;
  }
  if (iterative) {
    last_solution.resize(sys.num_unknowns, 3);
    for (int u = 0; u < num_free; ++u) last_solution.row(u) = current.row(sys.free_vertices[u]);
    for (int f = 0; f < sys.num_unknowns - num_free; ++f) {
      const Eigen::Vector3d p1 = ref.row(faces(f, 0)), p2 = ref.row(faces(f, 1)),
                            p3 = ref.row(faces(f, 2));
      last_solution.row(num_free + f) = (p1 + transfer::SumnerFrame(p1, p2, p3).col(2)).transpose();
    }
  }
  bool factored = false;
  for (int iteration = 0; iteration < (lagged ? options.iterations_per_step : 1); ++iteration) {
    const Rows3 rhs = base_rhs();
    if (iterative && Pcg(full, vertex_jacobi, lagged ? nullptr : &fourth_block, rhs,
                         kMarkersOnlyCgIterations, last_solution, &result.cg_iterations)) {
      for (int u = 0; u < num_free; ++u) current.row(sys.free_vertices[u]) = last_solution.row(u);
      if (absl::Status s = cancel.Check(); !s.ok()) return s;
      continue;
    }
    iterative = false;
    if (!factored) {
      if (absl::Status s = factor(0.0); !s.ok()) return s;
      factored = true;
    }
    if (absl::Status s = solve(rhs); !s.ok()) return s;
  }

  // Closest valid points.
  tree_builder.join();
  const geometry::TriangleIndex& target_index = *target_tree;
  const double cos_limit = std::cos(options.max_normal_angle_degrees * M_PI / 180.0);
  const double max_sq =
      options.max_distance > 0.0 ? options.max_distance * options.max_distance : HUGE_VAL;
  mesh::Positions closest(num_vertices, 3);
  std::vector<char> valid(num_vertices, 0);
  // Each vertex's previous closest face: vertices move little between iterations, so it bounds
  // the next search from the start (the same answer, a fraction of the tree visited).
  std::vector<int> last_face(num_vertices, -1);
  // The queries run in the spatial (Morton) order of the vertices after the markers-only solve:
  // consecutive queries then walk the same part of the tree, which at 600k target triangles no
  // longer fits the cache (vertex order, e.g. after a subdivision, jumps across the garment).
  const std::vector<int> query_order = MortonOrder(current, sys.free_vertices);
  auto find_closest = [&]() -> double {
    const mesh::Positions normals = geometry::VertexNormals(current, faces);
    util::ParallelFor(num_free, kMaxThreads, [&](int i) {
      const int v = query_order[i];
      const Eigen::Vector3d q = current.row(v).transpose();
      Eigen::Vector3d n = normals.row(v).transpose();
      const double length = n.norm();
      valid[v] = 0;
      if (!(length > 0.0)) return;
      n /= length;
      geometry::TriangleIndex::FaceFilter filter;
      filter.facing = n;
      filter.min_cosine = cos_limit;
      filter.group = use_groups ? options.source_vertex_groups[v] : -1;
      const geometry::TriangleIndex::Hit hit = target_index.ClosestIf(q, filter, last_face[v]);
      last_face[v] = hit.face;
      if (hit.face < 0 || !(hit.squared_distance <= max_sq)) return;
      closest.row(v) = hit.point.transpose();
      valid[v] = 1;
    });
    double sum = 0.0;
    int count = 0;
    for (int u = 0; u < num_free; ++u) {
      const int v = sys.free_vertices[u];
      if (!valid[v]) continue;
      sum += (closest.row(v) - current.row(v)).norm();
      ++count;
    }
    return count > 0 ? sum / count : 0.0;
  };

  const int steps = options.closest_weight_steps;
  for (int step = 0; step < steps; ++step) {
    const double t = steps > 1 ? static_cast<double>(step) / (steps - 1) : 1.0;
    const double wc = options.closest_weight_start *
                      std::pow(options.closest_weight_end / options.closest_weight_start, t);
    // Steps with wc > 0 are solved by preconditioned conjugate gradients, warm-started from the
    // previous solution, instead of a new factorisation (seconds at 100k triangles): the
    // closest-point diagonal wc / L^2 makes the vertex block well conditioned, so Jacobi suits it,
    // and the fourth-vertex block, which wc does not touch, is preconditioned by its own exact
    // factor (computed once). CG runs to a 1e-10 relative residual, i.e. the same solution as the
    // direct solve up to round-off; should it not converge, the step refactors.
    iterative = use_cg && setup_iterative(wc);
    if (!iterative) {
      if (absl::Status s = factor(wc); !s.ok()) return s;
    }
    for (int iteration = 0; iteration < options.iterations_per_step; ++iteration) {
      result.mean_distance.push_back(find_closest());
      if (absl::Status s = cancel.Check(); !s.ok()) return s;
      Rows3 rhs = base_rhs();
      for (int u = 0; u < num_free; ++u) {
        const int v = sys.free_vertices[u];
        // Without a valid point the vertex is held where it is (see the header).
        rhs.row(u) += (wc * inv_l2) * (valid[v] ? closest.row(v) : current.row(v));
      }
      if (iterative) {
        if (Pcg(full, vertex_jacobi, lagged ? nullptr : &fourth_block, rhs, kCgMaxIterations,
                last_solution, &result.cg_iterations)) {
          for (int u = 0; u < num_free; ++u) {
            current.row(sys.free_vertices[u]) = last_solution.row(u);
          }
          if (absl::Status s = cancel.Check(); !s.ok()) return s;
        } else {
          iterative = false;
          if (absl::Status s = factor(wc); !s.ok()) return s;
          if (absl::Status s = solve(rhs); !s.ok()) return s;
        }
      } else if (absl::Status s = solve(rhs); !s.ok()) {
        return s;
      }
      ++result.iterations;
    }
  }
  if (steps > 0) {
    result.mean_distance.push_back(find_closest());
    for (int u = 0; u < num_free; ++u) {
      if (!valid[sys.free_vertices[u]]) result.unmatched_vertices.push_back(sys.free_vertices[u]);
    }
  }
  result.deformed = std::move(current);
  return result;
}

}  // namespace tryon::correspondence
