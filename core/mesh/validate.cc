#include "core/mesh/validate.h"

#include <cmath>
#include <cstdint>
#include <string>

#include <Eigen/Geometry>

#include "absl/strings/str_cat.h"
#include "core/status_macros.h"

namespace tryon::mesh {
namespace {

// Every message starts with "mesh '<name>': ".
template <typename... Args>
absl::Status Invalid(const TriMesh& mesh, const Args&... args) {
  return absl::InvalidArgumentError(absl::StrCat("mesh '", mesh.name, "': ", args...));
}

// Checks that every entry of `indices` (rows x 3) lies in [0, bound).
absl::Status CheckIndices(const TriMesh& mesh, const Triangles& indices, int64_t bound,
                          const char* what_face, const char* what_index) {
  for (Eigen::Index f = 0; f < indices.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int32_t i = indices(f, k);
      if (i < 0 || i >= bound) {
        return Invalid(mesh, what_face, " ", f, " has ", what_index, " index ", i,
                       " out of range [0, ", bound, ")");
      }
    }
  }
  return absl::OkStatus();
}

absl::Status CheckFinite(const TriMesh& mesh) {
  for (Eigen::Index v = 0; v < mesh.positions.rows(); ++v) {
    for (int k = 0; k < 3; ++k) {
      if (!std::isfinite(mesh.positions(v, k))) {
        return Invalid(mesh, "vertex ", v, " has a non-finite coordinate (", mesh.positions(v, k),
                       ")");
      }
    }
  }
  for (Eigen::Index t = 0; t < mesh.uvs.rows(); ++t) {
    for (int k = 0; k < 2; ++k) {
      if (!std::isfinite(mesh.uvs(t, k))) {
        return Invalid(mesh, "uv ", t, " has a non-finite coordinate (", mesh.uvs(t, k), ")");
      }
    }
  }
  for (Eigen::Index v = 0; v < mesh.normals.rows(); ++v) {
    for (int k = 0; k < 3; ++k) {
      if (!std::isfinite(mesh.normals(v, k))) {
        return Invalid(mesh, "the normal of vertex ", v, " has a non-finite component (",
                       mesh.normals(v, k), ")");
      }
    }
  }
  for (const auto& [name, values] : mesh.vertex_attributes) {
    for (Eigen::Index v = 0; v < values.rows(); ++v) {
      for (Eigen::Index c = 0; c < values.cols(); ++c) {
        if (!std::isfinite(values(v, c))) {
          return Invalid(mesh, "vertex attribute '", name, "' has a non-finite value (",
                         values(v, c), ") at vertex ", v, ", column ", c);
        }
      }
    }
  }
  return absl::OkStatus();
}

absl::Status CheckDegenerate(const TriMesh& mesh) {
  const Eigen::RowVector3d lo = mesh.positions.colwise().minCoeff();
  const Eigen::RowVector3d hi = mesh.positions.colwise().maxCoeff();
  const double threshold = 1e-12 * (hi - lo).squaredNorm();
  int64_t count = 0;
  Eigen::Index first = -1;
  std::string first_reason;
  for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
    const int32_t a = mesh.faces(f, 0), b = mesh.faces(f, 1), c = mesh.faces(f, 2);
    std::string reason;
    if (a == b || a == c || b == c) {
      if (first < 0) reason = absl::StrCat("vertex index ", a == b || a == c ? a : b, " repeated");
    } else {
      const Eigen::RowVector3d pa = mesh.positions.row(a);
      const Eigen::RowVector3d ab = mesh.positions.row(b) - pa;
      const Eigen::RowVector3d ac = mesh.positions.row(c) - pa;
      const double area = 0.5 * ab.cross(ac).norm();
      if (area > threshold) continue;  // also rejects a NaN area
      if (first < 0) {
        reason =
            absl::StrCat("area ", area, " not above 1e-12 * bounding-box diagonal^2 = ", threshold);
      }
    }
    if (first < 0) {
      first = f;
      first_reason = std::move(reason);
    }
    ++count;
  }
  if (count == 0) return absl::OkStatus();
  return Invalid(mesh, count, count == 1 ? " degenerate face" : " degenerate faces",
                 ", the first is face ", first, " (", first_reason, ")");
}

}  // namespace

