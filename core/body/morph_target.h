#pragma once
// MakeHuman morph targets (`.target` files): sparse per-vertex offsets of the base mesh, one
// `vertex dx dy dz` per line, `#` starting a comment that runs to the end of the line. Offsets are
// in the base mesh's own units and frame (MakeHuman's base.obj: decimetres, Y up); converting to
// millimetres is the caller's, after applying.

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/mesh/tri_mesh.h"

namespace tryon::body {

struct MorphOffset {
  int32_t vertex = 0;
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
};

struct MorphTarget {
  std::string name;                  // used in error messages (the file path for ReadMorphTarget)
  std::vector<MorphOffset> offsets;  // in file order; a vertex listed twice adds both offsets
};

// Parses `.target` text. With num_vertices >= 0 every index must lie in [0, num_vertices);
// num_vertices < 0 checks only that indices are non-negative. INVALID_ARGUMENT (naming the target
// and the 1-based line) for a line that is not exactly an integer and three finite numbers, or an
// index out of range.
absl::StatusOr<MorphTarget> ParseMorphTarget(std::string_view text, std::string name,
                                             int num_vertices = -1);

// Reads and parses a `.target` file; NOT_FOUND when it cannot be opened.
absl::StatusOr<MorphTarget> ReadMorphTarget(const std::string& path, int num_vertices = -1);

// positions[v] += weight * offset for every entry. INVALID_ARGUMENT (and positions untouched) if an
// index is out of range for `positions` or the weight is not finite.
absl::Status ApplyMorphTarget(const MorphTarget& target, double weight, mesh::Positions& positions);

// The dense V x 3 offset field weight * target (zero where the target does not list a vertex).
absl::StatusOr<mesh::Positions> MorphTargetOffsets(const MorphTarget& target, int num_vertices,
                                                   double weight = 1.0);

}  // namespace tryon::body
