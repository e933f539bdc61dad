#include "core/fitting/abnormality_repair.h"

#include <cmath>

#include <Eigen/OrderingMethods>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include "absl/strings/str_cat.h"
#include "core/fitting/fit_quality.h"
#include "core/fitting/penetration.h"
#include "core/geometry/local_rotations.h"
#include "core/geometry/vertex_adjacency.h"
#include "core/status_macros.h"

namespace tryon::fitting {
namespace {

using SparseMatrix = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;
using Solver = Eigen::SimplicialLDLT<SparseMatrix, Eigen::Lower, Eigen::AMDOrdering<int>>;

// Per flagged vertex its index among the unknowns, or -1: sound, or flagged in a flagged patch
// that touches no sound vertex (nothing to rebuild it from; it is left as it is).
std::vector<int> Unknowns(const geometry::VertexAdjacency& adjacency,
                          const std::vector<uint8_t>& flagged, int* count) {
  const int n = adjacency.num_vertices();
  std::vector<int> patch(n, -1), index(n, -1);
  std::vector<uint8_t> anchored;
  std::vector<int> stack;
  for (int seed = 0; seed < n; ++seed) {
    if (!flagged[seed] || patch[seed] >= 0) continue;
    const int id = static_cast<int>(anchored.size());
    anchored.push_back(0);
    patch[seed] = id;
    stack.push_back(seed);
    while (!stack.empty()) {
      const int v = stack.back();
      stack.pop_back();
      for (int i = adjacency.offsets[v]; i < adjacency.offsets[v + 1]; ++i) {
        const int w = adjacency.neighbors[i];
        if (!flagged[w]) {
          anchored[id] = 1;
        } else if (patch[w] < 0) {
          patch[w] = id;
          stack.push_back(w);
        }
      }
    }
  }
  *count = 0;
  for (int v = 0; v < n; ++v) {
    if (patch[v] >= 0 && anchored[patch[v]]) index[v] = (*count)++;
  }
  return index;
}

// Rebuilds the flagged vertices from their sound surroundings: each one-ring's rotation from C_R
// (geometry::LocalRotations) is interpolated harmonically from the sound vertices into the
// region, and the positions are the least-squares fit of C_R's edges turned by those rotations,
// sum over edges |p_i - p_j - (R_i + R_j) / 2 (x_i - x_j)|^2, with the sound vertices fixed. A
// region that the transfer folded or a crease tore is laid out again as its surroundings turn,
// whatever the pose: a plain translation field cannot turn (a walking leg's region came out
// 316 mm off with one).
absl::Status RebuildFlagged(const mesh::TriMesh& rest, const geometry::VertexAdjacency& adjacency,
                            const std::vector<uint8_t>& flagged, mesh::Positions& positions) {
  int m = 0;
  const std::vector<int> index = Unknowns(adjacency, flagged, &m);
  if (m == 0) return absl::OkStatus();
  const int n = rest.num_vertices();
  // Rotations are measured on the sound border only: the unknowns' are interpolated.
  std::vector<uint8_t> border(n, 0);
  for (int v = 0; v < n; ++v) {
    if (index[v] < 0) continue;
    for (int k = adjacency.offsets[v]; k < adjacency.offsets[v + 1]; ++k) {
      if (index[adjacency.neighbors[k]] < 0) border[adjacency.neighbors[k]] = 1;
    }
  }
  std::vector<Eigen::Matrix3d> rotation =
      geometry::LocalRotations(adjacency, rest.faces, rest.positions, positions, &border);
  // The reduced uniform Laplacian over the unknowns; sound neighbours go to the right-hand sides.
  std::vector<Eigen::Triplet<double, int>> triplets;
  Eigen::Matrix<double, Eigen::Dynamic, 9> rotation_rhs = Eigen::MatrixXd::Zero(m, 9);
  for (int v = 0; v < n; ++v) {
    const int i = index[v];
    if (i < 0) continue;
    triplets.emplace_back(i, i, adjacency.degree(v));
    for (int k = adjacency.offsets[v]; k < adjacency.offsets[v + 1]; ++k) {
      const int w = adjacency.neighbors[k];
      // A neighbour that is no unknown is sound: a flagged one would be in the same patch.
      if (index[w] >= 0) {
        triplets.emplace_back(i, index[w], -1.0);
      } else {
        rotation_rhs.row(i) += Eigen::Map<const Eigen::Matrix<double, 1, 9>>(rotation[w].data());
      }
    }
  }
  SparseMatrix laplacian(m, m);
  laplacian.setFromTriplets(triplets.begin(), triplets.end());
  Solver solver(laplacian);
  if (solver.info() != Eigen::Success) {
    return absl::InternalError(
        absl::StrCat("mesh '", rest.name, "': the repair system could not be factored"));
  }
  const Eigen::MatrixXd blended = solver.solve(Eigen::MatrixXd(rotation_rhs));
  for (int v = 0; v < n; ++v) {
    const int i = index[v];
    if (i < 0) continue;
    Eigen::Matrix3d r;
    Eigen::Map<Eigen::Matrix<double, 1, 9>>(r.data()) = blended.row(i);
    rotation[v] = geometry::NearestRotation(r);
  }
  Eigen::MatrixXd position_rhs = Eigen::MatrixXd::Zero(m, 3);
  for (int v = 0; v < n; ++v) {
    const int i = index[v];
    if (i < 0) continue;
    for (int k = adjacency.offsets[v]; k < adjacency.offsets[v + 1]; ++k) {
      const int w = adjacency.neighbors[k];
      const Eigen::Vector3d edge = (rest.positions.row(v) - rest.positions.row(w)).transpose();
      position_rhs.row(i) += (0.5 * (rotation[v] + rotation[w]) * edge).transpose();
      if (index[w] < 0) position_rhs.row(i) += positions.row(w);
    }
  }
  const Eigen::MatrixXd solved = solver.solve(position_rhs);
  for (int v = 0; v < n; ++v) {
    if (index[v] >= 0) positions.row(v) = solved.row(index[v]);
  }
  return absl::OkStatus();
}

// `seeds`: the abnormal vertices before growing them by the rings.
std::vector<uint8_t> Abnormal(const mesh::TriMesh& rest, const geometry::VertexAdjacency& adjacency,
                              const std::vector<std::array<int, 2>>& fold_candidates,
                              const mesh::Positions& positions,
                              const AbnormalityRepairOptions& options, int* seeds) {
  const int n = rest.num_vertices();
  std::vector<uint8_t> flagged(n, 0);
  const double shortest = 1.0 / options.max_stretch;
  for (int v = 0; v < n; ++v) {
    for (int i = adjacency.offsets[v]; i < adjacency.offsets[v + 1]; ++i) {
      const int w = adjacency.neighbors[i];
      if (w < v) continue;
      const double rest_length = (rest.positions.row(v) - rest.positions.row(w)).norm();
      if (!(rest_length > 0)) continue;
      const double ratio = (positions.row(v) - positions.row(w)).norm() / rest_length;
      if (ratio > options.max_stretch || ratio < shortest) flagged[v] = flagged[w] = 1;
    }
  }
  const std::vector<uint8_t> flipped = FlippedFaces(rest, fold_candidates, positions);
  for (int f = 0; f < rest.num_faces(); ++f) {
    if (!flipped[f]) continue;
    for (int k = 0; k < 3; ++k) flagged[rest.faces(f, k)] = 1;
  }
  *seeds = 0;
  for (uint8_t f : flagged) *seeds += f;
  for (int ring = 0; ring < options.rings; ++ring) {
    std::vector<uint8_t> grown = flagged;
    for (int v = 0; v < n; ++v) {
      if (!flagged[v]) continue;
      for (int i = adjacency.offsets[v]; i < adjacency.offsets[v + 1]; ++i) {
        grown[adjacency.neighbors[i]] = 1;
      }
    }
    flagged = std::move(grown);
  }
  return flagged;
}

// The faces with a flagged corner as a mesh of their own, at C_R: its vertices are the flagged
// ones and their sound neighbours, which stay pinned.
struct Patch {
  mesh::TriMesh rest;
  std::vector<int> vertices;    // patch vertex -> garment vertex
  std::vector<uint8_t> pinned;  // per patch vertex
};

Patch ExtractPatch(const mesh::TriMesh& rest, const std::vector<uint8_t>& flagged) {
  Patch patch;
  patch.rest.name = rest.name;
  std::vector<int> local(rest.num_vertices(), -1);
  std::vector<int> faces;
  for (int f = 0; f < rest.num_faces(); ++f) {
    const bool touched =
        flagged[rest.faces(f, 0)] || flagged[rest.faces(f, 1)] || flagged[rest.faces(f, 2)];
    if (!touched) continue;
    faces.push_back(f);
    for (int k = 0; k < 3; ++k) {
      const int v = rest.faces(f, k);
      if (local[v] >= 0) continue;
      local[v] = static_cast<int>(patch.vertices.size());
      patch.vertices.push_back(v);
      patch.pinned.push_back(flagged[v] ? 0 : 1);
    }
  }
  patch.rest.positions.resize(static_cast<Eigen::Index>(patch.vertices.size()), 3);
  for (size_t i = 0; i < patch.vertices.size(); ++i) {
    patch.rest.positions.row(static_cast<Eigen::Index>(i)) = rest.positions.row(patch.vertices[i]);
  }
  patch.rest.faces.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t i = 0; i < faces.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      patch.rest.faces(static_cast<Eigen::Index>(i), k) = local[rest.faces(faces[i], k)];
    }
  }
  return patch;
}

}  // namespace

