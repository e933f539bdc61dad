#include "core/pattern/correspondence_obj.h"

#include <algorithm>
#include <cerrno>
#include <fstream>

#include "absl/strings/str_cat.h"

namespace tryon::pattern {
namespace {

// Appends the panel's vertices shifted by `offset` and its faces; returns the OBJ index
// (1-based) of its first vertex.
int AppendPanel(const Panel& panel, const Eigen::RowVector2d& offset, const std::string& group,
                int* next_vertex, std::string* vertices, std::string* faces) {
  const int first = *next_vertex;
  for (int v = 0; v < panel.num_vertices(); ++v) {
    const Eigen::RowVector2d p = panel.positions.row(v) + offset;
    absl::StrAppend(vertices, "v ", p.x(), " ", p.y(), " 0\n");
  }
  *next_vertex += panel.num_vertices();
  absl::StrAppend(faces, "g ", group, "\n");
  for (int f = 0; f < panel.num_faces(); ++f) {
    absl::StrAppend(faces, "f ", first + panel.faces(f, 0), " ", first + panel.faces(f, 1), " ",
                    first + panel.faces(f, 2), "\n");
  }
  return first;
}

}  // namespace

std::string FormatPatternCorrespondenceObj(const PatternCorrespondence& correspondence,
                                           const CorrespondenceObjOptions& options) {
  std::string vertices, elements, pair_lines, corner_lines, corner_points;
  int next_vertex = 1;
  double y = 0.0;
  const int stride = std::max(1, options.pair_stride);
  const auto& pairs = correspondence.pairing.pairs;
  for (size_t i = 0; i < pairs.size() && i < correspondence.matches.size(); ++i) {
    const Panel& s = correspondence.pairing.source.panels[pairs[i].source];
    const Panel& t = correspondence.pairing.target.panels[pairs[i].target];
    const Eigen::RowVector2d smin = s.positions.colwise().minCoeff();
    const Eigen::RowVector2d smax = s.positions.colwise().maxCoeff();
    const Eigen::RowVector2d tmin = t.positions.colwise().minCoeff();
    const Eigen::RowVector2d tmax = t.positions.colwise().maxCoeff();
    // One row per pair, from the top down: source on the left, target to its right.
    const Eigen::RowVector2d source_offset(-smin.x(), y - smax.y());
    const Eigen::RowVector2d target_offset(smax.x() - smin.x() + options.gap - tmin.x(),
                                           y - tmax.y());
    const int s0 =
        AppendPanel(s, source_offset, "source_" + s.label, &next_vertex, &vertices, &elements);
    const int t0 =
        AppendPanel(t, target_offset, "target_" + t.label, &next_vertex, &vertices, &elements);
    const PanelMatch& match = correspondence.matches[i];
    for (size_t k = 0; k < match.vertex_pairs.size(); k += stride) {
      absl::StrAppend(&pair_lines, "l ", s0 + match.vertex_pairs[k].first, " ",
                      t0 + match.vertex_pairs[k].second, "\n");
    }
    for (int c : match.source_corners) absl::StrAppend(&corner_points, "p ", s0 + c, "\n");
    for (int c : match.target_corners) absl::StrAppend(&corner_points, "p ", t0 + c, "\n");
    for (const auto& [a, b] : match.corner_pairs) {
      absl::StrAppend(&corner_lines, "l ", s0 + a, " ", t0 + b, "\n");
    }
    y -= std::max(smax.y() - smin.y(), tmax.y() - tmin.y()) + options.gap;
  }
  return absl::StrCat(
      "# tryon pattern correspondence: one row per panel pair, source left, target right\n",
      vertices, elements, "g pairs\n", pair_lines, "g corner_pairs\n", corner_lines, "g corners\n",
      corner_points);
}

absl::Status WritePatternCorrespondenceObj(const PatternCorrespondence& correspondence,
                                           const std::string& path,
                                           const CorrespondenceObjOptions& options) {
  std::ofstream out(path, std::ios::binary);
  if (!out) {
    if (errno == EACCES) return absl::PermissionDeniedError(absl::StrCat("cannot write ", path));
    return absl::NotFoundError(absl::StrCat("cannot open ", path, " for writing"));
  }
  out << FormatPatternCorrespondenceObj(correspondence, options);
  if (!out) return absl::InternalError(absl::StrCat("write to ", path, " failed"));
  return absl::OkStatus();
}

}  // namespace tryon::pattern
