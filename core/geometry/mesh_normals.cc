#include "core/geometry/mesh_normals.h"

#include <algorithm>

namespace tryon::geometry {

mesh::Positions FaceCentroids(const mesh::Positions& p, const mesh::Triangles& faces) {
  mesh::Positions c(faces.rows(), 3);
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    c.row(f) = (p.row(faces(f, 0)) + p.row(faces(f, 1)) + p.row(faces(f, 2))) / 3.0;
  }
  return c;
}

Eigen::Vector3d FaceAreaVector(const mesh::Positions& p, const mesh::Triangles& faces, int f) {
  const Eigen::Vector3d a = p.row(faces(f, 0)).transpose();
  return (p.row(faces(f, 1)).transpose() - a).cross(p.row(faces(f, 2)).transpose() - a);
}

mesh::Positions FaceNormals(const mesh::Positions& p, const mesh::Triangles& faces) {
  mesh::Positions n(faces.rows(), 3);
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const Eigen::Vector3d area_normal = FaceAreaVector(p, faces, static_cast<int>(f));
    const double length = area_normal.norm();
    n.row(f) = length > 0.0 ? Eigen::RowVector3d(area_normal.transpose() / length)
                            : Eigen::RowVector3d::Zero();
  }
  return n;
}

mesh::Positions VertexNormals(const mesh::Positions& p, const mesh::Triangles& faces,
                              const std::vector<uint8_t>* only) {
  const Eigen::Index nv = p.rows();
  auto wanted = [&](int v) { return only == nullptr || (*only)[v] != 0; };
  mesh::Positions normals = mesh::Positions::Zero(nv, 3);
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const int a = faces(f, 0), b = faces(f, 1), c = faces(f, 2);
    if (std::min({a, b, c}) < 0 || std::max({a, b, c}) >= nv) continue;
    if (!wanted(a) && !wanted(b) && !wanted(c)) continue;
    const Eigen::RowVector3d area_normal =
        FaceAreaVector(p, faces, static_cast<int>(f)).transpose();
    for (int v : {a, b, c}) {
      if (wanted(v)) normals.row(v) += area_normal;
    }
  }
  for (Eigen::Index v = 0; v < nv; ++v) {
    if (!wanted(static_cast<int>(v))) continue;
    const double length = normals.row(v).norm();
    if (length > 0) normals.row(v) /= length;
  }
  return normals;
}

}  // namespace tryon::geometry
