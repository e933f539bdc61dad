#pragma once
// Which source panel corresponds to which target panel (paper §5.1-5.2): panels pair by label.
// Where the two patterns cut the garment differently, options reshape them first:
//  - a merge joins several panels of one pattern into one (e.g. {lfsleeve, lbsleeve} -> lsleeve
//    when the other garment has one-piece sleeves). Panels are joined along the seam they share
//    on the garment (panel vertices standing for the same garment vertex): each further member
//    is moved rigidly so its seam lies on the seam of what is merged so far, and the seam
//    vertices are welded. This is the paper's "corresponding edges as constraints, then merge
//    the vertices of the corresponding edges", with the seam known exactly from the garment.
//  - a split cuts a panel by a line (e.g. at the waist) into two labelled pieces.
// Defaults: no merges, no splits; panels whose label the other pattern lacks stay unpaired (and
// are reported), and it is an error only when no label is shared at all.

#include <string>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "core/pattern/pattern.h"

namespace tryon::pattern {

struct PanelMerge {
  std::vector<std::string> members;  // at least two labels of the same pattern
  std::string merged_label;
};

struct PanelSplit {
  std::string label;
  // The line, in the panel's normalised bounding-box frame ((0,0) lower-left, (1,1) upper-right)
  // so one split fits garments of different sizes: through `point`, faces whose centroid lies on
  // the `normal` side go to `positive_label`, the others to `negative_label`. Default: a
  // horizontal cut half-way up.
  Eigen::Vector2d point{0.5, 0.5};
  Eigen::Vector2d normal{0.0, 1.0};
  std::string positive_label;
  std::string negative_label;
};

struct PairingOptions {
  std::vector<PanelMerge> source_merges;
  std::vector<PanelMerge> target_merges;
  std::vector<PanelSplit> source_splits;  // applied after the merges
  std::vector<PanelSplit> target_splits;
};

struct PanelPair {
  int source = -1;  // panel index in the (reshaped) source pattern
  int target = -1;
};

struct Pairing {
  Pattern source;  // the patterns after merges and splits
  Pattern target;
  std::vector<PanelPair> pairs;  // in source panel order
  std::vector<std::string> unpaired_source;
  std::vector<std::string> unpaired_target;
};

// Applies one merge. INVALID_ARGUMENT when a member is missing, named twice, or shares no seam
// vertex with the panels merged before it.
absl::Status MergePanels(const PanelMerge& merge, Pattern* pattern);

// Applies one split. INVALID_ARGUMENT when the panel is missing, a label is empty, the normal is
// zero, or the line leaves one side without faces.
absl::Status SplitPanel(const PanelSplit& split, Pattern* pattern);

// Reshapes both patterns and pairs their panels by label. INVALID_ARGUMENT (naming both
// patterns) when they share no label or a pattern has two panels with the same label.
absl::StatusOr<Pairing> PairPanels(const Pattern& source, const Pattern& target,
                                   const PairingOptions& options = {});

}  // namespace tryon::pattern
