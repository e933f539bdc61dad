#include "core/correspondence/triangle_correspondence.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "absl/strings/str_cat.h"
#include "core/correspondence/mesh_checks.h"
#include "core/geometry/mesh_normals.h"
#include "core/geometry/point_index.h"
#include "core/util/parallel_for.h"

namespace tryon::correspondence {
namespace {

constexpr int kMaxThreads = 2;

absl::Status CheckMesh(const mesh::TriMesh& m, const char* role) {
  return CheckCorrespondenceMesh(m, role);
}

struct FaceFrames {
  geometry::PointIndex3::Points centroids;
  mesh::Positions normals;  // unit, zero for degenerate faces
  double mean_edge = 0.0;
};

FaceFrames ComputeFrames(const mesh::TriMesh& m) {
  FaceFrames out;
  out.centroids = geometry::FaceCentroids(m.positions, m.faces);
  out.normals = geometry::FaceNormals(m.positions, m.faces);
  double edges = 0.0;
  for (int f = 0; f < m.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) {
      edges += (m.positions.row(m.faces(f, (k + 1) % 3)) - m.positions.row(m.faces(f, k))).norm();
    }
  }
  out.mean_edge = edges / (3.0 * m.num_faces());
  return out;
}

// For every face of `from`, the compatible faces of `to` (nearest only, or all within reach).
std::vector<std::vector<int>> Match(const FaceFrames& from, const FaceFrames& to,
                                    const geometry::PointIndex3& to_index, double distance,
                                    double cos_limit, bool all, const std::vector<int>& from_groups,
                                    const std::vector<int>& to_groups) {
  const bool grouped = !from_groups.empty() && !to_groups.empty();
  const int n = static_cast<int>(from.centroids.rows());
  std::vector<std::vector<int>> matches(n);
  util::ParallelFor(n, kMaxThreads, [&](int f) {
    const Eigen::Vector3d c = from.centroids.row(f).transpose();
    const Eigen::Vector3d normal = from.normals.row(f).transpose();
    const int group = grouped ? from_groups[f] : -1;
    auto compatible = [&](int g) {
      if (group >= 0 && to_groups[g] >= 0 && to_groups[g] != group) return false;
      return to.normals.row(g).dot(normal) > cos_limit;
    };
    // Within reach only: the radius bounds the work even where no compatible triangle is near
    // (a folded region), which an unbounded nearest-if search would not. Nearest: ties go to
    // the lowest index, as with the full candidate list.
    if (!all) {
      const int nearest = to_index.NearestWithinIf(c, distance, compatible);
      if (nearest >= 0) matches[f].push_back(nearest);
      return;
    }
    for (int g : to_index.WithinRadius(c, distance)) {
      if (compatible(g)) matches[f].push_back(g);
    }
    std::sort(matches[f].begin(), matches[f].end());
  });
  return matches;
}

}  // namespace

absl::StatusOr<TriangleCorrespondence> BuildTriangleCorrespondence(
    const mesh::TriMesh& deformed_source, const mesh::TriMesh& target,
    const TriangleCorrespondenceOptions& options, const util::CancelToken& cancel) {
  if (absl::Status s = CheckMesh(deformed_source, "deformed source"); !s.ok()) return s;
  if (absl::Status s = CheckMesh(target, "target"); !s.ok()) return s;
  if (!(options.max_centroid_distance >= 0.0) || !std::isfinite(options.max_centroid_distance)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "triangle correspondence: max_centroid_distance = ", options.max_centroid_distance,
        " must be finite and >= 0 (0 = automatic)"));
  }
  if (!(options.max_normal_angle_degrees > 0.0 && options.max_normal_angle_degrees <= 180.0)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "triangle correspondence: max_normal_angle_degrees = ", options.max_normal_angle_degrees,
        " must be in (0, 180]"));
  }
  if ((!options.source_face_groups.empty() &&
       static_cast<int>(options.source_face_groups.size()) != deformed_source.num_faces()) ||
      (!options.target_face_groups.empty() &&
       static_cast<int>(options.target_face_groups.size()) != target.num_faces())) {
    return absl::InvalidArgumentError(
        absl::StrCat("triangle correspondence: ", options.source_face_groups.size(), " source and ",
                     options.target_face_groups.size(), " target face groups for ",
                     deformed_source.num_faces(), " and ", target.num_faces(), " faces"));
  }
  // The two meshes' frames and indices are independent: built side by side.
  FaceFrames source, target_frames;
  geometry::PointIndex3 source_index, target_index;
  util::ParallelFor(2, kMaxThreads, [&](int side) {
    if (side == 0) {
      source = ComputeFrames(deformed_source);
      source_index = geometry::PointIndex3(source.centroids);
    } else {
      target_frames = ComputeFrames(target);
      target_index = geometry::PointIndex3(target_frames.centroids);
    }
  });
  TriangleCorrespondence result;
  result.num_source_faces = deformed_source.num_faces();
  result.num_target_faces = target.num_faces();
  result.max_centroid_distance = options.max_centroid_distance > 0.0
                                     ? options.max_centroid_distance
                                     : 2.0 * std::max(source.mean_edge, target_frames.mean_edge);
  const double cos_limit = std::cos(options.max_normal_angle_degrees * M_PI / 180.0);

  if (absl::Status s = cancel.Check(); !s.ok()) return s;
  const std::vector<std::vector<int>> forward =
      Match(source, target_frames, target_index, result.max_centroid_distance, cos_limit,
            options.all_within_distance, options.source_face_groups, options.target_face_groups);
  if (absl::Status s = cancel.Check(); !s.ok()) return s;
  const std::vector<std::vector<int>> backward =
      Match(target_frames, source, source_index, result.max_centroid_distance, cos_limit,
            options.all_within_distance, options.target_face_groups, options.source_face_groups);
  if (absl::Status s = cancel.Check(); !s.ok()) return s;

  for (int s = 0; s < result.num_source_faces; ++s) {
    for (int t : forward[s]) result.pairs.push_back({s, t});
  }
  for (int t = 0; t < result.num_target_faces; ++t) {
    for (int s : backward[t]) result.pairs.push_back({s, t});
  }
  std::sort(result.pairs.begin(), result.pairs.end(),
            [](const TrianglePair& a, const TrianglePair& b) {
              return a.target_face != b.target_face ? a.target_face < b.target_face
                                                    : a.source_face < b.source_face;
            });
  result.pairs.erase(std::unique(result.pairs.begin(), result.pairs.end()), result.pairs.end());
  std::vector<char> source_used(result.num_source_faces, 0),
      target_used(result.num_target_faces, 0);
  for (const TrianglePair& p : result.pairs) {
    source_used[p.source_face] = 1;
    target_used[p.target_face] = 1;
  }
  result.unmatched_source_faces =
      static_cast<int>(std::count(source_used.begin(), source_used.end(), 0));
  result.unmatched_target_faces =
      static_cast<int>(std::count(target_used.begin(), target_used.end(), 0));
  return result;
}

}  // namespace tryon::correspondence
