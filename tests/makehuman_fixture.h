#pragma once
// The MakeHuman template from the shared data, loaded once per test binary and shared read-only
// by every suite that needs it (loading parses base.obj and two JSON files: ~45 ms).

#include "core/body/makehuman_template.h"

namespace tryon::testing {

// The template, or nullptr when ../shared/data/makehuman is missing (tests then skip via
// TRYON_REQUIRE_DATA). A load error fails the calling test.
const body::BodyTemplate* SharedMakeHumanTemplate();

}  // namespace tryon::testing
