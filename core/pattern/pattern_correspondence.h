#pragma once
// Semantic 2D sewing-pattern correspondence between two garments (paper §5), turned into
// vertex markers between the garments (§5.6): panels pair by label (panel_pairing.h), each pair
// gets a dense one-to-one vertex correspondence (panel_correspondence.h), and each pattern
// vertex pair becomes a garment vertex pair through the shared UVs (pattern.h). The markers
// constrain the non-rigid ICP that follows.

#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "core/correspondence/marker.h"
#include "core/pattern/panel_correspondence.h"
#include "core/pattern/panel_pairing.h"
#include "core/pattern/pattern.h"
#include "core/util/cancel_token.h"

namespace tryon::pattern {

struct PatternCorrespondenceOptions {
  PairingOptions pairing;
  PanelMatchOptions panel;
  int max_threads = 1;  // panel pairs are independent; >1 runs them in parallel
};

struct PanelCorrespondenceStats {
  std::string source_label;
  std::string target_label;
  int source_vertices = 0;
  int target_vertices = 0;
  double rotation_degrees = 0;  // the alignment's rotation
  int source_corners = 0;       // found
  int target_corners = 0;
  int matched_corners = 0;
  int contour_pairs = 0;  // including the corner pairs
  int vertex_pairs = 0;   // dense 2D pairs
  int markers = 0;        // garment vertex pairs this panel contributed
};

struct PatternCorrespondence {
  // One-to-one: no source or target garment vertex appears twice. A seam vertex belongs to
  // several panels; the first panel pair (in source panel order) that pairs it keeps it.
  std::vector<correspondence::Marker> markers;
  std::vector<PanelCorrespondenceStats> panels;
  std::vector<std::string> unpaired_source;
  std::vector<std::string> unpaired_target;
  // 2D -> 3D: exact through UV wedges, or by nearest UV within a tolerance (see pattern.h).
  bool exact_uvs = true;
  double uv_tolerance = 0.0;  // the larger of the two patterns'
  int uv_misses = 0;          // pattern vertices with no garment vertex (both patterns)
  int unmapped_pairs = 0;     // 2D pairs dropped because a side had no garment vertex
  int duplicate_pairs = 0;    // 2D pairs dropped because a garment vertex was taken already

  // What the markers came from, for inspection (correspondence_obj.h).
  Pairing pairing;
  std::vector<PanelMatch> matches;  // one per pairing.pairs entry
};

// Patterns in, markers out. INVALID_ARGUMENT when the patterns share no label, a paired panel
// is degenerate, or a merge/split cannot be applied; CANCELLED / DEADLINE_EXCEEDED.
absl::StatusOr<PatternCorrespondence> ComputePatternCorrespondence(
    const Pattern& source, const Pattern& target, const PatternCorrespondenceOptions& options = {},
    const util::CancelToken& cancel = util::NeverCancelled());

// Both garments' patterns from their UV charts (PatternFromUvCharts: UVs and face labels
// needed), then as above.
absl::StatusOr<PatternCorrespondence> ComputeGarmentCorrespondence(
    const mesh::TriMesh& source, const mesh::TriMesh& target,
    const PatternCorrespondenceOptions& options = {},
    const util::CancelToken& cancel = util::NeverCancelled());

}  // namespace tryon::pattern
