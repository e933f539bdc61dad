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

mesh::Positions FaceNormals(const mesh::Positions& p, const mesh::Triangles& faces) {
  mesh::Positions n(faces.rows(), 3);
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const Eigen::RowVector3d a = p.row(faces(f, 0));
    const Eigen::RowVector3d area_normal = (p.row(faces(f, 1)) - a).cross(p.row(faces(f, 2)) - a);
    const double length = area_normal.norm();
    n.row(f) = length > 0.0 ? Eigen::RowVector3d(area_normal / length) : Eigen::RowVector3d::Zero();
  }
  return n;
}

mesh::Positions VertexNormals(const mesh::Positions& p, const mesh::Triangles& faces) {
  const Eigen::Index nv = p.rows();
  mesh::Positions normals = mesh::Positions::Zero(nv, 3);
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const int a = faces(f, 0), b = faces(f, 1), c = faces(f, 2);
    if (std::min({a, b, c}) < 0 || std::max({a, b, c}) >= nv) continue;
    const Eigen::RowVector3d area_normal = (p.row(b) - p.row(a)).cross(p.row(c) - p.row(a));
    normals.row(a) += area_normal;
    normals.row(b) += area_normal;
    normals.row(c) += area_normal;
  }
  for (Eigen::Index v = 0; v < nv; ++v) {
    const double length = normals.row(v).norm();
    if (length > 0) normals.row(v) /= length;
  }
  return normals;
}

}  // namespace tryon::geometry
