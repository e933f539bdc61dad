#include "core/jobs/correspondence_stages.h"

#include <algorithm>
#include <cstring>
#include <functional>
#include <limits>
#include <map>
#include <string_view>
#include <tuple>
#include <unordered_set>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "core/correspondence/triangle_correspondence.h"
#include "core/geometry/mesh_normals.h"
#include "core/geometry/point_index.h"
#include "core/jobs/content_key.h"
#include "core/pattern/pattern.h"
#include "core/pattern/pattern_correspondence.h"
#include "core/status_macros.h"
#include "core/util/parallel_for.h"

namespace tryon::jobs {
namespace {

void AddMerges(ContentKeyBuilder& key, const std::vector<pattern::PanelMerge>& merges) {
  key.Number(static_cast<double>(merges.size()));
  for (const pattern::PanelMerge& m : merges) {
    for (const std::string& member : m.members) key.Text(member);
    key.Text(m.merged_label);
  }
}

void AddSplits(ContentKeyBuilder& key, const std::vector<pattern::PanelSplit>& splits) {
  key.Number(static_cast<double>(splits.size()));
  for (const pattern::PanelSplit& s : splits) {
    key.Text(s.label);
    key.Number(s.point.x());
    key.Number(s.point.y());
    key.Number(s.normal.x());
    key.Number(s.normal.y());
    key.Text(s.positive_label);
    key.Text(s.negative_label);
  }
}

// The pattern of one garment: its own UV charts, or a separately sent pattern mapped onto it.
absl::StatusOr<pattern::Pattern> GarmentPattern(const mesh::TriMesh& garment,
                                                const mesh::TriMesh* sent, double tolerance) {
  if (sent == nullptr) return pattern::PatternFromUvCharts(garment);
  ASSIGN_OR_RETURN(pattern::Pattern p, pattern::PatternFromMeshes({*sent}, sent->name));
  RETURN_IF_ERROR(pattern::MapPatternToGarment(garment, PatternUvTolerance(p, tolerance), &p));
  return p;
}

// Per face, its panel label after the merges (so a merged source sleeve compares equal to the
// target's one-piece sleeve); "" for an unlabelled face.
std::vector<std::string> MergedFaceLabels(const mesh::TriMesh& m,
                                          const std::vector<pattern::PanelMerge>& merges) {
  std::map<std::string, std::string> rename;
  for (const pattern::PanelMerge& merge : merges)
    for (const std::string& member : merge.members) rename[member] = merge.merged_label;
  std::vector<std::string> labels(m.num_faces());
  if (!m.has_face_labels()) return labels;
  for (int f = 0; f < m.num_faces(); ++f) {
    const int32_t l = m.face_labels[f];
    if (l < 0 || l >= static_cast<int32_t>(m.label_names.size())) continue;
    const std::string& name = m.label_names[l];
    auto it = rename.find(name);
    labels[f] = it == rename.end() ? name : it->second;
  }
  return labels;
}

// Ids shared by the panel labels (after merges) that both garments carry, per source vertex,
// source face and target face; -1 where a label has no counterpart (unrestricted).
struct PanelGroups {
  std::vector<int> source_vertex, source_face, target_face;
};

PanelGroups MakePanelGroups(const mesh::TriMesh& source,
                            const std::vector<std::string>& source_faces,
                            const std::vector<std::string>& target_faces) {
  std::map<std::string, int> in_source, ids;
  for (const std::string& l : source_faces) in_source[l] = 1;
  for (const std::string& l : target_faces) {
    if (!l.empty() && in_source.count(l) != 0) ids.emplace(l, static_cast<int>(ids.size()));
  }
  auto id = [&](const std::string& l) {
    auto it = ids.find(l);
    return it == ids.end() ? -1 : it->second;
  };
  PanelGroups groups;
  for (const std::string& l : source_faces) groups.source_face.push_back(id(l));
  for (const std::string& l : target_faces) groups.target_face.push_back(id(l));
  groups.source_vertex.assign(source.num_vertices(), -1);
  std::vector<char> seen(source.num_vertices(), 0);
  for (int f = 0; f < source.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int v = source.faces(f, k);
      if (!seen[v]) {
        seen[v] = 1;
        groups.source_vertex[v] = groups.source_face[f];
      }
    }
  }
  return groups;
}

// The semantic check of the ICP, independent of the panel-restricted matching the transfer
// uses: the share of target triangles whose nearest deformed-source triangle (by centroid, with
// a compatible normal, labels NOT consulted) carries the target triangle's panel label.
double SameLabelShare(const mesh::TriMesh& source, const mesh::Positions& deformed,
                      const mesh::TriMesh& target, const std::vector<std::string>& source_labels,
                      const std::vector<std::string>& target_labels, int max_threads) {
  const mesh::Positions sc = geometry::FaceCentroids(deformed, source.faces);
  const mesh::Positions sn = geometry::FaceNormals(deformed, source.faces);
  const mesh::Positions tc = geometry::FaceCentroids(target.positions, target.faces);
  const mesh::Positions tn = geometry::FaceNormals(target.positions, target.faces);
  const geometry::PointIndex3 index(sc);
  // Per target face: -1 no compatible source face, 0 another label, 1 the same label.
  std::vector<signed char> outcome(target.num_faces(), -1);
  util::ParallelFor(target.num_faces(), max_threads, [&](int t) {
    const int s =
        index.NearestIf(tc.row(t).transpose(), [&](int f) { return sn.row(f).dot(tn.row(t)) > 0; });
    if (s >= 0) outcome[t] = source_labels[s] == target_labels[t] ? 1 : 0;
  });
  int matched = 0, same = 0;
  for (signed char o : outcome) {
    matched += o >= 0 ? 1 : 0;
    same += o == 1 ? 1 : 0;
  }
  return matched == 0 ? 0.0 : static_cast<double>(same) / matched;
}

}  // namespace

