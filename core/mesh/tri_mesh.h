#pragma once
// TriMesh: the one mesh type of tryon. Plain data (libigl style: Eigen matrices in, Eigen out);
// algorithms are free functions elsewhere that take a mesh plus options.

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>  // cross products and rotations are used with meshes everywhere

namespace tryon::mesh {

using Positions = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;   // one row a vertex
using Triangles = Eigen::Matrix<int32_t, Eigen::Dynamic, 3, Eigen::RowMajor>;  // one row a face
using TexCoords = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;   // one row a UV

struct TriMesh {
  // Human-readable name used in every error message ("source_ref", "target", a file name).
  std::string name;

  Positions positions;  // V x 3
  Triangles faces;      // F x 3, indices into positions, counter-clockwise seen from outside

  // Per-wedge UVs: uv_faces(f, k) indexes uvs for corner k of face f. Both empty when absent;
  // when present uv_faces has exactly faces.rows() rows. One vertex may carry several UVs (seams).
  TexCoords uvs;
  Triangles uv_faces;

  // Per-vertex normals (V x 3) or empty. Derived data: recompute rather than trust when in doubt.
  Positions normals;

  // Per-face group label: face_labels[f] indexes label_names. Empty when the mesh has no groups.
  // OBJ `g`/`o` groups and sewing-pattern panel names (front, back, lfsleeve, ...) live here.
  std::vector<int32_t> face_labels;
  std::vector<std::string> label_names;

  // Named per-vertex attributes, each V x k (k >= 1): skin weights, segment ids, vertex labels.
  std::map<std::string, Eigen::MatrixXd> vertex_attributes;

  // Free-form string metadata that travels with the mesh ("units" = "mm", "joint_names", ...).
  std::map<std::string, std::string> metadata;

  int num_vertices() const { return static_cast<int>(positions.rows()); }
  int num_faces() const { return static_cast<int>(faces.rows()); }
  bool has_uvs() const { return uv_faces.rows() > 0; }
  bool has_normals() const { return normals.rows() > 0; }
  bool has_face_labels() const { return !face_labels.empty(); }
};

}  // namespace tryon::mesh
