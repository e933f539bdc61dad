#pragma once
// The `transfer` job without RPC: validate, optionally smooth the references, prepare (factor)
// the target's deformation-transfer system, or take it from the cache, then solve once per pose.

#include <cstdint>
#include <memory>
#include <string>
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

struct TransferJobInput {
  mesh::TriMesh source_reference;
  std::vector<mesh::TriMesh> source_deformed;  // one result per pose
  mesh::TriMesh target;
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

// Runs the job's stages through `runner`. `cache` may be null (no caching).
absl::StatusOr<TransferJobOutput> RunTransferJob(const TransferJobInput& input,
                                                 const TransferJobOptions& options,
                                                 PreparedTargetCache* cache, StageRunner& runner);

}  // namespace tryon::jobs
