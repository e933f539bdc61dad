#pragma once
// TransferredGarment: the output of garment transfer (fitting part 1), the input of abnormality
// resolution (part 2: smoothing with the valid vertices as constraints, penetration push-out,
// cloth relaxation).

#include <cstdint>
#include <vector>

#include "core/mesh/tri_mesh.h"

namespace tryon::fitting {

struct TransferStats {
  int num_vertices = 0;
  int num_valid = 0;
  int normal_check_failures = 0;  // garment vertices whose closest body face faced away
  int border_vertices = 0;        // bound to a face spanning two body segments
  bool shared_topology = false;   // bodies matched vertex to vertex
  double mean_offset = 0;         // mean |garment - bound body point| on the reference (body units)
  double max_offset = 0;
  // Wall-clock seconds per stage.
  double seconds_segmentation = 0;  // left 0 by TransferGarment: the caller segments the bodies
  double seconds_binding = 0;
  double seconds_matching = 0;
  double seconds_transfer = 0;
};

struct TransferredGarment {
  // One row per garment vertex, in the garment's order, in the target body's frame and units.
  mesh::Positions positions;
  // Per garment vertex: 1 when its mapping is trusted, 0 near segment borders or where the binding
  // or the body matching was doubtful (part 2 smooths those, the valid ones as constraints).
  std::vector<uint8_t> valid;
  // Per garment vertex: its body segment (a BodyPart value, body_segmentation.h).
  std::vector<uint8_t> segment;
  TransferStats stats;
};

}  // namespace tryon::fitting
