#include "core/pattern/pattern.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <unordered_map>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/geometry/point_index.h"

namespace tryon::pattern {
namespace {

struct UnionFind {
  explicit UnionFind(int n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int Find(int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void Union(int a, int b) { parent[Find(a)] = Find(b); }
  std::vector<int> parent;
};

// Builds one panel from the faces `face_ids` of `topology` (indices into `coords`);
// `garment_vertex_of` / `garment_uv_of` give the per-coordinate garment data (or -1).
Panel MakePanel(const std::string& label, const std::vector<int>& face_ids,
                const mesh::Triangles& topology, const Points2& coords,
                const std::vector<int>& garment_vertex_of, const std::vector<int>& garment_uv_of) {
  std::vector<int> used;
  used.reserve(face_ids.size() * 3);
  for (int f : face_ids) {
    for (int k = 0; k < 3; ++k) used.push_back(topology(f, k));
  }
  std::sort(used.begin(), used.end());
  used.erase(std::unique(used.begin(), used.end()), used.end());
  std::vector<int> local(coords.rows(), -1);
  Panel panel;
  panel.label = label;
  panel.positions.resize(static_cast<Eigen::Index>(used.size()), 2);
  panel.garment_vertex.resize(used.size());
  panel.garment_uv.resize(used.size());
  for (size_t i = 0; i < used.size(); ++i) {
    local[used[i]] = static_cast<int>(i);
    panel.positions.row(static_cast<Eigen::Index>(i)) = coords.row(used[i]);
    panel.garment_vertex[i] = garment_vertex_of[used[i]];
    panel.garment_uv[i] = garment_uv_of[used[i]];
  }
  panel.faces.resize(static_cast<Eigen::Index>(face_ids.size()), 3);
  for (size_t i = 0; i < face_ids.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      panel.faces(static_cast<Eigen::Index>(i), k) = local[topology(face_ids[i], k)];
    }
  }
  return panel;
}

// Gives repeated labels "#2", "#3", ... in order of decreasing face count.
void RenameRepeatedLabels(std::vector<Panel>* panels) {
  std::stable_sort(panels->begin(), panels->end(),
                   [](const Panel& a, const Panel& b) { return a.num_faces() > b.num_faces(); });
  std::map<std::string, int> seen;
  for (Panel& p : *panels) {
    const int n = ++seen[p.label];
    if (n > 1) p.label = absl::StrCat(p.label, "#", n);
  }
}

}  // namespace

int Pattern::FindPanel(const std::string& label) const {
  for (size_t i = 0; i < panels.size(); ++i) {
    if (panels[i].label == label) return static_cast<int>(i);
  }
  return -1;
}

absl::StatusOr<Pattern> PatternFromUvCharts(const mesh::TriMesh& garment) {
  const std::string& name = garment.name;
  if (!garment.has_uvs() || garment.uv_faces.rows() != garment.faces.rows()) {
    return absl::InvalidArgumentError(
        absl::StrCat("mesh '", name, "': no per-wedge UVs, so no pattern charts"));
  }
  if (static_cast<int>(garment.face_labels.size()) != garment.num_faces()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "mesh '", name, "': needs one panel label per face (", garment.face_labels.size(), " for ",
        garment.num_faces(), " faces); see FaceLabelsFromVertexLabels"));
  }
  const int num_uvs = static_cast<int>(garment.uvs.rows());
  const int num_labels = static_cast<int>(garment.label_names.size());
  std::vector<int> vertex_of_uv(num_uvs, -1);
  UnionFind charts(num_uvs);
  for (int f = 0; f < garment.num_faces(); ++f) {
    const int label = garment.face_labels[f];
    if (label < 0 || label >= num_labels) {
      return absl::InvalidArgumentError(absl::StrCat("mesh '", name, "': face ", f, " has label ",
                                                     label, " outside [0, ", num_labels, ")"));
    }
    for (int k = 0; k < 3; ++k) {
      const int uv = garment.uv_faces(f, k), v = garment.faces(f, k);
      if (uv < 0 || uv >= num_uvs || v < 0 || v >= garment.num_vertices()) {
        return absl::InvalidArgumentError(
            absl::StrCat("mesh '", name, "': face ", f, " has an index out of range"));
      }
      if (vertex_of_uv[uv] < 0) vertex_of_uv[uv] = v;
    }
    charts.Union(garment.uv_faces(f, 0), garment.uv_faces(f, 1));
    charts.Union(garment.uv_faces(f, 0), garment.uv_faces(f, 2));
  }
  std::map<int, std::vector<int>> chart_faces;  // ordered by root: deterministic
  for (int f = 0; f < garment.num_faces(); ++f) {
    chart_faces[charts.Find(garment.uv_faces(f, 0))].push_back(f);
  }
  std::vector<int> uv_ids(num_uvs);
  std::iota(uv_ids.begin(), uv_ids.end(), 0);
  Pattern pattern;
  pattern.name = name;
  pattern.exact_uvs = true;
  for (const auto& [root, faces] : chart_faces) {
    std::vector<int> counts(num_labels, 0);
    for (int f : faces) ++counts[garment.face_labels[f]];
    const int label =
        static_cast<int>(std::max_element(counts.begin(), counts.end()) - counts.begin());
    pattern.panels.push_back(MakePanel(garment.label_names[label], faces, garment.uv_faces,
                                       garment.uvs, vertex_of_uv, uv_ids));
  }
  RenameRepeatedLabels(&pattern.panels);
  return pattern;
}

