#pragma once
// Abnormality repair: the rounds of abnormality resolution (Lee, Ma and Choi 2013, section 6)
// after the cloth relaxation, for what the relaxation alone could not settle.
//
// Across a pose change a loose garment can come out of the transfer folded (a kimono sleeve under
// a lowered arm: its arm-bound and torso-bound halves cross) and the relaxation, having no
// self-collision, leaves some of it folded or torn (SMPL tee onto the MakeHuman body: 85 flipped
// triangles, 18 edges over 3x their rest length, all in the armpits). Each round:
//  1. flags the vertices still abnormal: on an edge stretched past max_stretch or shrunk below
//     1 / max_stretch of its rest length (a tear, a collapse), or on a flipped triangle (turned
//     over against a neighbour, fit_quality.h), grown by `rings` rings;
//  2. lays them out again from their sound surroundings instead of from their folded selves
//     (patch_layout.h: the border's ring rotations interpolated into the patch, C_R's edges fitted
//     turned by them). The paper's rule for invalid vertices, a smooth translation field
//     (field_smoothing.h), cannot turn: a walking leg's patch came out 316 mm off with it;
//  3. pushes the flagged vertices out of the body (penetration.h) and relaxes them for
//     `iterations` (cloth_relaxation.h) as a patch of their own: the faces they touch, their
//     sound neighbours pinned. Against the plain closest skin, not the crease rule: a crumpled
//     patch's normals are noise, and with the rule its relaxation left tears of up to 3x and
//     twice the folds (the SMPL tee onto MakeHuman, 32 fits with 1 um input noise: 12 flipped
//     triangles after the repair on average and worst edges to 4x with it, 5 and 1.5x without),
//     and re-queried every crease vertex every iteration (the repair took 290-410 ms, now
//     80-105 ms). The sound rest of the garment stays as the main relaxation left
//     it (relaxing all of it again moved the MakeHuman suit 2 mm further from its .mhclo refit).
// A round is kept only when it leaves fewer abnormal vertices than before, and its worst edge is
// at most twice the worst before (or twice max_stretch): not by gathering the abnormal vertices
// into one deep tear. The first round that is not is retried once with a wider patch
// (widen_rings); the repair stops at the next one that is not, when nothing is abnormal, or
// after max_rounds. A garment that needs no repair
// costs one scan of its edges and faces.

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "core/fitting/cloth_relaxation.h"
#include "core/geometry/triangle_index.h"
#include "core/mesh/tri_mesh.h"
#include "core/util/cancel_token.h"

namespace tryon::fitting {

struct AbnormalityRepairOptions {
  // Tear bound: 1.5 is beyond what a body's girth asks of a garment (the stress maps of the paper
  // span 60-140%); a relaxed garment's edges reach it only where a fold or a crease pinned them.
  double max_stretch = 1.5;
  // Rings grown around the flagged vertices. 3 (about 3 cm on a 1 cm garment mesh) gives the
  // patch room to unfold a sleeve's underarm: the SMPL tee onto MakeHuman keeps 35 flipped
  // triangles with 1 ring, 10 with 3.
  int rings = 3;
  // Rings added, once, to retry a round that was undone (0: stop there). The MakeHuman suit
  // onto the walking body: 33 flipped triangles left without, 22 with 3; onto the female body
  // 2 and 0.
  int widen_rings = 3;
  // Relaxation iterations per round, of the flagged patch alone. On the SMPL tee onto MakeHuman:
  // with 15 the first round left more abnormal vertices than it found (undone), with 20 the tee
  // kept 94.9% of its edges within 10%, with 30 95.4%. A patch of 1,400 vertices takes ~60 ms.
  int iterations = 30;
  int max_rounds = 4;
  double clearance = 2.0;  // as the push-out's and the relaxation's (body units)
  int threads = 2;
};

struct AbnormalityRepairReport {
  // Abnormal vertices (on a tear or a flipped triangle, before growing the rings) before the
  // first round and at the end (0: all repaired).
  int seeds_before = 0;
  int seeds_after = 0;
  int rounds = 0;            // rounds run
  int kept = 0;              // rounds kept (a round that leaves no fewer is undone)
  std::vector<int> flagged;  // per round run, the vertices re-solved
};

// Per vertex of `rest` (C_R), 1 when abnormal at `positions` (step 1 above, `rings` included).
// The caller checks sizes and face indices.
std::vector<uint8_t> AbnormalVertices(const mesh::TriMesh& rest, const mesh::Positions& positions,
                                      const AbnormalityRepairOptions& options = {});

// Repairs `positions` (rest.num_vertices() x 3, the relaxed garment on `body`) in place.
// `relax_options`: the main relaxation's (stiffnesses; iterations and clearance come from
// `options`). INVALID_ARGUMENT for sizes that do not fit, faces out of range
// (mesh::ValidateStructure), non-finite positions or bad options;
// CANCELLED/DEADLINE_EXCEEDED from `cancel`.
absl::StatusOr<AbnormalityRepairReport> RepairAbnormalities(
    const mesh::TriMesh& rest, mesh::Positions& positions, const geometry::TriangleIndex& body,
    const ClothRelaxationOptions& relax_options, const AbnormalityRepairOptions& options = {},
    const util::CancelToken& cancel = util::NeverCancelled());

}  // namespace tryon::fitting
