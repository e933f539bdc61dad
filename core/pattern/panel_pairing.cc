#include "core/pattern/panel_pairing.h"

#include <algorithm>
#include <map>
#include <set>
#include <unordered_map>

#include <Eigen/Dense>

#include "absl/strings/str_cat.h"
#include "core/pattern/contour.h"
#include "core/status_macros.h"

namespace tryon::pattern {
namespace {

// The panel made of `face_ids` of `panel`, vertices renumbered in increasing order.
Panel SubPanel(const Panel& panel, const std::vector<int>& face_ids, const std::string& label) {
  std::vector<int> local(panel.num_vertices(), -1);
  for (int f : face_ids) {
    for (int k = 0; k < 3; ++k) local[panel.faces(f, k)] = 0;
  }
  Panel out;
  out.label = label;
  int n = 0;
  for (int v = 0; v < panel.num_vertices(); ++v) {
    if (local[v] >= 0) local[v] = n++;
  }
  out.positions.resize(n, 2);
  out.garment_vertex.resize(n);
  out.garment_uv.resize(n);
  for (int v = 0; v < panel.num_vertices(); ++v) {
    if (local[v] < 0) continue;
    out.positions.row(local[v]) = panel.positions.row(v);
    out.garment_vertex[local[v]] = panel.garment_vertex[v];
    out.garment_uv[local[v]] = panel.garment_uv[v];
  }
  out.faces.resize(static_cast<Eigen::Index>(face_ids.size()), 3);
  for (size_t i = 0; i < face_ids.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      out.faces(static_cast<Eigen::Index>(i), k) = local[panel.faces(face_ids[i], k)];
    }
  }
  return out;
}

// The longest run of consecutive boundary vertices of `panel` accepted by `shared` (the seam).
std::vector<int> LongestSharedRun(const Panel& panel, const std::vector<bool>& shared) {
  std::vector<int> best;
  for (const auto& loop : BoundaryLoops(panel.positions, panel.faces)) {
    const size_t n = loop.size();
    size_t start = 0;  // begin scanning just after a non-shared vertex so runs do not wrap
    while (start < n && shared[loop[start]]) ++start;
    if (start == n) return loop;  // the whole loop is seam
    std::vector<int> run;
    for (size_t step = 1; step <= n; ++step) {
      const int v = loop[(start + step) % n];
      if (shared[v]) {
        run.push_back(v);
      } else {
        if (run.size() > best.size()) best = run;
        run.clear();
      }
    }
    if (run.size() > best.size()) best = run;
  }
  return best;
}

absl::Status CheckUniqueLabels(const Pattern& pattern) {
  std::set<std::string> seen;
  for (const Panel& panel : pattern.panels) {
    if (!seen.insert(panel.label).second) {
      return absl::InvalidArgumentError(absl::StrCat(
          "pattern '", pattern.name, "': two panels are labelled '", panel.label, "'"));
    }
  }
  return absl::OkStatus();
}

}  // namespace

absl::Status MergePanels(const PanelMerge& merge, Pattern* pattern) {
  auto fault = [&](const std::string& what) {
    return absl::InvalidArgumentError(absl::StrCat("pattern '", pattern->name, "': merge into '",
                                                   merge.merged_label, "': ", what));
  };
  if (merge.members.size() < 2) return fault("needs at least two member panels");
  if (merge.merged_label.empty()) return fault("the merged label is empty");
  std::vector<int> members;
  for (const std::string& label : merge.members) {
    const int index = pattern->FindPanel(label);
    if (index < 0) return fault(absl::StrCat("no panel labelled '", label, "'"));
    if (std::find(members.begin(), members.end(), index) != members.end()) {
      return fault(absl::StrCat("panel '", label, "' is named twice"));
    }
    members.push_back(index);
  }
  Panel merged = pattern->panels[members[0]];
  for (size_t m = 1; m < members.size(); ++m) {
    const Panel& member = pattern->panels[members[m]];
    std::unordered_map<int, int> merged_vertex_of_garment;
    for (int v = 0; v < merged.num_vertices(); ++v) {
      if (merged.garment_vertex[v] >= 0)
        merged_vertex_of_garment.emplace(merged.garment_vertex[v], v);
    }
    std::vector<bool> shared(member.num_vertices(), false);
    for (int v = 0; v < member.num_vertices(); ++v) {
      shared[v] = member.garment_vertex[v] >= 0 &&
                  merged_vertex_of_garment.count(member.garment_vertex[v]) > 0;
    }
    const std::vector<int> seam = LongestSharedRun(member, shared);
    if (seam.empty()) {
      return fault(absl::StrCat("panel '", member.label,
                                "' shares no seam (garment vertex) with the panels before it"));
    }
    // Rigid 2D fit (rotation + translation, no reflection) of the member's seam onto the seam
    // of the merged panel.
    const int k = static_cast<int>(seam.size());
    Eigen::MatrixX2d from(k, 2), to(k, 2);
    for (int i = 0; i < k; ++i) {
      from.row(i) = member.positions.row(seam[i]);
      to.row(i) = merged.positions.row(merged_vertex_of_garment[member.garment_vertex[seam[i]]]);
    }
    const Eigen::RowVector2d from_mean = from.colwise().mean(), to_mean = to.colwise().mean();
    Eigen::Matrix2d rotation = Eigen::Matrix2d::Identity();
    if (k >= 2) {
      const Eigen::Matrix2d cov =
          (from.rowwise() - from_mean).transpose() * (to.rowwise() - to_mean);
      const double angle = std::atan2(cov(0, 1) - cov(1, 0), cov(0, 0) + cov(1, 1));
      rotation << std::cos(angle), -std::sin(angle), std::sin(angle), std::cos(angle);
    }
    // Weld the seam, append the rest.
    std::vector<int> index_in_merged(member.num_vertices(), -1);
    for (int v : seam) {
      index_in_merged[v] = merged_vertex_of_garment[member.garment_vertex[v]];
    }
    int n = merged.num_vertices();
    for (int v = 0; v < member.num_vertices(); ++v) {
      if (index_in_merged[v] < 0) index_in_merged[v] = n++;
    }
    Points2 positions(n, 2);
    positions.topRows(merged.num_vertices()) = merged.positions;
    merged.garment_vertex.resize(n);
    merged.garment_uv.resize(n);
    for (int v = 0; v < member.num_vertices(); ++v) {
      const int w = index_in_merged[v];
      if (w < merged.num_vertices()) continue;
      positions.row(w) =
          (rotation * (member.positions.row(v) - from_mean).transpose()).transpose() + to_mean;
      merged.garment_vertex[w] = member.garment_vertex[v];
      merged.garment_uv[w] = member.garment_uv[v];
    }
    merged.positions = std::move(positions);
    mesh::Triangles faces(merged.num_faces() + member.num_faces(), 3);
    faces.topRows(merged.num_faces()) = merged.faces;
    for (int f = 0; f < member.num_faces(); ++f) {
      for (int c = 0; c < 3; ++c) {
        faces(merged.num_faces() + f, c) = index_in_merged[member.faces(f, c)];
      }
    }
    merged.faces = std::move(faces);
  }
  merged.label = merge.merged_label;
  // The merged panel takes the first member's place; the other members go.
  pattern->panels[members[0]] = std::move(merged);
  std::vector<int> drop(members.begin() + 1, members.end());
  std::sort(drop.rbegin(), drop.rend());
  for (int index : drop) pattern->panels.erase(pattern->panels.begin() + index);
  return absl::OkStatus();
}

