#include "core/geometry/connected_components.h"

#include <numeric>

namespace tryon::geometry {
namespace {

int FindRoot(std::vector<int>& parent, int v) {
  while (parent[v] != v) {
    parent[v] = parent[parent[v]];  // path halving
    v = parent[v];
  }
  return v;
}

}  // namespace

// Union-find over the face corners. Component ids are numbered in order of each component's
// lowest vertex index, so the numbering is deterministic and independent of the face order.
// Faces with an index outside [0, num_vertices) are ignored (validation is the caller's).
Components ConnectedComponents(int num_vertices, const mesh::Triangles& faces) {
  Components result;
  if (num_vertices <= 0) return result;
  std::vector<int> parent(num_vertices);
  std::iota(parent.begin(), parent.end(), 0);
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const int a = faces(f, 0), b = faces(f, 1), c = faces(f, 2);
    if (a < 0 || b < 0 || c < 0 || a >= num_vertices || b >= num_vertices || c >= num_vertices) {
      continue;
    }
    for (int other : {b, c}) {
      const int ra = FindRoot(parent, a);
      const int rb = FindRoot(parent, other);
      if (ra == rb) continue;
      // Keep the smaller index as root: the root of a component is then its lowest vertex.
      if (ra < rb) {
        parent[rb] = ra;
      } else {
        parent[ra] = rb;
      }
    }
  }
  result.vertex_component.assign(num_vertices, -1);
  for (int v = 0; v < num_vertices; ++v) {
    const int root = FindRoot(parent, v);
    if (root == v) {
      result.vertex_component[v] = result.count++;
    } else {
      // root < v, so its id is already assigned.
      result.vertex_component[v] = result.vertex_component[root];
    }
  }
  return result;
}

}  // namespace tryon::geometry
