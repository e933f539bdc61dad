#pragma once
// Sumner & Popovic 2004, section 5: the correspondence phase. The source reference is deformed
// onto the target by minimising
//   E = ws Es + wi Ei + wc Ec
//   Es = sum over triangle pairs sharing an edge ||T_i - T_j||_F^2       (smoothness)
//   Ei = sum over triangles ||T_i - I||_F^2                               (identity)
//   Ec = sum over vertices ||v_i - c_i||^2 / L^2                          (closest point)
// where T_i = V'_i V_i^-1 is triangle i's deformation gradient (the frames use Sumner's fourth
// vertex, see core/transfer/deformation_transfer.h), c_i the closest VALID point of the target
// (on a target triangle whose normal is within `max_normal_angle_degrees` of the vertex's
// current normal, and within `max_distance` if set), and L a length scale that makes the
// weights unit-free (Es and Ei are dimensionless; see NonRigidIcpOptions::length_scale).
//
// Unknowns: every source vertex that is not a marker plus one fourth vertex per triangle (Es
// couples the fourth vertices of neighbouring triangles, so they cannot be eliminated locally as
// the transfer phase does; FourthVertices::kFromPositions trades that for speed). Markers are hard
// constraints: their vertices sit at their target vertex and leave the system. T_i is linear in the
// unknowns with the same coefficients for x, y and z, so each solve is one sparse SPD matrix with
// three right-hand sides.
//
// Schedule: one markers-only solve (wc = 0), then wc rising geometrically from
// `closest_weight_start` to `closest_weight_end` in `closest_weight_steps` steps, each step
// `iterations_per_step` closest-point iterations. The matrix depends on wc only: a vertex
// without a valid closest point keeps its term with c_i = its current position (a proximal
// term; at a fixed point of the iteration it exerts no force, so the fixed point is the
// paper's minimiser with that vertex's term removed). So the sparsity pattern is analysed once.
//
// Solves (NonRigidIcpOptions::solves). With Sumner's fourth-vertex unknowns the matrix is
// factored (util::SparseCholesky, the pattern analysed once) at the markers-only solve and once per
// wc step, and each closest-point iteration of a step is a back-substitution: conjugate gradients
// need thousands of iterations on that matrix (the fourth vertices are coupled to their
// neighbours' through Es only, which wc does not touch), 6.6x the time at 14k triangles
// (tests/core/correspondence/marker_fidelity_test.cc prints both). With lagged fourth vertices
// every solve is a conjugate-gradient solve on the three coordinates together, warm-started from
// the previous one and Jacobi-preconditioned: for wc > 0 the closest-point diagonal wc / L^2
// makes the vertex block well conditioned, tens of iterations where a factorisation costs
// seconds at 100k triangles. Its markers-only solve (wc = 0) is factored when the symbolic
// analysis predicts fewer multiply-adds than 300 CG iterations (dense markers: the free vertices
// form islands without fill), else tried by CG with that budget and factored if it does not
// converge. CG runs to a 1e-10 relative residual: the final positions agree with the direct
// solves' to 1e-7 (relative to a radius-1 tube, tested); a solve that does not converge falls
// back to the factorisation. Figures in bench/bench_nicp.cc.
//
// Constraint rule (validated up front): every connected component of the source that has faces
// must hold at least one marker. The first solve has wc = 0, and there only markers fix a
// component's translation; without one the system is singular. (Later steps would constrain it
// through closest points, but a component must not depend on where the singular solve left
// it.) Vertices used by no face are not unknowns and stay at their reference position.
//
// Input faults (INVALID_ARGUMENT naming the mesh and the item): empty meshes, face indices out of
// range, non-finite coordinates, degenerate source triangles, a marker index out of range of its
// mesh, the same marker given twice, one source vertex given two different targets, a component
// without a marker, bad options. Several components, non-manifold edges (every pair of faces
// around an edge is a smoothness pair), holes and any genus are fine.

#include <vector>

#include "absl/status/statusor.h"
#include "core/correspondence/marker.h"
#include "core/mesh/tri_mesh.h"
#include "core/util/cancel_token.h"

