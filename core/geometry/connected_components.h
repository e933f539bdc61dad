#pragma once
// Connected components of a triangle mesh over shared vertices.

#include <vector>

#include "core/mesh/tri_mesh.h"

namespace tryon::geometry {

struct Components {
  int count = 0;
  std::vector<int> vertex_component;  // per vertex; isolated vertices get a component of their own
};

Components ConnectedComponents(int num_vertices, const mesh::Triangles& faces);

}  // namespace tryon::geometry