absl::Status ValidateStructure(const TriMesh& mesh) {
  const int64_t num_vertices = mesh.positions.rows();
  const int64_t num_faces = mesh.faces.rows();
  RETURN_IF_ERROR(CheckIndices(mesh, mesh.faces, num_vertices, "face", "vertex"));
  if (mesh.uv_faces.rows() > 0 || mesh.uvs.rows() > 0) {
    if (mesh.uv_faces.rows() != num_faces) {
      return Invalid(mesh, "uv_faces has ", mesh.uv_faces.rows(), " rows but there are ", num_faces,
                     " faces");
    }
    RETURN_IF_ERROR(CheckIndices(mesh, mesh.uv_faces, mesh.uvs.rows(), "uv face", "uv"));
  }
  if (mesh.normals.rows() > 0 && mesh.normals.rows() != num_vertices) {
    return Invalid(mesh, "normals has ", mesh.normals.rows(), " rows but there are ", num_vertices,
                   " vertices");
  }
  if (!mesh.face_labels.empty()) {
    if (static_cast<int64_t>(mesh.face_labels.size()) != num_faces) {
      return Invalid(mesh, "face_labels has ", mesh.face_labels.size(), " entries but there are ",
                     num_faces, " faces");
    }
    const int64_t num_labels = static_cast<int64_t>(mesh.label_names.size());
    for (size_t f = 0; f < mesh.face_labels.size(); ++f) {
      if (mesh.face_labels[f] < 0 || mesh.face_labels[f] >= num_labels) {
        return Invalid(mesh, "face ", f, " has label ", mesh.face_labels[f], " out of range [0, ",
                       num_labels, ")");
      }
    }
  }
  for (const auto& [name, values] : mesh.vertex_attributes) {
    if (values.rows() != num_vertices) {
      return Invalid(mesh, "vertex attribute '", name, "' has ", values.rows(),
                     " rows but there are ", num_vertices, " vertices");
    }
    if (values.cols() < 1) return Invalid(mesh, "vertex attribute '", name, "' has no columns");
  }
  return absl::OkStatus();
}

absl::Status ValidateMesh(const TriMesh& mesh, const MeshLimits& limits) {
  if (mesh.positions.rows() > limits.max_vertices) {
    return Invalid(mesh, "has ", mesh.positions.rows(), " vertices, over the limit of ",
                   limits.max_vertices);
  }
  if (mesh.faces.rows() > limits.max_faces) {
    return Invalid(mesh, "has ", mesh.faces.rows(), " faces, over the limit of ", limits.max_faces);
  }
  if (mesh.positions.rows() < 3) {
    return Invalid(mesh, "has ", mesh.positions.rows(), " vertices; at least 3 are needed");
  }
  if (mesh.faces.rows() < 1) return Invalid(mesh, "has no faces");
  RETURN_IF_ERROR(ValidateStructure(mesh));
  RETURN_IF_ERROR(CheckFinite(mesh));
  return CheckDegenerate(mesh);
}

absl::Status ValidateSameTopology(const TriMesh& a, const TriMesh& b) {
  if (b.num_vertices() != a.num_vertices()) {
    return Invalid(b, "has ", b.num_vertices(), " vertices but mesh '", a.name, "' has ",
                   a.num_vertices(), "; their topologies must match");
  }
  if (b.num_faces() != a.num_faces()) {
    return Invalid(b, "has ", b.num_faces(), " faces but mesh '", a.name, "' has ", a.num_faces(),
                   "; their topologies must match");
  }
  for (Eigen::Index f = 0; f < a.faces.rows(); ++f) {
    if (a.faces.row(f) != b.faces.row(f)) {
      return Invalid(b, "face ", f, " is (", b.faces(f, 0), ", ", b.faces(f, 1), ", ",
                     b.faces(f, 2), ") but in mesh '", a.name, "' it is (", a.faces(f, 0), ", ",
                     a.faces(f, 1), ", ", a.faces(f, 2), "); their topologies must match");
    }
  }
  return absl::OkStatus();
}

}  // namespace tryon::mesh
