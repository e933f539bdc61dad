#include "core/geometry/smoothing.h"

#include "core/geometry/vertex_adjacency.h"

namespace tryon::geometry {
namespace {

// The neighbour set each vertex averages over, by the boundary rule (see smoothing.h).
// Rows are stored like VertexAdjacency (offsets + flat list); an empty row means "never moves".
struct SmoothingStencil {
  std::vector<int> offsets;
  std::vector<int> neighbors;
};

SmoothingStencil BuildStencil(const mesh::TriMesh& mesh, SmoothingBoundary boundary) {
  const int n = mesh.num_vertices();
  const VertexAdjacency adjacency = BuildVertexAdjacency(n, mesh.faces);
  SmoothingStencil stencil;
  stencil.offsets.assign(n + 1, 0);
  stencil.neighbors.reserve(adjacency.neighbors.size());
  for (int v = 0; v < n; ++v) {
    if (!adjacency.on_boundary[v] || boundary == SmoothingBoundary::kFree) {
      for (int k = adjacency.offsets[v]; k < adjacency.offsets[v + 1]; ++k) {
        stencil.neighbors.push_back(adjacency.neighbors[k]);
      }
    } else if (boundary == SmoothingBoundary::kAlongBoundary) {
      const int begin = adjacency.boundary_offsets[v];
      const int end = adjacency.boundary_offsets[v + 1];
      if (end - begin == 2) {  // a regular border vertex: smooth along the border curve
        for (int k = begin; k < end; ++k) {
          stencil.neighbors.push_back(adjacency.boundary_neighbors[k]);
        }
      }
    }
    stencil.offsets[v + 1] = static_cast<int>(stencil.neighbors.size());
  }
  return stencil;
}

// out_i = mean of in_j over the stencil of i; vertices with an empty stencil copy in_i.
void NeighbourAverage(const SmoothingStencil& stencil, const mesh::Positions& in,
                      mesh::Positions& out) {
  const int n = static_cast<int>(in.rows());
  out.resize(n, 3);
  for (int v = 0; v < n; ++v) {
    const int begin = stencil.offsets[v];
    const int end = stencil.offsets[v + 1];
    if (begin == end) {
      out.row(v) = in.row(v);
      continue;
    }
    Eigen::RowVector3d sum = Eigen::RowVector3d::Zero();
    for (int k = begin; k < end; ++k) sum += in.row(stencil.neighbors[k]);
    out.row(v) = sum / static_cast<double>(end - begin);
  }
}

// p += factor * (mean(neighbours) - p), using `scratch` for the averages.
void LaplacianStep(const SmoothingStencil& stencil, double factor, mesh::Positions& p,
                   mesh::Positions& scratch) {
  NeighbourAverage(stencil, p, scratch);
  p += factor * (scratch - p);
}

}  // namespace

mesh::Positions LaplacianSmooth(const mesh::TriMesh& mesh, const LaplacianOptions& options) {
  const SmoothingStencil stencil = BuildStencil(mesh, options.boundary);
  mesh::Positions p = mesh.positions;
  mesh::Positions scratch;
  for (int it = 0; it < options.iterations; ++it)
    LaplacianStep(stencil, options.lambda, p, scratch);
  return p;
}

mesh::Positions TaubinSmooth(const mesh::TriMesh& mesh, const TaubinOptions& options) {
  const SmoothingStencil stencil = BuildStencil(mesh, options.boundary);
  mesh::Positions p = mesh.positions;
  mesh::Positions scratch;
  for (int it = 0; it < options.iterations; ++it) {
    LaplacianStep(stencil, options.lambda, p, scratch);
    LaplacianStep(stencil, options.mu, p, scratch);
  }
  return p;
}

// Vollmer, Mencl & Mueller 1999, HC algorithm: after each Laplacian step q -> p, the differences
// b = p - (alpha o + (1 - alpha) q) (o: the original positions) are pushed back, mixing each
// vertex's own b with the mean of its neighbours' b by beta.
mesh::Positions HumphreySmooth(const mesh::TriMesh& mesh, const HumphreyOptions& options) {
  const SmoothingStencil stencil = BuildStencil(mesh, options.boundary);
  const mesh::Positions& original = mesh.positions;
  mesh::Positions p = original;
  mesh::Positions q;
  mesh::Positions b;
  mesh::Positions b_average;
  for (int it = 0; it < options.iterations; ++it) {
    q = p;
    NeighbourAverage(stencil, q, p);
    b = p - (options.alpha * original + (1.0 - options.alpha) * q);
    NeighbourAverage(stencil, b, b_average);
    p -= options.beta * b + (1.0 - options.beta) * b_average;
  }
  return p;
}

}  // namespace tryon::geometry
