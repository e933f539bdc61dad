#pragma once
// Patch layout: flagged vertices laid out again from their sound surroundings, as their border
// turns, not as their own (folded, torn) positions say. The abnormality repair (its step 2) and the
// fold opening (its second attempt) start from it.
//
// Each one-ring's rotation from C_R (geometry::LocalRotations) is measured on the patch's sound
// border and interpolated harmonically into the patch; the positions are then the least-squares
// fit of C_R's edges turned by those rotations,
//   sum over edges |p_i - p_j - (R_i + R_j) / 2 (x_i - x_j)|^2,
// with the sound vertices fixed. A plain translation field (field_smoothing.h) cannot turn: a
// walking leg's patch came out 316 mm off with one.

#include <cstdint>
#include <vector>

#include "absl/status/status.h"
#include "core/geometry/vertex_adjacency.h"
#include "core/mesh/tri_mesh.h"

namespace tryon::fitting {

// Lays out the vertices flagged in `flagged` (one flag per vertex of `rest`, C_R) in `positions`
// (rest.num_vertices() x 3) from the unflagged ones; a flagged group that touches no sound vertex
// has nothing to be rebuilt from and is left as it is. `adjacency` is rest's. INTERNAL when the
// system cannot be factored.
absl::Status LayOutFromBorder(const mesh::TriMesh& rest, const geometry::VertexAdjacency& adjacency,
                              const std::vector<uint8_t>& flagged, mesh::Positions& positions);

}  // namespace tryon::fitting
