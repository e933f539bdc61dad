#pragma once
// The correspondence half of a transfer between meshes of different topology: the stages that
// turn (source reference, target) into a prepared many-to-many deformation transfer.
//   "pattern"          (pattern mode) 2D sewing-pattern correspondence -> vertex markers
//   "icp"              non-rigid ICP of the source reference onto the target, markers as
//                      hard constraints (Sumner & Popovic's correspondence phase)
//   "match_triangles"  many-to-many triangle correspondence both ways, compatible normals
//   "prepare"          the weighted deformation-transfer factorisation of the target
// The result depends on the references, the patterns, the markers and the options only, so it
// is cached by their content: another pose for the same pair is a back-substitution.

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "core/correspondence/correspondence_transfer.h"
#include "core/correspondence/marker.h"
#include "core/correspondence/nonrigid_icp.h"
#include "core/jobs/content_key.h"
#include "core/jobs/stage_runner.h"
#include "core/mesh/tri_mesh.h"
#include "core/pattern/panel_pairing.h"
#include "core/pattern/pattern.h"
#include "core/util/lru_cache.h"

namespace tryon::jobs {

struct CorrespondenceInputs {
  // The references as the transfer sees them (smoothed when the job smooths).
  const mesh::TriMesh* source_reference = nullptr;
  const mesh::TriMesh* target = nullptr;
  bool use_pattern = false;
  const mesh::TriMesh* source_pattern = nullptr;  // null: the source's UV charts
  const mesh::TriMesh* target_pattern = nullptr;
  std::vector<correspondence::Marker> markers;  // the user's; they win over pattern markers
};

struct CorrespondenceOptions {
  pattern::PairingOptions pairing;
  double pattern_uv_tolerance = 0;  // 0 = 1% of the pattern's extent
  correspondence::NonRigidIcpOptions icp;
  int max_threads = 2;
};

struct PreparedCorrespondence {
  std::shared_ptr<const correspondence::CorrespondenceTransfer> transfer;
  std::vector<std::pair<std::string, double>> quality;
};

// 128 bits of content hash (ContentKey): the cache cannot afford to keep the inputs.
using CorrespondenceKey = ContentKey;
using CorrespondenceCache =
    util::LruCache<CorrespondenceKey, PreparedCorrespondence, ContentKeyHash>;

// The UV tolerance for mapping a separately sent pattern onto its garment: `requested` when
// > 0, else 1% of the pattern's bounding-box diagonal (pattern units).
double PatternUvTolerance(const pattern::Pattern& pattern, double requested);

// The key of (inputs, options): every position, face, UV, label and option that the result
// depends on.
CorrespondenceKey MakeCorrespondenceKey(const CorrespondenceInputs& inputs,
                                        const CorrespondenceOptions& options);

// Runs the stages above. INVALID_ARGUMENT for markers out of range or contradicting, a source
// component without any marker, patterns that share no label, missing UVs or labels in pattern
// mode; CANCELLED / DEADLINE_EXCEEDED from the runner's token.
absl::StatusOr<PreparedCorrespondence> BuildCorrespondence(const CorrespondenceInputs& inputs,
                                                           const CorrespondenceOptions& options,
                                                           StageRunner& runner);

}  // namespace tryon::jobs
