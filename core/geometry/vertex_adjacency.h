#pragma once
// Vertex-to-vertex adjacency of a triangle mesh (the one-ring over face edges), in compressed
// row form, plus the boundary edges (edges used by exactly one face).

#include <cstdint>
#include <vector>

#include "core/mesh/tri_mesh.h"

namespace tryon::geometry {

struct VertexAdjacency {
  // Neighbours of vertex v are neighbors[offsets[v] .. offsets[v + 1]), sorted, no duplicates,
  // never v itself. offsets has num_vertices + 1 entries.
  std::vector<int> offsets;
  std::vector<int> neighbors;
  // Per vertex: true when the vertex lies on an edge used by exactly one face (an open border).
  // Edges used by three or more faces (non-manifold) do not count as border.
  std::vector<bool> on_boundary;
  // Per vertex, the subset of neighbours joined to it by a border edge (same layout as
  // offsets/neighbors). Empty rows for interior vertices.
  std::vector<int> boundary_offsets;
  std::vector<int> boundary_neighbors;

  int num_vertices() const { return static_cast<int>(offsets.size()) - 1; }
  int degree(int v) const { return offsets[v + 1] - offsets[v]; }
};

// Builds the adjacency from `faces`. Faces with an index outside [0, num_vertices) and repeated
// indices within a face contribute only their valid, distinct edges; validation is the caller's.
VertexAdjacency BuildVertexAdjacency(int num_vertices, const mesh::Triangles& faces);

// Grows `flags` (one per vertex) by `rings` rings of neighbours, in place, and returns the
// flagged vertices: the seeds in vertex order, then each ring in the order it was reached.
std::vector<int> GrowByRings(const VertexAdjacency& adjacency, int rings,
                             std::vector<uint8_t>& flags);

// The connected groups of the flagged vertices (joined by the edges between flagged vertices),
// ordered by their lowest vertex; each group's vertices in breadth-first order from that vertex.
std::vector<std::vector<int>> FlaggedGroups(const VertexAdjacency& adjacency,
                                            const std::vector<uint8_t>& flags);

}  // namespace tryon::geometry