double PatternUvTolerance(const pattern::Pattern& pattern, double requested) {
  if (requested > 0) return requested;
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;
  for (const pattern::Panel& panel : pattern.panels) {
    for (int v = 0; v < panel.num_vertices(); ++v) {
      lo = lo.cwiseMin(panel.positions.row(v).transpose());
      hi = hi.cwiseMax(panel.positions.row(v).transpose());
    }
  }
  return (hi - lo).allFinite() ? 0.01 * (hi - lo).norm() : 0.0;
}

correspondence::FourthVertices FourthVerticesFor(
    bool use_pattern, std::optional<correspondence::FourthVertices> requested) {
  if (requested.has_value()) return *requested;
  return use_pattern ? correspondence::FourthVertices::kFromPositions
                     : correspondence::FourthVertices::kUnknowns;
}

CorrespondenceKey MakeCorrespondenceKey(const CorrespondenceInputs& inputs,
                                        const CorrespondenceOptions& options) {
  ContentKeyBuilder key;
  key.Mesh(inputs.source_reference);
  key.Mesh(inputs.target);
  key.Number(inputs.use_pattern ? 1 : 0);
  key.Mesh(inputs.source_pattern);
  key.Mesh(inputs.target_pattern);
  key.Bytes(inputs.markers.data(), sizeof(correspondence::Marker) * inputs.markers.size());
  AddMerges(key, options.pairing.source_merges);
  AddMerges(key, options.pairing.target_merges);
  AddSplits(key, options.pairing.source_splits);
  AddSplits(key, options.pairing.target_splits);
  key.Number(options.pattern_uv_tolerance);
  const correspondence::NonRigidIcpOptions& icp = options.icp;
  key.Number(static_cast<double>(FourthVerticesFor(inputs.use_pattern, options.fourth_vertices)));
  for (double v : {icp.smoothness_weight, icp.identity_weight, icp.closest_weight_start,
                   icp.closest_weight_end, static_cast<double>(icp.closest_weight_steps),
                   static_cast<double>(icp.iterations_per_step), icp.length_scale, icp.max_distance,
                   icp.max_normal_angle_degrees}) {
    key.Number(v);
  }
  return key.key();
}

