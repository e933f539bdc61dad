#pragma once
// Cloth relaxation, the last step of abnormality resolution (Lee, Ma and Choi 2013, section 6.2):
// a short solve that gives the fitted garment back its own size and settles it on the target body.
//
// Model (the paper's mass-spring cloth, plus an orientation-aware shape term): stretch springs on
// every edge at the REST length of C_R, cross (bending) springs joining the two vertices opposite
// each interior edge, at their rest distance in C_R (kRestShape: keeps the garment's drape) or at
// the distance with the two triangles unfolded flat (kFlat: the paper's choice, resists every
// fold), and an as-rigid-as-possible term per one-ring (see shape_stiffness). Solver: projective
// dynamics (Bouaziz et al. 2014) in its quasi-static form: each iteration projects every spring to
// its rest length and fits each ring's rotation (local step, parallel), then solves one sparse SPD
// system
//   (m I + C + sum_s w_s A_s^T A_s) x = m y + C x_c + sum_s w_s A_s^T p_s
// for x, y, z together (global step), where y = x + (1 - damping)(x - x_previous) + gravity is the
// inertial target and C the diagonal contact weights. Weak cross springs (the defaults) are left
// out of the matrix and act with the previous iterate on the right-hand side: the same fixed
// point, a factor 2.5x smaller (Prepare says when that contracts). Without contacts the matrix
// never changes and is factored once in Prepare; the global step spreads a global misfit (a
// uniformly stretched garment) in a few iterations, unlike Jacobi/Gauss-Seidel mass-spring or PBD
// iterations.
//
// Collisions, every iteration after the global step: each vertex closer to the body than
// `clearance` is projected out along the closest-point direction, with penetration.h's crease rule
// (the skin that faces the garment's way). The BVH is queried only where a vertex may have reached
// the body: a vertex remembers its last query (closest point, outward direction, signed distance);
// it is re-queried once it has moved more than `requery_distance` from there, and in between it is
// tested against the half-space of its remembered contact plane. Vertices within requery_distance
// of the skin also get a contact weight in the matrix (C above, refreshed with a numeric
// refactorisation every refactor_interval iterations) holding them at their projected place, so
// the springs cannot drag them through the skin between two projections. A last exact pass
// projects every vertex that may lie within the clearance, so the result is never left inside by
// the plane approximation.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "absl/status/statusor.h"
#include "core/geometry/triangle_index.h"
#include "core/mesh/tri_mesh.h"
#include "core/util/cancel_token.h"

namespace tryon::fitting {

enum class BendingRest {
  kRestShape,  // cross-spring rest length = distance in C_R
  kFlat,       // distance with the two triangles unfolded into a plane (the paper)
};

struct ClothRelaxationOptions {
  // Local/global iterations. 30 bring a 20%-stretched grid back within 0.2% of its rest lengths
  // and leave no flipped triangle on the MakeHuman suit tests (20 left one); each costs ~4.5 ms for
  // 8.6k vertices on one core (bench_relaxation: 134 ms for 30 with collisions).
  int iterations = 30;
  double clearance = 2.0;           // distance kept from the skin, body units (mm)
  double stretch_stiffness = 1.0;   // weight of an edge spring
  double bending_stiffness = 0.05;  // weight of a cross spring; small: the fit may fold the cloth
  // Weight of the as-rigid-as-possible shape term (Sorkine and Alexa 2007, uniform weights): every
  // one-ring should be a ROTATED copy of its rest one-ring. Springs (stretch and cross) do not see
  // orientation, so a fold can turn over at no cost; the ring's proper rotation (never a
  // reflection) makes turning triangles over cost energy. 0 switches it off. 3: the SMPL tee
  // onto the MakeHuman body (other pose) keeps 95.6% of its edges within 10% and turns 430
  // triangles over, against 93.2% and 733 at 0.1 and 96.3% / 379 at 10; stiffer rings follow the
  // new body's creases less (the MakeHuman suit on a walking body: 6.1 mm from the skin on
  // average at 3, 5.2 at 0.1), so the weight stays moderate.
  double shape_stiffness = 3.0;
  // Weight of the inertial term per vertex, relative to the springs. It anchors the otherwise free
  // translation and limits how far one iteration moves (a small value converges fastest).
  double inertia = 0.05;
  double damping = 0.9;  // 1 = no momentum (pure quasi-static); the paper uses a high damping
  // Displacement per iteration added to the inertial target (mm); zero for a pure relaxation, a
  // small downward value (0, -0.1, 0) lets loose parts hang.
  Eigen::Vector3d gravity = Eigen::Vector3d::Zero();
  BendingRest bending_rest = BendingRest::kRestShape;
  // Weight holding a vertex within requery_distance of the skin to its place on the contact plane,
  // relative to the springs. Springs alone pull contact vertices through the skin every global step
  // and the projection throws them back, which lets a crease (armpit) buckle and turn triangles
  // over; a held contact vertex moves only as far as the springs really push it. It changes the
  // matrix's diagonal: refactored (numerically, same pattern) every refactor_interval iterations.
  double contact_stiffness = 5.0;
  // Every refactor_interval iterations the contact set is refreshed, and the matrix refactored
  // (numerically, ~10 ms at 11k vertices) when more than refactor_share of the vertices entered
  // or left it. The first refresh (iteration 1) sets it up; on the SMPL tee onto MakeHuman the
  // later ones changed 2.2% of the vertices each, and refactoring for them moved the fitted tee's
  // figures by under 1%, so changes below 5% keep the factor.
  int refactor_interval = 8;
  double refactor_share = 0.05;
  double requery_distance = 4.0;  // see the header comment; body units
  // The crease rule (penetration.h) picks the skin by the garment's normals. false: the plain
  // closest skin. A crumpled patch's normals are noise, and the rule then picks skins across the
  // crease whose planes throw vertices through the fold: the abnormality repair relaxes its
  // patches without it (see abnormality_repair.h).
  bool crease_rule = true;
  bool final_projection = true;  // the last exact collision pass (see the header comment)
  int threads = 2;
};

struct ClothRelaxationResult {
  mesh::Positions positions;
  int iterations = 0;
  int stretch_springs = 0;
  int bending_springs = 0;
  int64_t body_queries = 0;  // BVH signed-distance queries over all iterations
  int contacts = 0;          // vertices projected by the final exact collision pass
  int refactorizations = 0;  // numeric refactorisations for contact weights
};

// Everything that depends only on the rest garment and the options' stiffnesses: the springs and
// the factored global matrix. Prepare once per garment, relax many times (several bodies).
class ClothRelaxation {
 public:
  // `pinned` (empty, or one flag per vertex): vertices held where Relax finds them, by a weight
  // 1e6 times the edge springs' in the matrix (a local repair relaxes a patch inside a fixed
  // border); they are not collided. INVALID_ARGUMENT for an empty or non-finite rest mesh, faces
  // out of range, non-positive stiffness/inertia or a wrong-sized `pinned`.
  static absl::StatusOr<std::unique_ptr<ClothRelaxation>> Prepare(
      const mesh::TriMesh& rest, const ClothRelaxationOptions& options = {},
      const std::vector<uint8_t>& pinned = {});

