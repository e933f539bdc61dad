#include "core/geometry/vertex_adjacency.h"

#include <algorithm>

namespace tryon::geometry {

VertexAdjacency BuildVertexAdjacency(int num_vertices, const mesh::Triangles& faces) {
  // Every valid face side (a, b) as an entry b in a's row and a in b's, then each row sorted: a
  // neighbour's run length is the number of face sides on that edge (1: an open border). Rows are
  // a dozen entries long, so sorting them one by one beats sorting all the edges at once (the
  // previous way: two sorts of ~100k pairs, 8 ms for an 11k-vertex garment).
  const int num_faces = static_cast<int>(faces.rows());
  auto valid = [&](int a, int b) {
    return a >= 0 && b >= 0 && a < num_vertices && b < num_vertices && a != b;
  };
  std::vector<int> start(num_vertices + 1, 0);
  for (int f = 0; f < num_faces; ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = faces(f, k), b = faces(f, (k + 1) % 3);
      if (!valid(a, b)) continue;
      ++start[a + 1];
      ++start[b + 1];
    }
  }
  for (int v = 0; v < num_vertices; ++v) start[v + 1] += start[v];
  std::vector<int> entries(start[num_vertices]);
  std::vector<int> fill(start.begin(), start.end() - 1);
  for (int f = 0; f < num_faces; ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = faces(f, k), b = faces(f, (k + 1) % 3);
      if (!valid(a, b)) continue;
      entries[fill[a]++] = b;
      entries[fill[b]++] = a;
    }
  }

  VertexAdjacency adjacency;
  adjacency.offsets.assign(num_vertices + 1, 0);
  adjacency.boundary_offsets.assign(num_vertices + 1, 0);
  adjacency.on_boundary.assign(num_vertices, false);
  adjacency.neighbors.reserve(entries.size() / 2 + num_vertices);
  for (int v = 0; v < num_vertices; ++v) {
    const auto begin = entries.begin() + start[v], end = entries.begin() + start[v + 1];
    std::sort(begin, end);
    for (auto it = begin; it != end;) {
      auto run = it + 1;
      while (run != end && *run == *it) ++run;
      adjacency.neighbors.push_back(*it);
      if (run - it == 1) adjacency.boundary_neighbors.push_back(*it);
      it = run;
    }
    adjacency.offsets[v + 1] = static_cast<int>(adjacency.neighbors.size());
    adjacency.boundary_offsets[v + 1] = static_cast<int>(adjacency.boundary_neighbors.size());
    adjacency.on_boundary[v] = adjacency.boundary_offsets[v + 1] > adjacency.boundary_offsets[v];
  }
  return adjacency;
}

std::vector<int> GrowByRings(const VertexAdjacency& adjacency, int rings,
                             std::vector<uint8_t>& flags) {
  std::vector<int> reached;
  for (int v = 0; v < adjacency.num_vertices(); ++v) {
    if (flags[v]) reached.push_back(v);
  }
  size_t ring_begin = 0;
  for (int ring = 0; ring < rings; ++ring) {
    const size_t ring_end = reached.size();
    for (size_t k = ring_begin; k < ring_end; ++k) {
      const int v = reached[k];
      for (int i = adjacency.offsets[v]; i < adjacency.offsets[v + 1]; ++i) {
        const int w = adjacency.neighbors[i];
        if (!flags[w]) {
          flags[w] = 1;
          reached.push_back(w);
        }
      }
    }
    ring_begin = ring_end;
  }
  return reached;
}

std::vector<std::vector<int>> FlaggedGroups(const VertexAdjacency& adjacency,
                                            const std::vector<uint8_t>& flags) {
  std::vector<std::vector<int>> groups;
  std::vector<uint8_t> seen(flags.size(), 0);
  for (int seed = 0; seed < adjacency.num_vertices(); ++seed) {
    if (!flags[seed] || seen[seed]) continue;
    std::vector<int>& group = groups.emplace_back();
    seen[seed] = 1;
    group.push_back(seed);
    for (size_t k = 0; k < group.size(); ++k) {
      const int v = group[k];
      for (int i = adjacency.offsets[v]; i < adjacency.offsets[v + 1]; ++i) {
        const int w = adjacency.neighbors[i];
        if (flags[w] && !seen[w]) {
          seen[w] = 1;
          group.push_back(w);
        }
      }
    }
  }
  return groups;
}

}  // namespace tryon::geometry