absl::StatusOr<Pattern> PatternFromMeshes(const std::vector<mesh::TriMesh>& meshes,
                                          const std::string& name) {
  Pattern pattern;
  pattern.name = name;
  for (const mesh::TriMesh& m : meshes) {
    const bool use_uvs = m.has_uvs();
    const mesh::Triangles& topology = use_uvs ? m.uv_faces : m.faces;
    Points2 coords;
    if (use_uvs) {
      coords = m.uvs;
    } else {
      coords = m.positions.leftCols<2>();
      const double extent =
          m.num_vertices() == 0
              ? 0.0
              : (m.positions.colwise().maxCoeff() - m.positions.colwise().minCoeff()).norm();
      if (m.num_vertices() > 0 && m.positions.col(2).cwiseAbs().maxCoeff() > 1e-9 * extent) {
        return absl::InvalidArgumentError(absl::StrCat(
            "pattern mesh '", m.name, "': not flat (z != 0) and without UVs to use instead"));
      }
    }
    const int n = static_cast<int>(coords.rows());
    for (int f = 0; f < topology.rows(); ++f) {
      for (int k = 0; k < 3; ++k) {
        if (topology(f, k) < 0 || topology(f, k) >= n) {
          return absl::InvalidArgumentError(
              absl::StrCat("pattern mesh '", m.name, "': face ", f, " index out of range"));
        }
      }
    }
    const bool labelled = static_cast<int>(m.face_labels.size()) == topology.rows();
    UnionFind components(n);
    std::map<std::pair<int, int>, std::vector<int>> groups;  // (label, root) -> faces
    for (int f = 0; f < topology.rows(); ++f) {
      components.Union(topology(f, 0), topology(f, 1));
      components.Union(topology(f, 0), topology(f, 2));
    }
    for (int f = 0; f < topology.rows(); ++f) {
      const int label = labelled ? m.face_labels[f] : -1;
      if (labelled && (label < 0 || label >= static_cast<int>(m.label_names.size()))) {
        return absl::InvalidArgumentError(
            absl::StrCat("pattern mesh '", m.name, "': face ", f, " label out of range"));
      }
      groups[{label, components.Find(topology(f, 0))}].push_back(f);
    }
    const std::vector<int> none(n, -1);
    for (const auto& [key, faces] : groups) {
      const std::string label = key.first < 0 ? m.name : m.label_names[key.first];
      pattern.panels.push_back(MakePanel(label, faces, topology, coords, none, none));
    }
  }
  RenameRepeatedLabels(&pattern.panels);
  return pattern;
}

absl::Status MapPatternToGarment(const mesh::TriMesh& garment, double tolerance, Pattern* pattern) {
  if (!garment.has_uvs()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "mesh '", garment.name, "': no UVs to map pattern '", pattern->name, "' onto"));
  }
  const int num_uvs = static_cast<int>(garment.uvs.rows());
  const bool labelled = static_cast<int>(garment.face_labels.size()) == garment.num_faces();
  std::vector<int> vertex_of_uv(num_uvs, -1);
  std::vector<std::vector<int>> uvs_of_label(labelled ? garment.label_names.size() : 1);
  for (int f = 0; f < garment.num_faces(); ++f) {
    const int label = labelled ? garment.face_labels[f] : 0;
    for (int k = 0; k < 3; ++k) {
      const int uv = garment.uv_faces(f, k);
      if (uv < 0 || uv >= num_uvs) {
        return absl::InvalidArgumentError(
            absl::StrCat("mesh '", garment.name, "': face ", f, " UV index out of range"));
      }
      if (vertex_of_uv[uv] < 0) vertex_of_uv[uv] = garment.faces(f, k);
      if (label >= 0 && label < static_cast<int>(uvs_of_label.size())) {
        uvs_of_label[label].push_back(uv);
      }
    }
  }
  std::vector<int> all_uvs;
  for (int uv = 0; uv < num_uvs; ++uv) {
    if (vertex_of_uv[uv] >= 0) all_uvs.push_back(uv);
  }
  pattern->exact_uvs = false;
  pattern->uv_tolerance = tolerance;
  pattern->uv_misses = 0;
  const double tolerance_sq = tolerance * tolerance;
  for (Panel& panel : pattern->panels) {
    std::vector<int> candidates;
    if (labelled) {
      const auto it =
          std::find(garment.label_names.begin(), garment.label_names.end(), panel.label);
      if (it != garment.label_names.end()) {
        candidates = uvs_of_label[it - garment.label_names.begin()];
        std::sort(candidates.begin(), candidates.end());
        candidates.erase(std::unique(candidates.begin(), candidates.end()), candidates.end());
      }
    }
    if (candidates.empty()) candidates = all_uvs;
    Points2 points(static_cast<Eigen::Index>(candidates.size()), 2);
    for (size_t i = 0; i < candidates.size(); ++i) {
      points.row(static_cast<Eigen::Index>(i)) = garment.uvs.row(candidates[i]);
    }
    const geometry::PointIndex<2> index(points);
    panel.garment_vertex.assign(panel.num_vertices(), -1);
    panel.garment_uv.assign(panel.num_vertices(), -1);
    for (int v = 0; v < panel.num_vertices(); ++v) {
      double sq = 0.0;
      const int nearest =
          candidates.empty() ? -1 : index.Nearest(Eigen::Vector2d(panel.positions.row(v)), &sq);
      if (nearest < 0 || sq > tolerance_sq) {
        ++pattern->uv_misses;
        continue;
      }
      panel.garment_uv[v] = candidates[nearest];
      panel.garment_vertex[v] = vertex_of_uv[candidates[nearest]];
    }
  }
  return absl::OkStatus();
}

}  // namespace tryon::pattern
