#include "core/geometry/local_rotations.h"

#include <Eigen/SVD>

#include "core/geometry/mesh_normals.h"
#include "core/geometry/vertex_adjacency.h"
#include "core/util/parallel_for.h"

namespace tryon::geometry {
namespace {

Eigen::Vector3d Row(const mesh::Positions& x, int v) { return x.row(v).transpose(); }

}  // namespace

Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& m) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d u = svd.matrixU();
  if ((u * svd.matrixV().transpose()).determinant() < 0) u.col(2) = -u.col(2);
  return u * svd.matrixV().transpose();
}

std::vector<Eigen::Matrix3d> LocalRotations(const mesh::Triangles& faces,
                                            const mesh::Positions& from,
                                            const mesh::Positions& to) {
  return LocalRotations(BuildVertexAdjacency(static_cast<int>(from.rows()), faces), faces, from,
                        to);
}

std::vector<Eigen::Matrix3d> LocalRotations(const VertexAdjacency& adjacency,
                                            const mesh::Triangles& faces,
                                            const mesh::Positions& from, const mesh::Positions& to,
                                            const std::vector<uint8_t>* only) {
  const int n = static_cast<int>(from.rows());
  const mesh::Positions normals_from = VertexNormals(from, faces, only);
  const mesh::Positions normals_to = VertexNormals(to, faces, only);
  std::vector<Eigen::Matrix3d> rotation(n, Eigen::Matrix3d::Identity());
  util::ParallelFor(n, 2, [&](int v) {
    const int degree = adjacency.degree(v);
    if (degree == 0 || (only != nullptr && !(*only)[v])) return;
    Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
    double length = 0;
    for (int i = adjacency.offsets[v]; i < adjacency.offsets[v + 1]; ++i) {
      const int w = adjacency.neighbors[i];
      const Eigen::Vector3d e_from = Row(from, w) - Row(from, v);
      covariance += (Row(to, w) - Row(to, v)) * e_from.transpose();
      length += e_from.norm();
    }
    const double weight = length / degree;
    covariance += weight * weight * Row(normals_to, v) * Row(normals_from, v).transpose();
    rotation[v] = NearestRotation(covariance);
  });
  return rotation;
}

}  // namespace tryon::geometry
