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
#include <optional>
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
  // icp.fourth_vertices is replaced by `fourth_vertices`, or when that is unset by the mode's
  // default (FourthVerticesFor).
  correspondence::NonRigidIcpOptions icp;
  std::optional<correspondence::FourthVertices> fourth_vertices;
  int max_threads = 2;
};

// What a correspondence is made of, for a person to look at: the source reference laid onto the
// target by the non-rigid ICP (the source's vertex order), and the triangle pairs the transfer
// averages over. Kept with the cached correspondence, so a later pose shows the same one.
struct CorrespondenceView {
  mesh::Positions deformed_source;
  std::vector<correspondence::TrianglePair> pairs;
  size_t memory_bytes() const {
    return sizeof(double) * static_cast<size_t>(deformed_source.size()) +
           sizeof(correspondence::TrianglePair) * pairs.size();
  }
};

struct PreparedCorrespondence {
  std::shared_ptr<const correspondence::CorrespondenceTransfer> transfer;
  std::shared_ptr<const CorrespondenceView> view;
  std::vector<std::pair<std::string, double>> quality;
  // For the user, e.g. more than kUnmatchedWarningShare of a mesh's triangles without a
  // counterpart (kept with the cached correspondence, so every pose through it says so).
  std::vector<std::string> warnings;
};

// A correspondence leaving more than this share of either mesh's triangles unmatched warns: those
// triangles take no part in the transfer (source) or only follow their neighbours (target).
inline constexpr double kUnmatchedWarningShare = 0.01;

// 128 bits of content hash (ContentKey): the cache cannot afford to keep the inputs.
using CorrespondenceKey = ContentKey;
using CorrespondenceCache =
    util::LruCache<CorrespondenceKey, PreparedCorrespondence, ContentKeyHash>;

// The fourth-vertex mode a correspondence runs with: `requested` when set, else Sumner's unknowns
// in marker mode (the paper's minimiser: between bodies of different shape it halves the error of
// lagged fourth vertices, tests/core/correspondence/marker_fidelity_test.cc) and lagged fourth
// vertices in pattern mode (its dense markers leave few free vertices, so the lagged solves stay
// as accurate on the tees, garment_transfer_test, while Sumner's unknowns add one per triangle:
// 6x the ICP time at 90k / 158k triangles, bench_garment_transfer).
correspondence::FourthVertices FourthVerticesFor(
    bool use_pattern, std::optional<correspondence::FourthVertices> requested);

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
