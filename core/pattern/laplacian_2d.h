#pragma once
// Laplacian deformation of a 2D point graph (a contour loop or a panel mesh; paper §5.5, Eq. 5):
//   min  sum_i |L(v'_i) - delta_i|^2 + w sum_c |v'_c - t_c|^2,   delta = L(v) at rest,
// with the uniform (umbrella) Laplacian L(v)_i = v_i - mean of its neighbours. The normal
// equations (L^T L + w S) v' = L^T delta + w S t are factored once (Eigen SimplicialLDLT) and
// solved for x and y together. A tiny pull to the rest positions keeps parts without any
// constraint where they are instead of making the system singular.

#include <vector>

#include "absl/status/statusor.h"
#include "core/pattern/pattern.h"

namespace tryon::pattern {

// Neighbour lists in compressed row form: neighbours of i are neighbors[offsets[i] ..
// offsets[i + 1]).
struct PointGraph {
  std::vector<int> offsets;
  std::vector<int> neighbors;
};

// The graph of closed loops (each vertex joined to its loop predecessor and successor).
// `num_points` is the number of positions the loop indices refer to; vertices on no loop have
// no neighbours.
PointGraph LoopGraph(int num_points, const std::vector<std::vector<int>>& loops);

// The edge graph of a triangle mesh.
PointGraph MeshGraph(int num_points, const mesh::Triangles& faces);

struct LaplacianDeformOptions {
  // Constraint weight w. The Laplacian term's entries are O(1), so 100 makes constraints nearly
  // hard (the paper's w = 1 leaves them visibly soft on long contours) while staying a
  // well-conditioned least-squares problem.
  double constraint_weight = 100.0;
  double rest_weight = 1e-8;  // the pull to rest positions (see above)
  // Hard constraints: constrained points sit exactly on their targets and L(v') = delta holds
  // exactly at every other point. With uniform weights that is the symmetric graph-Laplacian
  // system K_ff v_f = (K v)_f - K_fc t (K = degree - adjacency) on the free points only: about a
  // third of the normal equations' nonzeros (measured on the subdivided tees, 90k + 158k
  // triangles: the panel step takes 0.10 s instead of 0.74 s), and the natural reading of Eq. 5
  // once nearly every border vertex is constrained.
  bool hard_constraints = false;
};

// Deformed positions: constrained[k] is pulled to targets.row(k). INVALID_ARGUMENT when sizes
// disagree or an index is out of range; INTERNAL if the factorisation fails.
absl::StatusOr<Points2> DeformLaplacian2d(const Points2& rest, const PointGraph& graph,
                                          const std::vector<int>& constrained,
                                          const Points2& targets,
                                          const LaplacianDeformOptions& options = {});

}  // namespace tryon::pattern
