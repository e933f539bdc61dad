#include "core/fitting/garment_binding.h"

#include <algorithm>
#include <chrono>
#include <deque>
#include <memory>

#include "absl/strings/str_cat.h"
#include "core/geometry/local_rotations.h"
#include "core/geometry/mesh_normals.h"
#include "core/geometry/triangle_index.h"
#include "core/geometry/vertex_adjacency.h"
#include "core/status_macros.h"
#include "core/util/parallel_for.h"

namespace tryon::fitting {

namespace {

absl::Status Invalid(const mesh::TriMesh& m, const std::string& why) {
  return absl::InvalidArgumentError(absl::StrCat("mesh '", m.name, "': ", why));
}

absl::Status CheckMesh(const mesh::TriMesh& m) {
  if (m.num_vertices() == 0 || m.num_faces() == 0) return Invalid(m, "is empty");
  if (!m.positions.allFinite()) return Invalid(m, "has non-finite positions");
  if (m.faces.minCoeff() < 0 || m.faces.maxCoeff() >= m.num_vertices()) {
    return Invalid(m, "has a face index out of range");
  }
  return absl::OkStatus();
}

Eigen::Vector3d Row(const mesh::Positions& x, int v) { return x.row(v).transpose(); }

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

}  // namespace

absl::StatusOr<GarmentBinding> BindGarment(const mesh::TriMesh& garment, const mesh::TriMesh& body,
                                           const BodySegmentation& segmentation,
                                           const BindingOptions& options,
                                           const util::CancelToken& cancel,
                                           const geometry::TriangleIndex* index) {
  RETURN_IF_ERROR(CheckMesh(garment));
  RETURN_IF_ERROR(CheckMesh(body));
  if (static_cast<int>(segmentation.vertex_part.size()) != body.num_vertices()) {
    return Invalid(body, "segmentation has another vertex count");
  }
  const int n = garment.num_vertices();
  std::unique_ptr<geometry::TriangleIndex> own_index;
  const geometry::TriangleIndex& surface =
      geometry::IndexOrBuild(index, body.positions, body.faces, own_index);
  mesh::Positions normals = geometry::VertexNormals(garment.positions, garment.faces);
  std::vector<geometry::TriangleIndex::Hit> hits(n);
  util::ParallelFor(n, 2, [&](int v) { hits[v] = surface.Closest(Row(garment.positions, v)); });
  RETURN_IF_ERROR(cancel.Check());
  if (options.orient_garment_normals) {
    int agree = 0, disagree = 0;
    for (int v = 0; v < n; ++v) {
      const double d = normals.row(v).dot(surface.face_normal(hits[v].face).transpose());
      (d > 0 ? agree : disagree)++;
    }
    if (disagree > agree) normals = -normals;
  }
  // Part of a face: the majority of its corners (the first corner on a three-way tie).
  auto face_part = [&](int f) {
    const uint8_t a = segmentation.vertex_part[body.faces(f, 0)];
    const uint8_t b = segmentation.vertex_part[body.faces(f, 1)];
    const uint8_t c = segmentation.vertex_part[body.faces(f, 2)];
    return (b == c && a != b) ? b : a;
  };
  GarmentBinding out;
  out.face.assign(n, -1);
  out.barycentric.assign(n, Eigen::Vector3d::Zero());
  out.offset.assign(n, Eigen::Vector3d::Zero());
  out.segment.assign(n, static_cast<uint8_t>(BodyPart::kTorso));
  out.valid.assign(n, 0);
  std::vector<char> labelled(n, 0);
  std::deque<int> queue;
  for (int v = 0; v < n; ++v) {
    if (normals.row(v).dot(surface.face_normal(hits[v].face).transpose()) > 0) {
      labelled[v] = 1;
      out.valid[v] = 1;
      out.segment[v] = face_part(hits[v].face);
      queue.push_back(v);
    } else {
      ++out.normal_check_failures;
    }
  }
  // Flood the segment labels into the vertices that failed the normal check.
  const geometry::VertexAdjacency adjacency = geometry::BuildVertexAdjacency(n, garment.faces);
  while (!queue.empty()) {
    const int v = queue.front();
    queue.pop_front();
    for (int i = adjacency.offsets[v]; i < adjacency.offsets[v + 1]; ++i) {
      const int w = adjacency.neighbors[i];
      if (labelled[w]) continue;
      labelled[w] = 1;
      out.segment[w] = out.segment[v];
      queue.push_back(w);
    }
  }
  util::ParallelFor(n, 2, [&](int v) {
    if (out.valid[v]) return;
    const Eigen::Vector3d nv = normals.row(v).transpose();
    const uint8_t part = out.segment[v];
    geometry::TriangleIndex::Hit hit = surface.ClosestIf(Row(garment.positions, v), [&](int f) {
      return face_part(f) == part && nv.dot(surface.face_normal(f)) > 0;
    });
    if (hit.face >= 0) hits[v] = hit;  // else keep the plain closest face
  });
  RETURN_IF_ERROR(cancel.Check());
  for (int v = 0; v < n; ++v) {
    const geometry::TriangleIndex::Hit& hit = hits[v];
    const int f = hit.face;
    out.face[v] = f;
    out.barycentric[v] = hit.barycentric;
    out.offset[v] = Row(garment.positions, v) - hit.point;
    int corner = 0;
    hit.barycentric.maxCoeff(&corner);
    if (out.valid[v]) out.segment[v] = segmentation.vertex_part[body.faces(f, corner)];
    const bool border =
        segmentation.vertex_part[body.faces(f, 0)] != segmentation.vertex_part[body.faces(f, 1)] ||
        segmentation.vertex_part[body.faces(f, 0)] != segmentation.vertex_part[body.faces(f, 2)];
    if (border) {
      ++out.border_vertices;
      out.valid[v] = 0;
    }
  }
  return out;
}

absl::StatusOr<mesh::Positions> ApplyBinding(const GarmentBinding& binding,
                                             const mesh::TriMesh& body,
                                             const mesh::Positions& body_positions) {
  const mesh::Triangles& body_faces = body.faces;
  const int n = static_cast<int>(binding.face.size());
  if (binding.barycentric.size() != binding.face.size() ||
      binding.offset.size() != binding.face.size()) {
    return absl::InvalidArgumentError("garment binding: inconsistent sizes");
  }
  if (body.positions.rows() != body_positions.rows() || body_faces.size() == 0 ||
      body_faces.minCoeff() < 0 || body_faces.maxCoeff() >= body_positions.rows()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "garment binding: the body has ", body_positions.rows(), " vertices (bound to ",
        body.positions.rows(), ") or a face index out of range"));
  }
  const std::vector<Eigen::Matrix3d> rotation =
      geometry::LocalRotations(body_faces, body.positions, body_positions);
  mesh::Positions out(n, 3);
  for (int v = 0; v < n; ++v) {
    const int f = binding.face[v];
    if (f < 0 || f >= body_faces.rows()) {
      return absl::InvalidArgumentError(absl::StrCat(
          "garment binding: vertex ", v, " bound to face ", f, " of ", body_faces.rows()));
    }
    const Eigen::Vector3d& w = binding.barycentric[v];
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    Eigen::Matrix3d blend = Eigen::Matrix3d::Zero();
    for (int k = 0; k < 3; ++k) {
      const int b = body_faces(f, k);
      p += w[k] * Row(body_positions, b);
      blend += w[k] * rotation[b];
    }
    out.row(v) = (p + geometry::NearestRotation(blend) * binding.offset[v]).transpose();
  }
  return out;
}

