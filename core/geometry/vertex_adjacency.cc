#include "core/geometry/vertex_adjacency.h"

#include <algorithm>
#include <cstdint>
#include <utility>

namespace tryon::geometry {
namespace {

// Compresses per-vertex neighbour lists given as (vertex, neighbour) pairs into CSR form.
void ToCompressedRows(int num_vertices, std::vector<std::pair<int, int>>& pairs,
                      std::vector<int>& offsets, std::vector<int>& neighbors) {
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  offsets.assign(num_vertices + 1, 0);
  neighbors.resize(pairs.size());
  for (size_t k = 0; k < pairs.size(); ++k) {
    ++offsets[pairs[k].first + 1];
    neighbors[k] = pairs[k].second;
  }
  for (int v = 0; v < num_vertices; ++v) offsets[v + 1] += offsets[v];
}

}  // namespace

VertexAdjacency BuildVertexAdjacency(int num_vertices, const mesh::Triangles& faces) {
  VertexAdjacency adjacency;
  const int num_faces = static_cast<int>(faces.rows());
  // Undirected edges as (min, max) keys, one entry per face side.
  std::vector<std::pair<int, int>> edges;
  edges.reserve(static_cast<size_t>(num_faces) * 3);
  for (int f = 0; f < num_faces; ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = faces(f, k);
      const int b = faces(f, (k + 1) % 3);
      if (a < 0 || b < 0 || a >= num_vertices || b >= num_vertices || a == b) continue;
      edges.emplace_back(std::min(a, b), std::max(a, b));
    }
  }
  std::sort(edges.begin(), edges.end());

  std::vector<std::pair<int, int>> pairs;
  std::vector<std::pair<int, int>> boundary_pairs;
  pairs.reserve(edges.size() * 2);
  for (size_t k = 0; k < edges.size();) {
    size_t end = k + 1;
    while (end < edges.size() && edges[end] == edges[k]) ++end;
    const auto [a, b] = edges[k];
    pairs.emplace_back(a, b);
    pairs.emplace_back(b, a);
    if (end - k == 1) {
      boundary_pairs.emplace_back(a, b);
      boundary_pairs.emplace_back(b, a);
    }
    k = end;
  }
  ToCompressedRows(num_vertices, pairs, adjacency.offsets, adjacency.neighbors);
  ToCompressedRows(num_vertices, boundary_pairs, adjacency.boundary_offsets,
                   adjacency.boundary_neighbors);
  adjacency.on_boundary.assign(num_vertices, false);
  for (int v = 0; v < num_vertices; ++v) {
    adjacency.on_boundary[v] = adjacency.boundary_offsets[v + 1] > adjacency.boundary_offsets[v];
  }
  return adjacency;
}

}  // namespace tryon::geometry
