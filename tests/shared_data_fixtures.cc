#include "tests/shared_data_fixtures.h"

#include <memory>

#include <gtest/gtest.h>

#include "tests/test_data.h"

namespace tryon::testing {

const body::BodyTemplate* SharedMakeHumanTemplate() {
  static const std::unique_ptr<const body::BodyTemplate> body = []() {
    std::unique_ptr<const body::BodyTemplate> loaded;
    if (!DataExists("makehuman/base.obj")) return loaded;
    auto result = body::LoadMakeHumanTemplate(DataPath("makehuman"));
    EXPECT_TRUE(result.ok()) << result.status();
    if (result.ok()) loaded = std::make_unique<const body::BodyTemplate>(*std::move(result));
    return loaded;
  }();
  return body.get();
}

const body::AnthropometricSurvey* SharedAnsurSurvey() {
  static const std::unique_ptr<const body::AnthropometricSurvey> survey = []() {
    std::unique_ptr<const body::AnthropometricSurvey> loaded;
    if (!DataExists("ansur2/ANSUR_II_FEMALE_train.csv")) return loaded;
    auto result = body::LoadAnsur(DataPath("ansur2"));
    EXPECT_TRUE(result.ok()) << result.status();
    if (result.ok()) {
      loaded = std::make_unique<const body::AnthropometricSurvey>(*std::move(result));
    }
    return loaded;
  }();
  return survey.get();
}

}  // namespace tryon::testing