  // Relaxes `initial` (rest.num_vertices() x 3, e.g. the smoothed, pushed-out transfer) against
  // `body` (nullptr: no collisions). Uses the stiffnesses given to Prepare and the rest of
  // `options` from this call. INVALID_ARGUMENT for a wrong size or non-finite input;
  // CANCELLED/DEADLINE_EXCEEDED from `cancel` (polled every iteration).
  absl::StatusOr<ClothRelaxationResult> Relax(
      const mesh::Positions& initial, const geometry::TriangleIndex* body,
      const ClothRelaxationOptions& options = {},
      const util::CancelToken& cancel = util::NeverCancelled()) const;

  int num_vertices() const { return num_vertices_; }
  int num_springs() const { return static_cast<int>(rest_length_.size()); }
  // Heap bytes held (springs, rings, the matrix and its factor): a cache entry's size.
  size_t MemoryBytes() const;

  ~ClothRelaxation();

 private:
  struct Factor;
  ClothRelaxation() = default;

  std::string name_;
  int num_vertices_ = 0;
  int num_stretch_ = 0;
  int springs_in_matrix_ = 0;  // the first ones; the others act through the right-hand side
  double inertia_weight_ = 0;
  double pin_weight_ = 0;
  std::vector<uint8_t> pinned_;  // empty: none
  bool is_pinned(int v) const { return !pinned_.empty() && pinned_[v] != 0; }
  // Springs: endpoints, rest length, weight. The first num_stretch_ are edges.
  std::vector<int> spring_a_, spring_b_;
  std::vector<double> rest_length_, weight_;
  // Per vertex, its springs with a sign (+1 when it is spring_a_): CSR, for a race-free parallel
  // right-hand-side assembly.
  std::vector<int> incident_offsets_, incident_spring_;
  std::vector<double> incident_sign_;
  // Shape term: weight, rest positions, one-ring neighbours (CSR).
  double shape_weight_ = 0;
  mesh::Positions rest_positions_;
  mesh::Triangles faces_;
  std::vector<int> ring_offsets_, ring_;
  std::unique_ptr<Factor> factor_;
};

// One-shot convenience: Prepare + Relax.
absl::StatusOr<ClothRelaxationResult> RelaxCloth(
    const mesh::TriMesh& rest, const mesh::Positions& initial, const geometry::TriangleIndex* body,
    const ClothRelaxationOptions& options = {},
    const util::CancelToken& cancel = util::NeverCancelled());

}  // namespace tryon::fitting
