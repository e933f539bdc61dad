#pragma once
// The `fit` job without RPC: a garment draped on a reference body moved onto a target body of
// another shape, pose or topology at its real size (Lee, Ma and Choi 2013, with a cloth
// relaxation at the end). Stages:
//   "validate"     meshes, units (millimetres), the garment actually near the reference body
//   "segment"      both bodies into head, torso, arms and legs (Morse function on heat-method
//                  geodesics; a shared-topology target reuses the reference's segmentation)
//   "transfer"     garment bound to the reference body, carried through the body matching
//   "smooth_field" translation field re-solved at the vertices whose mapping is not trusted
//   "push_out"     vertices inside the target body moved out to the clearance
//   "relax"        a short projective-dynamics relaxation at the garment's rest lengths with
//                  collisions against the body (skipped when relaxation_steps < 0)
//   "quality"      penetration, stretch distribution, flipped and degenerate triangles,
//                  distances; and reference_body_open_edges / target_body_open_edges, a warning:
//                  a body with holes is fitted, but inside/outside is approximate at a hole's rim
// The result keeps the garment's vertex order and count.

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "core/fitting/body_matching.h"
#include "core/fitting/cloth_relaxation.h"
#include "core/jobs/content_key.h"
#include "core/jobs/stage_runner.h"
#include "core/mesh/tri_mesh.h"
#include "core/mesh/validate.h"
#include "core/util/lru_cache.h"

namespace tryon::jobs {

struct FitJobOptions {
  fitting::MatchMode matching = fitting::MatchMode::kSizePreserving;
  int relaxation_steps = 30;  // < 0: no relaxation (and no repair)
  // Rounds of abnormality repair after the relaxation (abnormality_repair.h), then the fold
  // opening (fold_opening.h); 0: neither.
  int repair_rounds = 4;
  double clearance_mm = 2.0;  // gap kept between garment and skin
  // A garment whose mean distance to the reference body exceeds this is not draped on it.
  double max_garment_distance_mm = 100.0;
  mesh::MeshLimits limits;
};

struct FitJobInput {
  std::shared_ptr<const mesh::TriMesh> reference_body;
  std::shared_ptr<const mesh::TriMesh> garment;
  std::shared_ptr<const mesh::TriMesh> target_body;
};

// Prepared relaxations (the garment's springs and factored matrix) by the garment's rest shape and
// the stiffnesses: a shop fits one garment onto many bodies (16 ms saved per job for an 8.6k-vertex
// suit, more for larger garments: the factorisation grows faster than the vertex count).
using RelaxationCache = util::LruCache<ContentKey, fitting::ClothRelaxation, ContentKeyHash>;
struct FitCaches {
  RelaxationCache* relaxations = nullptr;  // null = no caching
};

struct FitJobOutput {
  mesh::TriMesh garment;  // on the target body, the garment's topology, UVs and labels
  std::vector<std::pair<std::string, double>> quality;
};

// INVALID_ARGUMENT (naming the mesh) for bad meshes, bodies not in millimetres, a garment far
// from its reference body, or a body the segmentation cannot split into torso and four limbs
// (several pieces, arms fused to the body); CANCELLED / DEADLINE_EXCEEDED from the token.
absl::StatusOr<FitJobOutput> RunFitJob(const FitJobInput& input, const FitJobOptions& options,
                                       StageRunner& runner, const FitCaches& caches = {});

}  // namespace tryon::jobs
