#pragma once
// Small closed and open test meshes for the correspondence tests.

#include <cmath>
#include <map>

#include "core/correspondence/marker.h"
#include "core/geometry/primitives.h"
#include "core/mesh/tri_mesh.h"

namespace tryon::correspondence::testing {

// The cube [-1, 1]^3 with every face split into n x n squares (two triangles each), vertices
// welded, counter-clockwise seen from outside. 6 n^2 + 2 vertices, 12 n^2 triangles.
inline mesh::TriMesh MakeCube(int n, const char* name = "cube") {
  mesh::TriMesh m;
  m.name = name;
  std::map<int, int> index_of;
  std::vector<Eigen::RowVector3d> points;
  auto vertex = [&](const int g[3]) {
    const int key = (g[0] * (n + 1) + g[1]) * (n + 1) + g[2];
    auto [it, inserted] = index_of.emplace(key, static_cast<int>(points.size()));
    if (inserted) {
      points.emplace_back(-1.0 + 2.0 * g[0] / n, -1.0 + 2.0 * g[1] / n, -1.0 + 2.0 * g[2] / n);
    }
    return it->second;
  };
  std::vector<Eigen::RowVector3i> tris;
  for (int a = 0; a < 3; ++a) {
    const int b = (a + 1) % 3, c = (a + 2) % 3;  // e_b x e_c = e_a
    for (int side = 0; side < 2; ++side) {
      for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
          int q[4];
          const int corners[4][2] = {{i, j}, {i + 1, j}, {i + 1, j + 1}, {i, j + 1}};
          for (int k = 0; k < 4; ++k) {
            int g[3];
            g[a] = side == 0 ? 0 : n;
            g[b] = corners[k][0];
            g[c] = corners[k][1];
            q[k] = vertex(g);
          }
          // Alternate the diagonal so the triangulation is not uniform.
          const bool flip = (i + j) % 2 == 1;
          Eigen::RowVector3i t1 =
              flip ? Eigen::RowVector3i(q[0], q[1], q[3]) : Eigen::RowVector3i(q[0], q[1], q[2]);
          Eigen::RowVector3i t2 =
              flip ? Eigen::RowVector3i(q[1], q[2], q[3]) : Eigen::RowVector3i(q[0], q[2], q[3]);
          if (side == 0) {  // outward is -e_a: reverse
            std::swap(t1[1], t1[2]);
            std::swap(t2[1], t2[2]);
          }
          tris.push_back(t1);
          tris.push_back(t2);
        }
      }
    }
  }
  m.positions.resize(points.size(), 3);
  for (size_t v = 0; v < points.size(); ++v) m.positions.row(v) = points[v];
  m.faces.resize(tris.size(), 3);
  for (size_t f = 0; f < tris.size(); ++f) m.faces.row(f) = tris[f];
  return m;
}

// Index of the vertex nearest to p.
inline int NearestVertex(const mesh::TriMesh& m, const Eigen::RowVector3d& p) {
  int best = -1;
  double best_sq = HUGE_VAL;
  for (int v = 0; v < m.num_vertices(); ++v) {
    const double sq = (m.positions.row(v) - p).squaredNorm();
    if (sq < best_sq) {
      best_sq = sq;
      best = v;
    }
  }
  return best;
}

// Bends the +Y axis round a circle of radius r in the XY plane (x towards the centre).
inline mesh::Positions Bend(const mesh::Positions& p, double r) {
  mesh::Positions out(p.rows(), 3);
  for (Eigen::Index v = 0; v < p.rows(); ++v) {
    const double theta = p(v, 1) / r;
    out.row(v) << r - (r - p(v, 0)) * std::cos(theta), (r - p(v, 0)) * std::sin(theta), p(v, 2);
  }
  return out;
}

// A thin tube (radius 1, 16 x 24) and a thicker one of another resolution (radius 1.4, 24 x 30),
// both of length 10 bent round a circle of radius 8: two meshes of one shape family and other
// topologies. `end_rings` pairs four vertices of each end ring (quarter turns apart).
struct BentTubes {
  mesh::TriMesh thin, thick;
  std::vector<Marker> end_rings;
};
inline BentTubes MakeBentTubes() {
  BentTubes out;
  out.thin = geometry::MakeTube(16, 24, 1.0, 10.0);
  out.thin.name = "thin tube";
  out.thin.positions = Bend(out.thin.positions, 8.0);
  out.thick = geometry::MakeTube(24, 30, 1.4, 10.0);
  out.thick.name = "thick tube";
  out.thick.positions = Bend(out.thick.positions, 8.0);
  for (int quarter = 0; quarter < 4; ++quarter) {
    out.end_rings.push_back({quarter * 4, quarter * 6});                      // ring y = 0
    out.end_rings.push_back({24 * 16 + quarter * 4, 30 * 24 + quarter * 6});  // ring y = 10
  }
  return out;
}

}  // namespace tryon::correspondence::testing
