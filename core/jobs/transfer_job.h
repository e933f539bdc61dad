#pragma once
// The `transfer` job without RPC, in two phases so that a caller can overlap them with I/O:
//  1. PrepareTransfer: everything that depends on the references only (validation, smoothing,
//     and either the target's factorisation when source and target share topology, or the whole
//     correspondence of core/jobs/correspondence_stages.h when they do not), taken from a cache
//     when the same references were seen before;
//  2. ApplyTransfer: one solve per pose of the source.
// The server decodes the poses while phase 1 runs; RunTransferJob chains both for other callers.
// Meshes are shared by pointer: a mesh decoded once (or held by the asset cache) is never copied.

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "core/correspondence/correspondence_transfer.h"
#include "core/correspondence/marker.h"
#include "core/jobs/correspondence_stages.h"
#include "core/jobs/stage_runner.h"
#include "core/mesh/tri_mesh.h"
#include "core/mesh/validate.h"
#include "core/transfer/deformation_transfer.h"
#include "core/util/lru_cache.h"

namespace tryon::jobs {

// kDefault is the mode's own choice: none for same topology, HC (Humphrey) for the pattern mode
// (the transfer paper smooths both garments into references), none for markers.
enum class Smoothing { kDefault, kNone, kTaubin, kHumphrey };

// How source triangles correspond to target triangles (see the proto's TransferMode).
enum class TransferMode { kAuto, kSameTopology, kPattern, kMarkers };

struct TransferJobOptions {
  TransferMode mode = TransferMode::kAuto;
  Smoothing smoothing = Smoothing::kDefault;
  int smoothing_iterations = 10;
  mesh::MeshLimits limits;
  CorrespondenceOptions correspondence;  // pattern and markers modes
  // Pattern and markers modes: return the correspondence the job used (TransferJobOutput::view).
  bool correspondence_view = false;
};

using MeshPtr = std::shared_ptr<const mesh::TriMesh>;

// What phase 1 needs: the two references, and optionally patterns and markers.
struct TransferReferences {
  MeshPtr source_reference;
  MeshPtr target;
  MeshPtr source_pattern;  // null: the source's UV charts (pattern mode)
  MeshPtr target_pattern;
  std::vector<correspondence::Marker> markers;
};

struct TransferJobInput {
  TransferReferences references;
  std::vector<MeshPtr> source_deformed;  // one result per pose
};

struct TransferJobOutput {
  std::vector<mesh::TriMesh> results;  // the target's topology, posed like each source_deformed
  std::vector<std::pair<std::string, double>> quality;
  std::vector<std::string> warnings;
  // With TransferJobOptions::correspondence_view in the pattern and markers modes; else null.
  std::shared_ptr<const CorrespondenceView> view;
};

// A prepared target kept between jobs: a new pose of a known target is a back-substitution.
struct PreparedTarget {
  mesh::Positions positions;  // the (smoothed) reference it was built from, to verify a hit
  mesh::Triangles faces;
  std::shared_ptr<const transfer::DeformationTransfer> solver;
};
using PreparedTargetCache = util::LruCache<uint64_t, PreparedTarget>;

struct TransferCaches {
  PreparedTargetCache* targets = nullptr;          // same topology; null = no caching
  CorrespondenceCache* correspondences = nullptr;  // other modes
};

// The outcome of phase 1: what every pose of this job needs.
struct PreparedTransfer {
  TransferReferences references;
  TransferMode mode = TransferMode::kSameTopology;  // resolved, never kAuto
  mesh::Positions source_reference;                 // after smoothing (the gradients' rest shape)
  mesh::Positions target_reference;                 // after smoothing (what the result deforms)
  std::shared_ptr<const transfer::DeformationTransfer> solver;                   // same topology
  std::shared_ptr<const correspondence::CorrespondenceTransfer> correspondence;  // other modes
  std::shared_ptr<const CorrespondenceView> view;                                // other modes
  bool cache_hit = false;
  std::vector<std::pair<std::string, double>> quality;
  std::vector<std::string> warnings;  // for the user (see PreparedCorrespondence::warnings)
};

// The mode kAuto resolves to for these references (see the proto's TransferMode).
TransferMode ResolveTransferMode(const TransferReferences& references, TransferMode requested);

// Phase 1 (stages "validate", "smooth" when asked, then "prepare" for the same topology or the
// correspondence stages otherwise).
absl::StatusOr<PreparedTransfer> PrepareTransfer(const TransferReferences& references,
                                                 const TransferJobOptions& options,
                                                 const TransferCaches& caches, StageRunner& runner);

// Phase 2 (stage "transfer"): validates each pose against the source reference and solves it.
absl::StatusOr<TransferJobOutput> ApplyTransfer(const PreparedTransfer& prepared,
                                                const std::vector<MeshPtr>& source_deformed,
                                                const TransferJobOptions& options,
                                                StageRunner& runner);

// Both phases in order.
absl::StatusOr<TransferJobOutput> RunTransferJob(const TransferJobInput& input,
                                                 const TransferJobOptions& options,
                                                 const TransferCaches& caches, StageRunner& runner);

}  // namespace tryon::jobs
