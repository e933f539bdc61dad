#include "core/geometry/primitives.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <numbers>
#include <utility>

namespace tryon::geometry {

mesh::TriMesh MakeGrid(int nx, int ny, double width, double height) {
  nx = std::max(nx, 1);
  ny = std::max(ny, 1);
  mesh::TriMesh grid;
  grid.name = "grid";
  const int num_vertices = (nx + 1) * (ny + 1);
  grid.positions.resize(num_vertices, 3);
  grid.uvs.resize(num_vertices, 2);
  for (int j = 0; j <= ny; ++j) {
    for (int i = 0; i <= nx; ++i) {
      const int v = j * (nx + 1) + i;
      const double u = static_cast<double>(i) / nx;
      const double w = static_cast<double>(j) / ny;
      grid.positions.row(v) << u * width, w * height, 0.0;
      grid.uvs.row(v) << u, w;
    }
  }
  grid.faces.resize(2 * nx * ny, 3);
  int f = 0;
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const int a = j * (nx + 1) + i;
      const int b = a + 1;
      const int c = a + nx + 2;
      const int d = a + nx + 1;
      grid.faces.row(f++) << a, b, c;
      grid.faces.row(f++) << a, c, d;
    }
  }
  grid.uv_faces = grid.faces;
  return grid;
}

mesh::TriMesh MakeTube(int around, int along, double radius, double length) {
  around = std::max(around, 3);
  along = std::max(along, 1);
  mesh::TriMesh tube;
  tube.name = "tube";
  tube.positions.resize(around * (along + 1), 3);
  tube.uvs.resize((around + 1) * (along + 1), 2);
  for (int i = 0; i <= along; ++i) {
    const double y = length * i / along;
    for (int k = 0; k <= around; ++k) {
      const double t = 2.0 * std::numbers::pi * k / around;
      if (k < around)
        tube.positions.row(i * around + k) << radius * std::sin(t), y, radius * std::cos(t);
      tube.uvs.row(i * (around + 1) + k) << static_cast<double>(k) / around,
          static_cast<double>(i) / along;
    }
  }
  const int num_faces = 2 * around * along;
  tube.faces.resize(num_faces, 3);
  tube.uv_faces.resize(num_faces, 3);
  tube.face_labels.resize(num_faces);
  tube.label_names = {"front", "back"};
  int f = 0;
  for (int i = 0; i < along; ++i) {
    for (int k = 0; k < around; ++k) {
      const int k1 = (k + 1) % around;
      const int a = i * around + k, b = i * around + k1;
      const int c = (i + 1) * around + k1, d = (i + 1) * around + k;
      const int ua = i * (around + 1) + k, ub = ua + 1;
      const int uc = ub + around + 1, ud = ua + around + 1;
      // The centre angle of this column of faces decides front/back.
      const double t_mid = 2.0 * std::numbers::pi * (k + 0.5) / around;
      const int32_t label = std::cos(t_mid) > 0.0 ? 0 : 1;
      tube.faces.row(f) << a, b, c;
      tube.uv_faces.row(f) << ua, ub, uc;
      tube.face_labels[f++] = label;
      tube.faces.row(f) << a, c, d;
      tube.uv_faces.row(f) << ua, uc, ud;
      tube.face_labels[f++] = label;
    }
  }
  return tube;
}

mesh::TriMesh MakeSubdividedIcosphere(int subdivisions, double radius) {
  subdivisions = std::max(subdivisions, 0);
  const double phi = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> vertices = {{-1, phi, 0}, {1, phi, 0}, {-1, -phi, 0}, {1, -phi, 0},
                                           {0, -1, phi}, {0, 1, phi}, {0, -1, -phi}, {0, 1, -phi},
                                           {phi, 0, -1}, {phi, 0, 1}, {-phi, 0, -1}, {-phi, 0, 1}};
  for (auto& v : vertices) v.normalize();
  std::vector<Eigen::Vector3i> faces = {
      {0, 11, 5},  {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
      {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
      {3, 8, 9},   {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
  for (int s = 0; s < subdivisions; ++s) {
    std::map<std::pair<int, int>, int> midpoints;
    auto midpoint = [&](int a, int b) {
      const std::pair<int, int> key(std::min(a, b), std::max(a, b));
      const auto it = midpoints.find(key);
      if (it != midpoints.end()) return it->second;
      vertices.push_back((vertices[a] + vertices[b]).normalized());
      const int index = static_cast<int>(vertices.size()) - 1;
      midpoints.emplace(key, index);
      return index;
    };
    std::vector<Eigen::Vector3i> finer;
    finer.reserve(faces.size() * 4);
    for (const auto& t : faces) {
      const int ab = midpoint(t[0], t[1]);
      const int bc = midpoint(t[1], t[2]);
      const int ca = midpoint(t[2], t[0]);
      finer.emplace_back(t[0], ab, ca);
      finer.emplace_back(t[1], bc, ab);
      finer.emplace_back(t[2], ca, bc);
      finer.emplace_back(ab, bc, ca);
    }
    faces = std::move(finer);
  }
  mesh::TriMesh sphere;
  sphere.name = "icosphere";
  sphere.positions.resize(static_cast<Eigen::Index>(vertices.size()), 3);
  for (size_t v = 0; v < vertices.size(); ++v) {
    sphere.positions.row(static_cast<Eigen::Index>(v)) = radius * vertices[v].transpose();
  }
  sphere.faces.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f) {
    sphere.faces.row(static_cast<Eigen::Index>(f)) = faces[f].transpose();
  }
  return sphere;
}

mesh::TriMesh MakeTorus(int major_segments, int minor_segments, double major_radius,
                        double minor_radius) {
  major_segments = std::max(major_segments, 3);
  minor_segments = std::max(minor_segments, 3);
  mesh::TriMesh torus;
  torus.name = "torus";
  torus.positions.resize(major_segments * minor_segments, 3);
  for (int i = 0; i < major_segments; ++i) {
    const double s = 2.0 * std::numbers::pi * i / major_segments;
    for (int k = 0; k < minor_segments; ++k) {
      const double t = 2.0 * std::numbers::pi * k / minor_segments;
      const double r = major_radius + minor_radius * std::cos(t);
      torus.positions.row(i * minor_segments + k) << r * std::cos(s), minor_radius * std::sin(t),
          -r * std::sin(s);
    }
  }
  torus.faces.resize(2 * major_segments * minor_segments, 3);
  int f = 0;
  for (int i = 0; i < major_segments; ++i) {
    const int i1 = (i + 1) % major_segments;
    for (int k = 0; k < minor_segments; ++k) {
      const int k1 = (k + 1) % minor_segments;
      const int a = i * minor_segments + k, b = i1 * minor_segments + k;
      const int c = i1 * minor_segments + k1, d = i * minor_segments + k1;
      torus.faces.row(f++) << a, b, c;
      torus.faces.row(f++) << a, c, d;
    }
  }
  return torus;
}

mesh::TriMesh MakeMeshWithTriangles(int approx_triangles) {
  // 2 * major * minor triangles with major = 2 * minor: minor = sqrt(T / 4).
  const int minor = std::max(3, static_cast<int>(std::lround(std::sqrt(approx_triangles / 4.0))));
  const int major = std::max(
      3, static_cast<int>(std::lround(approx_triangles / (2.0 * static_cast<double>(minor)))));
  mesh::TriMesh torus = MakeTorus(major, minor, 300.0, 100.0);
  torus.name = "torus_" + std::to_string(torus.num_faces());
  return torus;
}

}  // namespace tryon::geometry
