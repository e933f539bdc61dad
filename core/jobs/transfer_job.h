#pragma once
// The `transfer` job without RPC, in two phases so that a caller can overlap them with I/O:
//  1. PrepareTransfer: everything that depends on the references only (validation, smoothing,
//     the target's factorisation), taken from the cache when the same target was seen before;
//  2. ApplyTransfer: one solve per pose of the source.
// The server decodes the poses while phase 1 runs; RunTransferJob chains both for other callers.
// Meshes are shared by pointer: a mesh decoded once (or held by the asset cache) is never copied.

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "core/jobs/stage_runner.h"
#include "core/mesh/tri_mesh.h"
#include "core/mesh/validate.h"
#include "core/transfer/deformation_transfer.h"
#include "core/util/lru_cache.h"

namespace tryon::jobs {

enum class Smoothing { kNone, kTaubin, kHumphrey };

struct TransferJobOptions {
  Smoothing smoothing = Smoothing::kNone;
  int smoothing_iterations = 10;
  mesh::MeshLimits limits;
};

using MeshPtr = std::shared_ptr<const mesh::TriMesh>;

// What phase 1 needs: the two references.
struct TransferReferences {
  MeshPtr source_reference;
  MeshPtr target;
};

struct TransferJobInput {
  TransferReferences references;
  std::vector<MeshPtr> source_deformed;  // one result per pose
};

struct TransferJobOutput {
  std::vector<mesh::TriMesh> results;  // the target's topology, posed like each source_deformed
  std::vector<std::pair<std::string, double>> quality;
};

// A prepared target kept between jobs: a new pose of a known target is a back-substitution.
struct PreparedTarget {
  mesh::Positions positions;  // the (smoothed) reference it was built from, to verify a hit
  mesh::Triangles faces;
  std::shared_ptr<const transfer::DeformationTransfer> solver;
};
using PreparedTargetCache = util::LruCache<uint64_t, PreparedTarget>;

// The outcome of phase 1: what every pose of this job needs.
struct PreparedTransfer {
  TransferReferences references;
  mesh::Positions source_reference;  // after smoothing (the gradients' rest shape)
  std::shared_ptr<const transfer::DeformationTransfer> solver;
  bool cache_hit = false;
  std::vector<std::pair<std::string, double>> quality;
};

// Phase 1 (stages "validate", "smooth" when asked, "prepare"). `cache` may be null.
absl::StatusOr<PreparedTransfer> PrepareTransfer(const TransferReferences& references,
                                                 const TransferJobOptions& options,
                                                 PreparedTargetCache* cache, StageRunner& runner);

// Phase 2 (stage "transfer"): validates each pose against the source reference and solves it.
absl::StatusOr<TransferJobOutput> ApplyTransfer(const PreparedTransfer& prepared,
                                                const std::vector<MeshPtr>& source_deformed,
                                                const TransferJobOptions& options,
                                                StageRunner& runner);

// Both phases in order.
absl::StatusOr<TransferJobOutput> RunTransferJob(const TransferJobInput& input,
                                                 const TransferJobOptions& options,
                                                 PreparedTargetCache* cache, StageRunner& runner);

}  // namespace tryon::jobs
