#include "tests/makehuman_fixture.h"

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

}  // namespace tryon::testing
