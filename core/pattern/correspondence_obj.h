#pragma once
// A pattern correspondence drawn as an OBJ a person can open in any mesh viewer: per panel pair
// one row, the source panel on the left and the target panel to its right (their own pattern
// coordinates, z = 0, offset so nothing overlaps), with `l` line elements joining a subsample
// of the dense vertex pairs and every matched corner pair, and `p` point elements on every
// detected corner. Groups: source_<label>, target_<label>, pairs, corner_pairs, corners.

#include <string>

#include "absl/status/status.h"
#include "core/pattern/pattern_correspondence.h"

namespace tryon::pattern {

struct CorrespondenceObjOptions {
  int pair_stride = 25;  // every n-th dense pair gets a line (1: all)
  double gap = 10.0;     // between panels, pattern units
};

std::string FormatPatternCorrespondenceObj(const PatternCorrespondence& correspondence,
                                           const CorrespondenceObjOptions& options = {});

// NOT_FOUND / PERMISSION_DENIED / INTERNAL on I/O failure.
absl::Status WritePatternCorrespondenceObj(const PatternCorrespondence& correspondence,
                                           const std::string& path,
                                           const CorrespondenceObjOptions& options = {});

}  // namespace tryon::pattern
