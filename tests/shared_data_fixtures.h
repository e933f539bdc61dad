#pragma once
// Real data from ../shared/data, loaded once per test binary and shared read-only by every suite
// that needs it: the MakeHuman template (base.obj + two JSON files, ~45 ms) and the ANSUR II
// survey (two CSVs, ~35 ms).

#include "core/body/anthropometric_survey.h"
#include "core/body/makehuman_template.h"

namespace tryon::testing {

// Each returns nullptr when its data is missing (tests then skip via TRYON_REQUIRE_DATA); a load
// error fails the calling test.
const body::BodyTemplate* SharedMakeHumanTemplate();
const body::AnthropometricSurvey* SharedAnsurSurvey();

}  // namespace tryon::testing
