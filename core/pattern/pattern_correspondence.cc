#include "core/pattern/pattern_correspondence.h"

#include <algorithm>
#include <unordered_set>

#include "core/status_macros.h"
#include "core/util/parallel_for.h"

namespace tryon::pattern {

absl::StatusOr<PatternCorrespondence> ComputePatternCorrespondence(
    const Pattern& source, const Pattern& target, const PatternCorrespondenceOptions& options,
    const util::CancelToken& cancel) {
  PatternCorrespondence out;
  ASSIGN_OR_RETURN(out.pairing, PairPanels(source, target, options.pairing));
  out.unpaired_source = out.pairing.unpaired_source;
  out.unpaired_target = out.pairing.unpaired_target;
  out.exact_uvs = source.exact_uvs && target.exact_uvs;
  out.uv_tolerance = std::max(source.uv_tolerance, target.uv_tolerance);
  out.uv_misses = source.uv_misses + target.uv_misses;
  const std::vector<PanelPair>& pairs = out.pairing.pairs;
  for (const PanelPair& pair : pairs) {
    RETURN_IF_ERROR(ValidatePanel(out.pairing.source.panels[pair.source], source.name));
    RETURN_IF_ERROR(ValidatePanel(out.pairing.target.panels[pair.target], target.name));
  }

  const int n = static_cast<int>(pairs.size());
  std::vector<absl::StatusOr<PanelMatch>> results(n, absl::UnknownError("not run"));
  util::ParallelFor(n, std::max(1, options.max_threads), [&](int i) {
    results[i] = MatchPanels(out.pairing.source.panels[pairs[i].source],
                             out.pairing.target.panels[pairs[i].target], options.panel, cancel);
  });
  out.matches.reserve(n);
  for (auto& result : results) {
    if (!result.ok()) return result.status();
    out.matches.push_back(*std::move(result));
  }

  std::unordered_set<int> used_source, used_target;
  for (int i = 0; i < n; ++i) {
    const Panel& s = out.pairing.source.panels[pairs[i].source];
    const Panel& t = out.pairing.target.panels[pairs[i].target];
    const PanelMatch& match = out.matches[i];
    PanelCorrespondenceStats stats;
    stats.source_label = s.label;
    stats.target_label = t.label;
    stats.source_vertices = s.num_vertices();
    stats.target_vertices = t.num_vertices();
    stats.rotation_degrees = match.rotation_degrees;
    stats.source_corners = static_cast<int>(match.source_corners.size());
    stats.target_corners = static_cast<int>(match.target_corners.size());
    stats.matched_corners = static_cast<int>(match.corner_pairs.size());
    stats.contour_pairs = static_cast<int>(match.contour_pairs.size());
    stats.vertex_pairs = static_cast<int>(match.vertex_pairs.size());
    for (const auto& [a, b] : match.vertex_pairs) {
      const int gs = s.garment_vertex[a], gt = t.garment_vertex[b];
      if (gs < 0 || gt < 0) {
        ++out.unmapped_pairs;
        continue;
      }
      if (used_source.count(gs) || used_target.count(gt)) {
        ++out.duplicate_pairs;
        continue;
      }
      used_source.insert(gs);
      used_target.insert(gt);
      out.markers.push_back({gs, gt});
      ++stats.markers;
    }
    out.panels.push_back(std::move(stats));
  }
  return out;
}

absl::StatusOr<PatternCorrespondence> ComputeGarmentCorrespondence(
    const mesh::TriMesh& source, const mesh::TriMesh& target,
    const PatternCorrespondenceOptions& options, const util::CancelToken& cancel) {
  ASSIGN_OR_RETURN(const Pattern source_pattern, PatternFromUvCharts(source));
  ASSIGN_OR_RETURN(const Pattern target_pattern, PatternFromUvCharts(target));
  return ComputePatternCorrespondence(source_pattern, target_pattern, options, cancel);
}

}  // namespace tryon::pattern