std::vector<uint8_t> AbnormalVertices(const mesh::TriMesh& rest, const mesh::Positions& positions,
                                      const AbnormalityRepairOptions& options) {
  int seeds = 0;
  return Abnormal(rest, geometry::BuildVertexAdjacency(rest.num_vertices(), rest.faces),
                  FoldCandidates(rest), positions, options, &seeds);
}

absl::StatusOr<AbnormalityRepairReport> RepairAbnormalities(
    const mesh::TriMesh& rest, mesh::Positions& positions, const geometry::TriangleIndex& body,
    const ClothRelaxationOptions& relax_options, const AbnormalityRepairOptions& options,
    const jobs::CancelToken& cancel) {
  if (positions.rows() != rest.num_vertices() || !positions.allFinite()) {
    return absl::InvalidArgumentError(
        absl::StrCat("mesh '", rest.name, "': abnormality repair got ", positions.rows(),
                     " positions for ", rest.num_vertices(), " vertices (or non-finite)"));
  }
  if (!(options.max_stretch > 1) || options.rings < 0 || options.widen_rings < 0 ||
      options.iterations < 0 || options.max_rounds < 0 || !(options.clearance >= 0)) {
    return absl::InvalidArgumentError(
        "abnormality repair needs max_stretch > 1, clearance >= 0 and non-negative rings, "
        "widen_rings, iterations and rounds");
  }
  AbnormalityRepairReport report;
  ClothRelaxationOptions relax = relax_options;
  relax.iterations = options.iterations;
  relax.clearance = options.clearance;
  PenetrationOptions push;
  push.clearance = options.clearance;
  push.threads = options.threads;
  const geometry::VertexAdjacency adjacency =
      geometry::BuildVertexAdjacency(rest.num_vertices(), rest.faces);
  const std::vector<std::array<int, 2>> fold_candidates = FoldCandidates(rest);
  int seeds = 0;
  std::vector<uint8_t> flagged =
      Abnormal(rest, adjacency, fold_candidates, positions, options, &seeds);
  report.seeds_before = seeds;
  bool widened = false;
  while (seeds > 0 && report.rounds < options.max_rounds) {
    RETURN_IF_ERROR(cancel.Check());
    mesh::Positions repaired = positions;
    RETURN_IF_ERROR(RebuildFlagged(rest, adjacency, flagged, repaired));
    // Push and relax the flagged region alone, inside its pinned border: the rest of the garment
    // is sound and stays as the main relaxation left it.
    const Patch patch = ExtractPatch(rest, flagged);
    mesh::Positions local(static_cast<Eigen::Index>(patch.vertices.size()), 3);
    std::vector<uint8_t> movable(patch.vertices.size());
    for (size_t i = 0; i < patch.vertices.size(); ++i) {
      local.row(static_cast<Eigen::Index>(i)) = repaired.row(patch.vertices[i]);
      movable[i] = !patch.pinned[i];
    }
    RETURN_IF_ERROR(PushOutOfBody(body, patch.rest.faces, local, push, movable, cancel).status());
    ASSIGN_OR_RETURN(std::unique_ptr<ClothRelaxation> relaxation,
                     ClothRelaxation::Prepare(patch.rest, relax_options, patch.pinned));
    ASSIGN_OR_RETURN(ClothRelaxationResult relaxed, relaxation->Relax(local, &body, relax, cancel));
    for (size_t i = 0; i < patch.vertices.size(); ++i) {
      if (movable[i]) {
        repaired.row(patch.vertices[i]) = relaxed.positions.row(static_cast<Eigen::Index>(i));
      }
    }
    ++report.rounds;
    report.flagged.push_back(0);
    for (uint8_t f : flagged) report.flagged.back() += f;
    // A round is kept only when it leaves fewer abnormal vertices: where a crease folds the patch
    // again the same way, the next rounds would only trade one fold for another.
    int after = 0;
    std::vector<uint8_t> next =
        Abnormal(rest, adjacency, fold_candidates, repaired, options, &after);
    if (after >= seeds) {
      if (widened || options.widen_rings <= 0) break;
      // Once, the same abnormal vertices with a wider patch: a fold may need more room.
      widened = true;
      AbnormalityRepairOptions wider = options;
      wider.rings += options.widen_rings;
      flagged = Abnormal(rest, adjacency, fold_candidates, positions, wider, &after);
      continue;
    }
    positions = std::move(repaired);
    flagged = std::move(next);
    seeds = after;
    ++report.kept;
  }
  report.seeds_after = seeds;
  return report;
}

}  // namespace tryon::fitting