absl::StatusOr<TransferredGarment> TransferGarment(const mesh::TriMesh& garment,
                                                   const mesh::TriMesh& reference,
                                                   const BodySegmentation& reference_segmentation,
                                                   const mesh::TriMesh& target,
                                                   const BodySegmentation& target_segmentation,
                                                   const TransferOptions& options,
                                                   const util::CancelToken& cancel) {
  for (const mesh::TriMesh* body : {&reference, &target}) {
    ASSIGN_OR_RETURN(const BodyUnits units, DetectBodyUnits(*body));
    if (units != BodyUnits::kMillimetres) {
      return Invalid(*body, "is in metres; garment fitting takes millimetres (scale by 1000)");
    }
  }
  TransferredGarment out;
  auto start = std::chrono::steady_clock::now();
  ASSIGN_OR_RETURN(const GarmentBinding binding,
                   BindGarment(garment, reference, reference_segmentation, options.binding, cancel,
                               options.reference_surface));
  out.stats.seconds_binding = Seconds(start);
  start = std::chrono::steady_clock::now();
  ASSIGN_OR_RETURN(const BodyMatch match,
                   MatchBodies(reference, reference_segmentation, target, target_segmentation,
                               options.matching, cancel, options.target_parts));
  out.stats.seconds_matching = Seconds(start);
  start = std::chrono::steady_clock::now();
  ASSIGN_OR_RETURN(out.positions, ApplyBinding(binding, reference, match.image));
  const int n = garment.num_vertices();
  out.valid = binding.valid;
  out.segment = binding.segment;
  double offset_sum = 0;
  for (int v = 0; v < n; ++v) {
    const int f = binding.face[v];
    for (int k = 0; k < 3; ++k) {
      if (!match.trusted[reference.faces(f, k)]) out.valid[v] = 0;
    }
    const double offset = binding.offset[v].norm();
    offset_sum += offset;
    out.stats.max_offset = std::max(out.stats.max_offset, offset);
    out.stats.num_valid += out.valid[v];
  }
  out.stats.seconds_transfer = Seconds(start);
  out.stats.num_vertices = n;
  out.stats.mean_offset = offset_sum / n;
  out.stats.normal_check_failures = binding.normal_check_failures;
  out.stats.border_vertices = binding.border_vertices;
  out.stats.shared_topology = match.shared_topology;
  return out;
}

}  // namespace tryon::fitting
