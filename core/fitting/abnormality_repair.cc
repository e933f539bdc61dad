#include "core/fitting/abnormality_repair.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/fitting/fit_quality.h"
#include "core/fitting/patch_layout.h"
#include "core/fitting/penetration.h"
#include "core/geometry/vertex_adjacency.h"
#include "core/mesh/validate.h"
#include "core/status_macros.h"

namespace tryon::fitting {
namespace {

// What a round is judged by: the abnormal vertices before growing them by the rings (seeds) and
// the longest edge (as a ratio to its rest length).
struct Abnormality {
  int seeds = 0;
  double longest = 1.0;
};

// Whether a round that led from `before` to `after` is kept: fewer abnormal vertices, and not by
// gathering them into one deep tear. On the SMPL tee onto MakeHuman with its inputs moved by
// 1 um, one round in eight took the worst edge from 3.2x to 16x while it cleared vertices
// elsewhere; a round may not more than double the worst edge once it is past max_stretch.
bool Improves(const Abnormality& after, const Abnormality& before, double max_stretch) {
  return after.seeds < before.seeds && after.longest <= 2 * std::max(before.longest, max_stretch);
}

std::vector<uint8_t> Abnormal(const mesh::TriMesh& rest, const geometry::VertexAdjacency& adjacency,
                              const std::vector<std::array<int, 2>>& fold_candidates,
                              const mesh::Positions& positions,
                              const AbnormalityRepairOptions& options, Abnormality* found) {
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
      found->longest = std::max(found->longest, ratio);
    }
  }
  const std::vector<uint8_t> flipped = FlippedFaces(rest, fold_candidates, positions);
  for (int f = 0; f < rest.num_faces(); ++f) {
    if (!flipped[f]) continue;
    for (int k = 0; k < 3; ++k) flagged[rest.faces(f, k)] = 1;
  }
  found->seeds = 0;
  for (uint8_t f : flagged) found->seeds += f;
  geometry::GrowByRings(adjacency, options.rings, flagged);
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
  Abnormality found;
  return Abnormal(rest, geometry::BuildVertexAdjacency(rest.num_vertices(), rest.faces),
                  FoldCandidates(rest), positions, options, &found);
}

absl::StatusOr<AbnormalityRepairReport> RepairAbnormalities(
    const mesh::TriMesh& rest, mesh::Positions& positions, const geometry::TriangleIndex& body,
    const ClothRelaxationOptions& relax_options, const AbnormalityRepairOptions& options,
    const util::CancelToken& cancel) {
  if (positions.rows() != rest.num_vertices() || !positions.allFinite()) {
    return absl::InvalidArgumentError(
        absl::StrCat("mesh '", rest.name, "': abnormality repair got ", positions.rows(),
                     " positions for ", rest.num_vertices(), " vertices (or non-finite)"));
  }
  RETURN_IF_ERROR(mesh::ValidateStructure(rest));  // faces in range before anything indexes them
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
  relax.crease_rule = false;  // see the header
  PenetrationOptions push;
  push.clearance = options.clearance;
  push.crease_rule = false;
  push.threads = options.threads;
  const geometry::VertexAdjacency adjacency =
      geometry::BuildVertexAdjacency(rest.num_vertices(), rest.faces);
  const std::vector<std::array<int, 2>> fold_candidates = FoldCandidates(rest);
  Abnormality current;
  std::vector<uint8_t> flagged =
      Abnormal(rest, adjacency, fold_candidates, positions, options, &current);
  report.seeds_before = current.seeds;
  bool widened = false;
  while (current.seeds > 0 && report.rounds < options.max_rounds) {
    RETURN_IF_ERROR(cancel.Check());
    mesh::Positions repaired = positions;
    RETURN_IF_ERROR(LayOutFromBorder(rest, adjacency, flagged, repaired));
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
    // A round is kept only when it leaves fewer abnormal vertices (see Improves): where a crease
    // folds the patch again the same way, the next rounds would only trade one fold for another.
    Abnormality after;
    std::vector<uint8_t> next =
        Abnormal(rest, adjacency, fold_candidates, repaired, options, &after);
    if (!Improves(after, current, options.max_stretch)) {
      if (widened || options.widen_rings <= 0) break;
      // Once, the same abnormal vertices with a wider patch: a fold may need more room.
      widened = true;
      AbnormalityRepairOptions wider = options;
      wider.rings += options.widen_rings;
      Abnormality unchanged;
      flagged = Abnormal(rest, adjacency, fold_candidates, positions, wider, &unchanged);
      continue;
    }
    positions = std::move(repaired);
    flagged = std::move(next);
    current = after;
    ++report.kept;
  }
  report.seeds_after = current.seeds;
  return report;
}

}  // namespace tryon::fitting
