#include "core/pattern/vertex_labels.h"

#include <fstream>
#include <map>
#include <sstream>
#include <unordered_map>
#include <utility>

#include "absl/strings/str_cat.h"
#include "core/status_macros.h"

namespace tryon::pattern {
namespace {

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

}  // namespace

absl::StatusOr<std::vector<std::string>> ParseVertexLabels(std::string_view text,
                                                           const std::string& name) {
  std::vector<std::string> labels;
  size_t pos = 0;
  int line = 0;
  while (pos < text.size()) {
    size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    ++line;
    const std::string_view label = Trim(text.substr(pos, end - pos));
    if (label.empty()) {
      return absl::InvalidArgumentError(
          absl::StrCat("vertex labels '", name, "': line ", line, " is empty"));
    }
    labels.emplace_back(label);
    pos = end + 1;
  }
  return labels;
}

absl::StatusOr<std::vector<std::string>> ReadVertexLabels(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open vertex labels '", path, "'"));
  std::stringstream buffer;
  buffer << in.rdbuf();
  return ParseVertexLabels(buffer.str(), path);
}

absl::StatusOr<FaceLabels> FaceLabelsFromVertexLabels(int num_vertices,
                                                      const mesh::Triangles& faces,
                                                      const std::vector<std::string>& labels,
                                                      const std::string& ignore) {
  if (static_cast<int>(labels.size()) != num_vertices) {
    return absl::InvalidArgumentError(absl::StrCat(
        "vertex labels: ", labels.size(), " labels for a mesh of ", num_vertices, " vertices"));
  }
  FaceLabels out;
  std::unordered_map<std::string, int> ids;
  std::vector<int> vertex_label(num_vertices, -1);  // -1: the ignored label
  for (int v = 0; v < num_vertices; ++v) {
    if (labels[v] == ignore) continue;
    auto [it, inserted] = ids.emplace(labels[v], static_cast<int>(out.label_names.size()));
    if (inserted) out.label_names.push_back(labels[v]);
    vertex_label[v] = it->second;
  }
  const int num_faces = static_cast<int>(faces.rows());
  out.face_labels.assign(num_faces, -1);
  for (int f = 0; f < num_faces; ++f) {
    int corner_label[3];
    for (int k = 0; k < 3; ++k) {
      const int v = faces(f, k);
      if (v < 0 || v >= num_vertices) {
        return absl::InvalidArgumentError(absl::StrCat("vertex labels: face ", f, " uses vertex ",
                                                       v, " outside [0, ", num_vertices, ")"));
      }
      corner_label[k] = vertex_label[v];
    }
    int best = -1, best_count = 0;
    for (int k = 0; k < 3; ++k) {
      if (corner_label[k] < 0) continue;
      int count = 0;
      for (int j = 0; j < 3; ++j) count += corner_label[j] == corner_label[k];
      if (count > best_count) best = corner_label[k], best_count = count;
    }
    out.face_labels[f] = best;
  }
  // Seam faces: inherit from labelled edge neighbours, front by front.
  std::map<std::pair<int, int>, std::vector<int>> edge_faces;
  bool any_unlabelled = false;
  for (int f = 0; f < num_faces; ++f) any_unlabelled |= out.face_labels[f] < 0;
  if (any_unlabelled) {
    for (int f = 0; f < num_faces; ++f) {
      for (int k = 0; k < 3; ++k) {
        int a = faces(f, k), b = faces(f, (k + 1) % 3);
        if (a > b) std::swap(a, b);
        edge_faces[{a, b}].push_back(f);
      }
    }
    auto for_each_neighbour = [&](int f, auto&& visit) {
      for (int k = 0; k < 3; ++k) {
        int a = faces(f, k), b = faces(f, (k + 1) % 3);
        if (a > b) std::swap(a, b);
        for (int g : edge_faces[{a, b}]) visit(g);
      }
    };
    // Each front looks only at the unlabelled neighbours of the faces the front before labelled:
    // a face with a labelled neighbour is labelled in the front it gets one, so no other face can
    // change. Same result as rescanning every face per front, which was quadratic along a long
    // seam strip (7 minutes for 16k faces; found by tests/fuzz/fuzz_labels).
    std::vector<int> labelled;  // by the last front (at first: every face already labelled)
    for (int f = 0; f < num_faces; ++f) {
      if (out.face_labels[f] >= 0) labelled.push_back(f);
    }
    std::vector<char> queued(num_faces, 0);
    while (!labelled.empty()) {
      std::vector<int> front;
      for (int f : labelled) {
        for_each_neighbour(f, [&](int g) {
          if (out.face_labels[g] < 0 && !queued[g]) queued[g] = 1, front.push_back(g);
        });
      }
      std::vector<std::pair<int, int32_t>> next;
      for (int f : front) {
        queued[f] = 0;
        std::map<int, int> counts;
        for_each_neighbour(f, [&](int g) {
          if (out.face_labels[g] >= 0) ++counts[out.face_labels[g]];
        });
        int best = -1, best_count = 0;
        for (auto [label, count] : counts) {
          if (count > best_count) best = label, best_count = count;
        }
        if (best >= 0) next.emplace_back(f, best);
      }
      labelled.clear();
      for (const auto& [f, label] : next) {
        out.face_labels[f] = label;
        labelled.push_back(f);
      }
    }
    int ignored_id = -1;
    for (int f = 0; f < num_faces; ++f) {
      if (out.face_labels[f] >= 0) continue;
      if (ignored_id < 0) {
        ignored_id = static_cast<int>(out.label_names.size());
        out.label_names.push_back(ignore);
      }
      out.face_labels[f] = ignored_id;
    }
  }
  return out;
}

absl::Status ApplyVertexLabels(const std::vector<std::string>& labels, mesh::TriMesh* mesh,
                               const std::string& ignore) {
  absl::StatusOr<FaceLabels> result =
      FaceLabelsFromVertexLabels(mesh->num_vertices(), mesh->faces, labels, ignore);
  if (!result.ok()) {
    return absl::Status(result.status().code(),
                        absl::StrCat("mesh '", mesh->name, "': ", result.status().message()));
  }
  FaceLabels face_labels = *std::move(result);
  mesh->face_labels = std::move(face_labels.face_labels);
  mesh->label_names = std::move(face_labels.label_names);
  return absl::OkStatus();
}

}  // namespace tryon::pattern
