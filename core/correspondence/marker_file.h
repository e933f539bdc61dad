#pragma once
// The marker file of `tryon run transfer --markers FILE`: one pair "source_index target_index"
// per line (0-based vertex indices of the source reference and of the target), `#` starts a
// comment, blank lines are ignored. Range checks against the meshes happen where the meshes are
// known (the job); here only the syntax and the signs.

#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "core/correspondence/marker.h"

namespace tryon::correspondence {

// INVALID_ARGUMENT naming `file_name` and the line for anything that is not two non-negative
// integers, or for an empty file (a marker file with no marker is a mistake, not a default).
absl::StatusOr<std::vector<Marker>> ParseMarkerFile(std::string_view text,
                                                    const std::string& file_name);

}  // namespace tryon::correspondence