absl::StatusOr<PreparedCorrespondence> BuildCorrespondence(const CorrespondenceInputs& inputs,
                                                           const CorrespondenceOptions& options,
                                                           StageRunner& runner) {
  const mesh::TriMesh& source = *inputs.source_reference;
  const mesh::TriMesh& target = *inputs.target;
  PreparedCorrespondence prepared;
  std::vector<correspondence::Marker> markers = inputs.markers;

  if (inputs.use_pattern) {
    RETURN_IF_ERROR(runner.Run("pattern", [&](StageStats& stats) -> absl::Status {
      ASSIGN_OR_RETURN(pattern::Pattern source_pattern,
                       GarmentPattern(source, inputs.source_pattern, options.pattern_uv_tolerance));
      ASSIGN_OR_RETURN(pattern::Pattern target_pattern,
                       GarmentPattern(target, inputs.target_pattern, options.pattern_uv_tolerance));
      pattern::PatternCorrespondenceOptions pattern_options;
      pattern_options.pairing = options.pairing;
      pattern_options.max_threads = options.max_threads;
      ASSIGN_OR_RETURN(pattern::PatternCorrespondence pc,
                       pattern::ComputePatternCorrespondence(source_pattern, target_pattern,
                                                             pattern_options, runner.cancel()));
      // The user's markers win: pattern markers touching one of their vertices are dropped.
      std::unordered_set<int> user_sources, user_targets;
      for (const correspondence::Marker& m : inputs.markers) {
        user_sources.insert(m.source);
        user_targets.insert(m.target);
      }
      int dropped = 0;
      for (const correspondence::Marker& m : pc.markers) {
        if (user_sources.count(m.source) != 0 || user_targets.count(m.target) != 0) {
          ++dropped;
          continue;
        }
        markers.push_back(m);
      }
      stats.Set("panels_paired", static_cast<double>(pc.panels.size()));
      stats.Set("panels_unpaired",
                static_cast<double>(pc.unpaired_source.size() + pc.unpaired_target.size()));
      stats.Set("markers", static_cast<double>(pc.markers.size()));
      stats.Set("uv_misses", pc.uv_misses);
      stats.Set("uv_tolerance", pc.uv_tolerance);
      prepared.quality.emplace_back("pattern_markers", static_cast<double>(pc.markers.size()));
      prepared.quality.emplace_back("pattern_uv_misses", pc.uv_misses);
      prepared.quality.emplace_back("pattern_uv_tolerance", pc.uv_tolerance);
      prepared.quality.emplace_back("pattern_exact_uvs", pc.exact_uvs ? 1 : 0);
      prepared.quality.emplace_back(
          "panels_unpaired",
          static_cast<double>(pc.unpaired_source.size() + pc.unpaired_target.size()));
      for (const pattern::PanelCorrespondenceStats& panel : pc.panels) {
        prepared.quality.emplace_back(absl::StrCat("markers_", panel.source_label), panel.markers);
        prepared.quality.emplace_back(absl::StrCat("corners_matched_", panel.source_label),
                                      panel.matched_corners);
      }
      if (dropped > 0) stats.Set("markers_overridden_by_user", dropped);
      return absl::OkStatus();
    }));
  }

  // In the pattern mode closest points and triangle matches stay within corresponding panels
  // (see NonRigidIcpOptions): the panel labels are the semantics this mode is about, and a sleeve
  // must not slide onto the back it touches at the armpit.
  correspondence::NonRigidIcpOptions icp_options = options.icp;
  icp_options.fourth_vertices = FourthVerticesFor(inputs.use_pattern, options.fourth_vertices);
  correspondence::TriangleCorrespondenceOptions match_options;
  std::vector<std::string> source_labels, target_labels;  // per face, after the merges
  if (inputs.use_pattern) {
    source_labels = MergedFaceLabels(source, options.pairing.source_merges);
    target_labels = MergedFaceLabels(target, options.pairing.target_merges);
    PanelGroups groups = MakePanelGroups(source, source_labels, target_labels);
    icp_options.source_vertex_groups = std::move(groups.source_vertex);
    icp_options.target_face_groups = groups.target_face;
    match_options.source_face_groups = std::move(groups.source_face);
    match_options.target_face_groups = std::move(groups.target_face);
  }
  correspondence::NonRigidIcpResult icp;
  RETURN_IF_ERROR(runner.Run("icp", [&](StageStats& stats) -> absl::Status {
    if (markers.empty()) {
      return absl::InvalidArgumentError(
          "the correspondence has no markers: send marker pairs, or garments whose patterns share "
          "panel labels");
    }
    ASSIGN_OR_RETURN(
        icp, correspondence::NonRigidIcp(source, target, markers, icp_options, runner.cancel()));
    stats.Set("markers", static_cast<double>(markers.size()));
    stats.Set("fourth_vertex_unknowns",
              icp_options.fourth_vertices == correspondence::FourthVertices::kUnknowns ? 1 : 0);
    stats.Set("iterations", icp.iterations);
    stats.Set("factorizations", icp.factorizations);
    stats.Set("cg_iterations", icp.cg_iterations);
    for (size_t i = 0; i < icp.mean_distance.size(); ++i) {
      stats.Set(absl::StrCat("residual_", i), icp.mean_distance[i]);
    }
    stats.Set("unmatched_vertices", static_cast<double>(icp.unmatched_vertices.size()));
    return absl::OkStatus();
  }));
  prepared.quality.emplace_back("markers", static_cast<double>(markers.size()));
  prepared.quality.emplace_back("icp_residual",
                                icp.mean_distance.empty() ? 0.0 : icp.mean_distance.back());
  prepared.quality.emplace_back("icp_unmatched_vertices",
                                static_cast<double>(icp.unmatched_vertices.size()));

  correspondence::TriangleCorrespondence tc;
  RETURN_IF_ERROR(runner.Run("match_triangles", [&](StageStats& stats) -> absl::Status {
    mesh::TriMesh deformed = source;
    deformed.positions = icp.deformed;
    ASSIGN_OR_RETURN(tc, correspondence::BuildTriangleCorrespondence(
                             deformed, target, match_options, runner.cancel()));
    stats.Set("pairs", static_cast<double>(tc.pairs.size()));
    stats.Set("unmatched_source_faces", tc.unmatched_source_faces);
    stats.Set("unmatched_target_faces", tc.unmatched_target_faces);
    stats.Set("max_centroid_distance", tc.max_centroid_distance);
    return absl::OkStatus();
  }));
  prepared.quality.emplace_back("triangle_pairs", static_cast<double>(tc.pairs.size()));
  prepared.view =
      std::make_shared<const CorrespondenceView>(CorrespondenceView{icp.deformed, tc.pairs});
  for (const auto& [count, total, role, consequence] :
       {std::tuple(tc.unmatched_source_faces, source.num_faces(), "source_reference",
                   "they take no part in the transfer"),
        std::tuple(tc.unmatched_target_faces, target.num_faces(), "target",
                   "they only follow their neighbours")}) {
    const double share = static_cast<double>(count) / std::max(1, total);
    if (share > kUnmatchedWarningShare) {
      prepared.warnings.push_back(absl::StrFormat(
          "%d of the %s's %d triangles (%.1f%%) have no counterpart in the other mesh, so %s; "
          "check the markers%s (--correspondence-view shows where)",
          static_cast<int>(count), role, total, 100.0 * share, consequence,
          inputs.use_pattern ? " and the panel labels" : ""));
    }
  }
  prepared.quality.emplace_back("unmatched_target_triangles", tc.unmatched_target_faces);
  prepared.quality.emplace_back("unmatched_source_triangles", tc.unmatched_source_faces);
  if (inputs.use_pattern) {
    prepared.quality.emplace_back("same_label_share",
                                  SameLabelShare(source, icp.deformed, target, source_labels,
                                                 target_labels, options.max_threads));
  }

  RETURN_IF_ERROR(runner.Run("prepare", [&](StageStats& stats) -> absl::Status {
    ASSIGN_OR_RETURN(prepared.transfer,
                     correspondence::CorrespondenceTransfer::Prepare(
                         target, source.faces, source.num_vertices(), tc, runner.cancel()));
    stats.Set("cache_hit", 0);
    stats.Set("components", prepared.transfer->deformation_transfer().num_components());
    return absl::OkStatus();
  }));
  return prepared;
}

}  // namespace tryon::jobs