namespace tryon::correspondence {

// How the fourth vertices (the frames' normal column) enter the solve.
enum class FourthVertices {
  // Sumner & Popovic: one unknown fourth vertex per triangle (V + F unknowns), the paper's
  // minimiser, factored once per wc step. The default: between shapes that differ (a female body
  // onto a heavier male one, marker_fidelity_test) it matches a plain reimplementation of the
  // paper to the third digit, where lagged fourth vertices leave the deformed source crumpled on
  // the target and the transfer twice as far off.
  kUnknowns,
  // Each solve takes the fourth vertices from the previous iterate (v1 + n / sqrt|n| of the
  // current triangle, the frame the transfer phase uses) and moves them to the right-hand side:
  // V unknowns, a factor several times cheaper, and each closest-point iteration refreshes them
  // (the markers-only solve is repeated `iterations_per_step` times for the same reason). The
  // fixed point differs from Sumner's minimiser in that the fourth vertices are the deformed
  // triangles' own normals rather than free: on smooth surfaces the results agree (the MakeHuman
  // test), at sharp 90-degree edges under anisotropic stretch it stays off the target by ~1e-3 of
  // an edge (the cube test). Faster (bench_nicp); as accurate only where the deformed source
  // stays smooth, e.g. a remeshed copy of the same shape.
  kFromPositions,
};

// How the linear systems are solved (see the file comment).
enum class IcpSolves {
  kAutomatic,           // factorisations with Sumner's unknowns, CG with lagged fourth vertices
  kFactor,              // a factorisation per step (the reference for the CG path)
  kConjugateGradients,  // preconditioned CG, factoring only when it does not converge
};

struct NonRigidIcpOptions {
  FourthVertices fourth_vertices = FourthVertices::kUnknowns;
  IcpSolves solves = IcpSolves::kAutomatic;
  double smoothness_weight = 1.0;  // ws
  double identity_weight = 0.001;  // wi
  // wc schedule after the markers-only solve: geometric from start to end in `steps` steps.
  double closest_weight_start = 1.0;
  double closest_weight_end = 5000.0;
  int closest_weight_steps = 4;
  int iterations_per_step = 3;
  // L in Ec: distances are measured in units of L. 0 = the source reference's mean edge
  // length, so that wc means the same on a coarse and a fine mesh and in mm or m.
  double length_scale = 0.0;
  // A closest point farther than this (in the meshes' units) is not valid; 0 = no limit.
  double max_distance = 0.0;
  // A target triangle is valid for a vertex when the angle between the triangle's normal and the
  // vertex's current (area-weighted) normal is below this.
  double max_normal_angle_degrees = 90.0;
  // Optional semantic groups (e.g. sewing-pattern panels): when both are given, a source vertex
  // of group g >= 0 takes closest points only on target faces of group g, so a sleeve cannot
  // slide onto the back it touches at the armpit. Group -1 (on either side) matches anything.
  // Sizes: one per source vertex and one per target face; empty = no groups.
  std::vector<int> source_vertex_groups;
  std::vector<int> target_face_groups;
};

struct NonRigidIcpResult {
  mesh::Positions deformed;  // source vertex order, near the target's surface
  // Mean distance from each validly matched vertex to its closest valid point, in the meshes'
  // units, measured before each closest-point iteration's solve and once after the last.
  std::vector<double> mean_distance;
  int iterations = 0;  // solves after the markers-only one
  int factorizations = 0;
  int cg_iterations = 0;  // summed over the solves and the x, y, z columns
  // Vertices without a valid closest point at the final measurement (markers excluded).
  std::vector<int> unmatched_vertices;
  // With CG solves: the predicted cost of factoring the markers-only system and of its CG budget
  // (multiply-adds), which decided how it was solved; 0 when no CG path was considered.
  double markers_only_factor_flops = 0;
  double markers_only_cg_flops = 0;
};

// The option rules NonRigidIcp checks first (INVALID_ARGUMENT naming the field), for callers that
// validate a request before its meshes arrive.
absl::Status ValidateNonRigidIcpOptions(const NonRigidIcpOptions& options);

absl::StatusOr<NonRigidIcpResult> NonRigidIcp(
    const mesh::TriMesh& source_reference, const mesh::TriMesh& target,
    const std::vector<Marker>& markers, const NonRigidIcpOptions& options = {},
    const util::CancelToken& cancel = util::NeverCancelled());

}  // namespace tryon::correspondence
