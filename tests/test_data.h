#pragma once
// Locating the shared real data (../shared/data) from tests. Real-data tests call
// TRYON_REQUIRE_DATA(path) first: where the folder is missing they are skipped with a message
// naming the path, never silently passed.

#include <string>

#include <gtest/gtest.h>

namespace tryon::testing {

// Absolute path of `relative` inside the shared data folder (TRYON_DATA env var overrides).
std::string DataPath(const std::string& relative);
bool DataExists(const std::string& relative);

}  // namespace tryon::testing

#define TRYON_REQUIRE_DATA(relative)                                                   \
  do {                                                                                 \
    if (!::tryon::testing::DataExists(relative))                                       \
      GTEST_SKIP() << "shared data missing: " << ::tryon::testing::DataPath(relative); \
  } while (0)
