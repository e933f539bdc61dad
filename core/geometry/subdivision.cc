#include "core/geometry/subdivision.h"

#include <algorithm>
#include <cstdint>
#include <unordered_map>
#include <vector>

namespace tryon::geometry {
namespace {

// Assigns one new row per undirected edge (a, b), appended after `base` existing rows.
class EdgeMidpoints {
 public:
  explicit EdgeMidpoints(int base) : next_(base) {}
  int Get(int a, int b) {
    const uint64_t key =
        (static_cast<uint64_t>(std::min(a, b)) << 32) | static_cast<uint32_t>(std::max(a, b));
    auto [it, inserted] = index_.try_emplace(key, next_);
    if (inserted) {
      ends_.push_back({a, b});
      ++next_;
    }
    return it->second;
  }
  int size() const { return next_; }
  // The two ends of each new row, in row order.
  const std::vector<std::array<int, 2>>& ends() const { return ends_; }

 private:
  int next_;
  std::unordered_map<uint64_t, int> index_;
  std::vector<std::array<int, 2>> ends_;
};

template <typename Matrix>
Matrix WithMidpoints(const Matrix& rows, const EdgeMidpoints& mids) {
  Matrix out(mids.size(), rows.cols());
  out.topRows(rows.rows()) = rows;
  for (size_t i = 0; i < mids.ends().size(); ++i) {
    const auto& [a, b] = mids.ends()[i];
    out.row(rows.rows() + static_cast<Eigen::Index>(i)) = 0.5 * (rows.row(a) + rows.row(b));
  }
  return out;
}

}  // namespace

mesh::TriMesh SubdivideMidpoint(const mesh::TriMesh& m) {
  mesh::TriMesh out;
  out.name = m.name;
  out.label_names = m.label_names;
  out.metadata = m.metadata;
  const int nf = m.num_faces();
  EdgeMidpoints vertex_mids(m.num_vertices());
  EdgeMidpoints uv_mids(static_cast<int>(m.uvs.rows()));
  out.faces.resize(4 * nf, 3);
  if (m.has_uvs()) out.uv_faces.resize(4 * nf, 3);
  auto split = [](const auto& corner, const auto& mid, mesh::Triangles& faces, int f) {
    // corners a b c, midpoints ab bc ca: three corner triangles and the middle one, all with
    // the parent's orientation.
    faces.row(4 * f + 0) << corner[0], mid[0], mid[2];
    faces.row(4 * f + 1) << mid[0], corner[1], mid[1];
    faces.row(4 * f + 2) << mid[2], mid[1], corner[2];
    faces.row(4 * f + 3) << mid[0], mid[1], mid[2];
  };
  for (int f = 0; f < nf; ++f) {
    const int c[3] = {m.faces(f, 0), m.faces(f, 1), m.faces(f, 2)};
    const int mid[3] = {vertex_mids.Get(c[0], c[1]), vertex_mids.Get(c[1], c[2]),
                        vertex_mids.Get(c[2], c[0])};
    split(c, mid, out.faces, f);
    if (m.has_uvs()) {
      const int u[3] = {m.uv_faces(f, 0), m.uv_faces(f, 1), m.uv_faces(f, 2)};
      const int umid[3] = {uv_mids.Get(u[0], u[1]), uv_mids.Get(u[1], u[2]),
                           uv_mids.Get(u[2], u[0])};
      split(u, umid, out.uv_faces, f);
    }
  }
  out.positions = WithMidpoints(m.positions, vertex_mids);
  if (m.has_uvs()) out.uvs = WithMidpoints(m.uvs, uv_mids);
  if (m.has_normals()) {
    out.normals = WithMidpoints(m.normals, vertex_mids);
    out.normals.rowwise().normalize();
  }
  for (const auto& [name, values] : m.vertex_attributes) {
    out.vertex_attributes[name] = WithMidpoints(values, vertex_mids);
  }
  if (m.has_face_labels()) {
    out.face_labels.resize(4 * static_cast<size_t>(nf));
    for (int f = 0; f < nf; ++f)
      for (int k = 0; k < 4; ++k) out.face_labels[4 * f + k] = m.face_labels[f];
  }
  return out;
}

}  // namespace tryon::geometry
