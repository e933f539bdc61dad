#include "core/jobs/fit_job.h"

#include <cmath>

#include "absl/strings/str_cat.h"
#include "core/fitting/abnormality_repair.h"
#include "core/fitting/body_part_index.h"
#include "core/fitting/body_segmentation.h"
#include "core/fitting/cloth_relaxation.h"
#include "core/fitting/field_smoothing.h"
#include "core/fitting/fit_quality.h"
#include "core/fitting/fold_opening.h"
#include "core/fitting/garment_binding.h"
#include "core/fitting/penetration.h"
#include "core/geometry/triangle_index.h"
#include "core/geometry/vertex_adjacency.h"
#include "core/status_macros.h"
#include "core/util/parallel_for.h"

namespace tryon::jobs {
namespace {

absl::Status RequireMillimetres(const mesh::TriMesh& body) {
  ASSIGN_OR_RETURN(fitting::BodyUnits units, fitting::DetectBodyUnits(body));
  if (units != fitting::BodyUnits::kMillimetres) {
    return absl::InvalidArgumentError(absl::StrCat(
        "body '", body.name,
        "' is in metres (its height is 0.5-2.6 units); the fit job takes millimetres: scale it by "
        "1000 (garment too)"));
  }
  return absl::OkStatus();
}

void AddQuality(const std::string& prefix, const fitting::FitQuality& q,
                std::vector<std::pair<std::string, double>>* out) {
  out->emplace_back(prefix + "inside_share", q.inside_share);
  out->emplace_back(prefix + "inside_vertices", q.inside);
  out->emplace_back(prefix + "mean_body_distance_mm", q.mean_body_distance);
  out->emplace_back(prefix + "stretch_within_10pct_share", q.stretch_within_share);
  out->emplace_back(prefix + "stretch_min", q.stretch_min);
  out->emplace_back(prefix + "stretch_max", q.stretch_max);
  out->emplace_back(prefix + "stretch_p05", q.stretch_p05);
  out->emplace_back(prefix + "stretch_p95", q.stretch_p95);
  out->emplace_back(prefix + "flipped_triangles", q.flipped);
  out->emplace_back(prefix + "turned_triangles", q.turned);
  out->emplace_back(prefix + "degenerate_triangles", q.degenerate);
}

// Edges used by one face only: a body with holes (a scan) still fits, but inside/outside is
// approximate near a hole's rim, so the count goes into the result as a warning.
int OpenEdges(const mesh::TriMesh& body) {
  const geometry::VertexAdjacency adjacency =
      geometry::BuildVertexAdjacency(body.num_vertices(), body.faces);
  return static_cast<int>(adjacency.boundary_neighbors.size()) / 2;
}

}  // namespace

absl::StatusOr<FitJobOutput> RunFitJob(const FitJobInput& input, const FitJobOptions& options,
                                       StageRunner& runner, const FitCaches& caches) {
  if (input.reference_body == nullptr || input.garment == nullptr || input.target_body == nullptr) {
    return absl::InvalidArgumentError("fit needs a reference_body, a garment and a target_body");
  }
  if (!(options.clearance_mm >= 0 && options.clearance_mm <= 50)) {
    return absl::InvalidArgumentError(
        absl::StrCat("clearance_mm must be in [0, 50], got ", options.clearance_mm));
  }
  if (options.repair_rounds < 0 || options.repair_rounds > 20) {
    return absl::InvalidArgumentError(
        absl::StrCat("repair_rounds must be in [0, 20], got ", options.repair_rounds));
  }
  if (options.relaxation_steps > 1000) {
    return absl::InvalidArgumentError(
        absl::StrCat("relaxation_steps must be at most 1000, got ", options.relaxation_steps));
  }
  const mesh::TriMesh& reference = *input.reference_body;
  const mesh::TriMesh& garment = *input.garment;
  const mesh::TriMesh& target = *input.target_body;
  const bool shared_topology = fitting::SharesTopology(reference, target);

  std::unique_ptr<geometry::TriangleIndex> reference_index;
  int open_edges[2] = {0, 0};  // reference, target
  RETURN_IF_ERROR(runner.Run("validate", [&](StageStats& stats) -> absl::Status {
    for (const mesh::TriMesh* m : {&reference, &garment, &target}) {
      RETURN_IF_ERROR(mesh::ValidateMesh(*m, options.limits));
    }
    RETURN_IF_ERROR(RequireMillimetres(reference));
    RETURN_IF_ERROR(RequireMillimetres(target));
    // The garment must be draped on the reference body (same frame and units), or every binding
    // is meaningless: measured as the mean distance of its vertices to the body.
    reference_index =
        std::make_unique<geometry::TriangleIndex>(reference.positions, reference.faces);
    std::vector<double> distance(garment.num_vertices());
    util::ParallelFor(garment.num_vertices(), 2, [&](int v) {
      distance[v] = std::sqrt(
          reference_index->Closest(garment.positions.row(v).transpose()).squared_distance);
    });
    double sum = 0;
    for (double d : distance) sum += d;
    const double mean = sum / std::max(1, garment.num_vertices());
    if (mean > options.max_garment_distance_mm) {
      return absl::InvalidArgumentError(absl::StrCat(
          "garment '", garment.name, "' is on average ", std::round(mean),
          " mm from reference_body '", reference.name, "' (at most ",
          options.max_garment_distance_mm,
          " mm expected): send the garment as draped on that body, in the same frame and units"));
    }
    stats.Set("garment_vertices", garment.num_vertices());
    stats.Set("reference_vertices", reference.num_vertices());
    stats.Set("target_vertices", target.num_vertices());
    stats.Set("garment_mean_distance_mm", mean);
    stats.Set("shared_topology", shared_topology ? 1 : 0);
    open_edges[0] = OpenEdges(reference);
    open_edges[1] = shared_topology ? open_edges[0] : OpenEdges(target);
    stats.Set("reference_body_open_edges", open_edges[0]);
    stats.Set("target_body_open_edges", open_edges[1]);
    return absl::OkStatus();
  }));

  fitting::BodySegmentation reference_segmentation, target_segmentation;
  // The target's BVH with its parts: the matching's part-restricted searches and every later
  // stage's plain ones (push-out, relaxation, quality).
  std::unique_ptr<const fitting::BodyPartIndex> target_parts;
  RETURN_IF_ERROR(runner.Run("segment", [&](StageStats& stats) -> absl::Status {
    // The two bodies are independent: segment them side by side (one when they share topology:
    // vertex i is the same body point on both).
    absl::Status status[2];
    const mesh::TriMesh* bodies[2] = {&reference, &target};
    fitting::BodySegmentation* out[2] = {&reference_segmentation, &target_segmentation};
    util::ParallelFor(shared_topology ? 1 : 2, 2, [&](int i) {
      auto s = fitting::SegmentBodyByMorse(*bodies[i], {}, runner.cancel());
      if (s.ok()) {
        *out[i] = *std::move(s);
      } else {
        status[i] = s.status();
      }
    });
    RETURN_IF_ERROR(status[0]);
    RETURN_IF_ERROR(status[1]);
    if (shared_topology) target_segmentation = reference_segmentation;
    ASSIGN_OR_RETURN(target_parts, fitting::BodyPartIndex::Build(target, target_segmentation));
    stats.Set("method_morse", 1);
    return absl::OkStatus();
  }));

  fitting::TransferredGarment transferred;
  fitting::FitQuality before;  // right after the transfer, for the "before" figures
  RETURN_IF_ERROR(runner.Run("transfer", [&](StageStats& stats) -> absl::Status {
    fitting::TransferOptions transfer_options;
    transfer_options.matching.mode = options.matching;
    transfer_options.reference_surface = reference_index.get();
    transfer_options.target_parts = target_parts.get();
    ASSIGN_OR_RETURN(transferred, fitting::TransferGarment(
                                      garment, reference, reference_segmentation, target,
                                      target_segmentation, transfer_options, runner.cancel()));
    stats.Set("valid_vertices", transferred.stats.num_valid);
    stats.Set("normal_check_failures", transferred.stats.normal_check_failures);
    stats.Set("border_vertices", transferred.stats.border_vertices);
    ASSIGN_OR_RETURN(
        before, fitting::MeasureFitQuality(garment, transferred.positions, transferred.positions,
                                           &target_parts->surface()));
    return absl::OkStatus();
  }));

  FitJobOutput output;
  mesh::Positions positions;
  RETURN_IF_ERROR(runner.Run("smooth_field", [&](StageStats& stats) -> absl::Status {
    ASSIGN_OR_RETURN(fitting::SmoothedField field,
                     fitting::SmoothTranslationField(garment, transferred.positions,
                                                     transferred.valid, {}, runner.cancel()));
    positions = std::move(field.positions);
    stats.Set("solved_vertices", field.solved_vertices);
    stats.Set("kept_unconstrained", field.kept_unconstrained);
    return absl::OkStatus();
  }));

  // The crease rule (penetration.h) reads the skin a vertex rests on off the garment's normals.
  // Those are sound when the garment moved with the body's own vertices (shared topology), and
  // noise after a transfer across topologies and poses, which crumples it: there the push-out
  // and the relaxation hold it against the plain closest skin. Measured: the SMPL tee onto
  // MakeHuman with its inputs moved by 1 um, 32 fits: with the rule 3 kept a fold the fold
  // opening could not open, without none did, and 96.0% of the edges end within 10% (95.7%);
  // the relaxation then needs no normals and re-queries no crease vertex every iteration. The
  // MakeHuman suit (shared topology) onto the female body, subdivided, keeps 2 flipped triangles
  // without the rule and none with it. (The repair and the fold opening always use the plain
  // skin: their patches are crumpled by definition.)
  const bool crease_rule = shared_topology;
  RETURN_IF_ERROR(runner.Run("push_out", [&](StageStats& stats) -> absl::Status {
    fitting::PenetrationOptions push;
    push.clearance = options.clearance_mm;
    push.crease_rule = crease_rule;
    ASSIGN_OR_RETURN(fitting::PenetrationReport report,
                     fitting::PushOutOfBody(target_parts->surface(), garment.faces, positions, push,
                                            {}, runner.cancel()));
    stats.Set("inside_before", report.inside_before);
    stats.Set("moved", report.moved);
    stats.Set("inside_after", report.inside_after);
    stats.Set("max_depth_mm", report.max_depth_before);
    return absl::OkStatus();
  }));

  if (options.relaxation_steps >= 0) {
    fitting::ClothRelaxationOptions relax;
    if (options.relaxation_steps > 0) relax.iterations = options.relaxation_steps;
    relax.clearance = options.clearance_mm;
    relax.crease_rule = crease_rule;
    std::shared_ptr<const fitting::ClothRelaxation> prepared;
    RETURN_IF_ERROR(runner.Run("relax", [&](StageStats& stats) -> absl::Status {
      // What Prepare depends on: the rest garment and the stiffnesses.
      ContentKeyBuilder key;
      key.Matrix(garment.positions);
      key.Matrix(garment.faces);
      for (double v : {relax.stretch_stiffness, relax.bending_stiffness, relax.shape_stiffness,
                       relax.inertia, static_cast<double>(relax.bending_rest)}) {
        key.Number(v);
      }
      if (caches.relaxations != nullptr) prepared = caches.relaxations->Get(key.key());
      stats.Set("cache_hit", prepared != nullptr ? 1 : 0);
      if (prepared == nullptr) {
        ASSIGN_OR_RETURN(std::unique_ptr<fitting::ClothRelaxation> fresh,
                         fitting::ClothRelaxation::Prepare(garment, relax));
        prepared = std::move(fresh);
        if (caches.relaxations != nullptr) {
          caches.relaxations->Put(key.key(), prepared, prepared->MemoryBytes());
        }
      }
      ASSIGN_OR_RETURN(
          fitting::ClothRelaxationResult result,
          prepared->Relax(positions, &target_parts->surface(), relax, runner.cancel()));
      positions = std::move(result.positions);
      stats.Set("iterations", result.iterations);
      stats.Set("contacts", result.contacts);
      stats.Set("refactorizations", result.refactorizations);
      return absl::OkStatus();
    }));
    if (options.repair_rounds > 0) {
      RETURN_IF_ERROR(runner.Run("repair", [&](StageStats& stats) -> absl::Status {
        fitting::AbnormalityRepairOptions repair;
        repair.max_rounds = options.repair_rounds;
        repair.clearance = options.clearance_mm;
        ASSIGN_OR_RETURN(fitting::AbnormalityRepairReport report,
                         fitting::RepairAbnormalities(garment, positions, target_parts->surface(),
                                                      relax, repair, runner.cancel()));
        stats.Set("abnormal_before", report.seeds_before);
        stats.Set("abnormal_after", report.seeds_after);
        stats.Set("rounds", report.rounds);
        stats.Set("rounds_kept", report.kept);
        return absl::OkStatus();
      }));
      RETURN_IF_ERROR(runner.Run("unfold", [&](StageStats& stats) -> absl::Status {
        fitting::FoldOpeningOptions unfold;
        unfold.clearance = options.clearance_mm;
        ASSIGN_OR_RETURN(fitting::FoldOpeningReport report,
                         fitting::OpenFolds(garment, positions, &target_parts->surface(), unfold,
                                            runner.cancel()));
        stats.Set("flipped_before", report.flipped_before);
        stats.Set("flipped_after", report.flipped_after);
        stats.Set("rounds", report.rounds);
        stats.Set("regions_kept", report.kept);
        return absl::OkStatus();
      }));
    }
  }

  RETURN_IF_ERROR(runner.Run("quality", [&](StageStats& stats) -> absl::Status {
    ASSIGN_OR_RETURN(fitting::FitQuality after,
                     fitting::MeasureFitQuality(garment, positions, transferred.positions,
                                                &target_parts->surface()));
    AddQuality("", after, &output.quality);
    output.quality.emplace_back("mean_body_distance_before_mm", before.mean_body_distance);
    output.quality.emplace_back("inside_share_before", before.inside_share);
    output.quality.emplace_back("stretch_within_10pct_share_before", before.stretch_within_share);
    output.quality.emplace_back("stretch_max_before", before.stretch_max);
    output.quality.emplace_back("reference_body_open_edges", open_edges[0]);
    output.quality.emplace_back("target_body_open_edges", open_edges[1]);
    output.quality.emplace_back("valid_share", static_cast<double>(transferred.stats.num_valid) /
                                                   std::max(1, garment.num_vertices()));
    stats.Set("inside_share", after.inside_share);
    stats.Set("stretch_within_10pct_share", after.stretch_within_share);
    stats.Set("flipped_triangles", after.flipped);
    return absl::OkStatus();
  }));
  output.garment = garment;
  output.garment.name = "garment";
  output.garment.positions = std::move(positions);
  output.garment.normals.resize(0, 3);
  return output;
}

}  // namespace tryon::jobs
