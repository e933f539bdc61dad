#pragma once
// A plain reimplementation of Sumner & Popovic's correspondence phase (2004, section 5) for tests:
// the yardstick the service's NonRigidIcp is held to. Written from the paper, sharing nothing with
// core/correspondence:
// - unknowns: every source vertex without a marker and one fourth vertex per triangle (V + F);
// - every energy term is a row of one sparse least-squares system A x = b (the three coordinates
//   share A), weighted by the square root of its weight:
//     identity    sqrt(wi) (T_f - I)          3 rows per triangle
//     smoothness  sqrt(ws) (T_i - T_j)        3 rows per pair of triangles sharing an edge
//     closest     sqrt(wc) (v - c_v) / L      1 row per vertex with a valid closest point
//   where T_f = [v2-v1, v3-v1, v4-v1] (deformed) times the inverse of the same frame of the
//   reference, v4 = v1 + n / sqrt(|n|), and L the reference's mean edge length;
// - the normal equations A^T A x = A^T b are factored afresh (Eigen SimplicialLDLT) at every
//   solve, and a vertex without a valid closest point simply has no closest row (the paper);
// - closest points: the nearest target triangle whose normal is within 90 degrees of the vertex's
//   current area-weighted normal (the tests' SurfaceProbe, brute force over grid cells).
// Schedule: one markers-only solve, then wc geometric from 1 to 5000 over 4 steps of 3
// closest-point iterations each (the paper's ws = 1, wi = 0.001 and wc from 1 to 5000).
// It is slow on purpose (a factorisation per solve) and checks nothing: callers give it good input.

#include <utility>
#include <vector>

#include "core/mesh/tri_mesh.h"

namespace tryon::testing {

struct ReferenceCorrespondenceOptions {
  double smoothness_weight = 1.0;
  double identity_weight = 0.001;
  double closest_weight_start = 1.0;
  double closest_weight_end = 5000.0;
  int closest_weight_steps = 4;
  int iterations_per_step = 3;
};

// The source reference deformed onto the target; markers are (source vertex, target vertex).
mesh::Positions ReferenceCorrespondence(const mesh::TriMesh& source, const mesh::TriMesh& target,
                                        const std::vector<std::pair<int, int>>& markers,
                                        const ReferenceCorrespondenceOptions& options = {});

}  // namespace tryon::testing