absl::Status SplitPanel(const PanelSplit& split, Pattern* pattern) {
  auto fault = [&](const std::string& what) {
    return absl::InvalidArgumentError(
        absl::StrCat("pattern '", pattern->name, "': split of '", split.label, "': ", what));
  };
  const int index = pattern->FindPanel(split.label);
  if (index < 0) return fault("no such panel");
  if (split.positive_label.empty() || split.negative_label.empty()) {
    return fault("both piece labels must be given");
  }
  if (!(split.normal.norm() > 0)) return fault("the line's normal is zero");
  const Panel& panel = pattern->panels[index];
  if (panel.num_vertices() == 0) return fault("the panel is empty");
  const Eigen::RowVector2d lo = panel.positions.colwise().minCoeff();
  const Eigen::RowVector2d size = panel.positions.colwise().maxCoeff() - lo;
  std::vector<int> positive, negative;
  for (int f = 0; f < panel.num_faces(); ++f) {
    Eigen::RowVector2d centroid = Eigen::RowVector2d::Zero();
    for (int k = 0; k < 3; ++k) centroid += panel.positions.row(panel.faces(f, k)) / 3.0;
    const Eigen::Vector2d unit = (centroid - lo).cwiseQuotient(size.cwiseMax(1e-300)).transpose();
    ((unit - split.point).dot(split.normal) >= 0 ? positive : negative).push_back(f);
  }
  if (positive.empty() || negative.empty()) return fault("the line leaves one side empty");
  Panel a = SubPanel(panel, positive, split.positive_label);
  Panel b = SubPanel(panel, negative, split.negative_label);
  pattern->panels[index] = std::move(a);
  pattern->panels.insert(pattern->panels.begin() + index + 1, std::move(b));
  return absl::OkStatus();
}

absl::StatusOr<Pairing> PairPanels(const Pattern& source, const Pattern& target,
                                   const PairingOptions& options) {
  Pairing pairing;
  pairing.source = source;
  pairing.target = target;
  for (const PanelMerge& merge : options.source_merges) {
    RETURN_IF_ERROR(MergePanels(merge, &pairing.source));
  }
  for (const PanelMerge& merge : options.target_merges) {
    RETURN_IF_ERROR(MergePanels(merge, &pairing.target));
  }
  for (const PanelSplit& split : options.source_splits) {
    RETURN_IF_ERROR(SplitPanel(split, &pairing.source));
  }
  for (const PanelSplit& split : options.target_splits) {
    RETURN_IF_ERROR(SplitPanel(split, &pairing.target));
  }
  RETURN_IF_ERROR(CheckUniqueLabels(pairing.source));
  RETURN_IF_ERROR(CheckUniqueLabels(pairing.target));
  std::vector<bool> target_paired(pairing.target.panels.size(), false);
  for (size_t i = 0; i < pairing.source.panels.size(); ++i) {
    const int j = pairing.target.FindPanel(pairing.source.panels[i].label);
    if (j < 0) {
      pairing.unpaired_source.push_back(pairing.source.panels[i].label);
      continue;
    }
    target_paired[j] = true;
    pairing.pairs.push_back({static_cast<int>(i), j});
  }
  for (size_t j = 0; j < pairing.target.panels.size(); ++j) {
    if (!target_paired[j]) pairing.unpaired_target.push_back(pairing.target.panels[j].label);
  }
  if (pairing.pairs.empty()) {
    std::string source_labels, target_labels;
    for (const Panel& p : pairing.source.panels) absl::StrAppend(&source_labels, " ", p.label);
    for (const Panel& p : pairing.target.panels) absl::StrAppend(&target_labels, " ", p.label);
    return absl::InvalidArgumentError(absl::StrCat(
        "patterns '", source.name, "' and '", target.name,
        "' share no panel label (source:", source_labels.empty() ? " none" : source_labels,
        "; target:", target_labels.empty() ? " none" : target_labels, ")"));
  }
  return pairing;
}

}  // namespace tryon::pattern
