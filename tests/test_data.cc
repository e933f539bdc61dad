#include "tests/test_data.h"

#include <cstdlib>
#include <filesystem>

namespace tryon::testing {

std::string DataPath(const std::string& relative) {
  const char* env = std::getenv("TRYON_DATA");
  const std::string root = env != nullptr && *env != '\0' ? env : TRYON_DATA_DIR;
  return (std::filesystem::path(root) / relative).string();
}

bool DataExists(const std::string& relative) { return std::filesystem::exists(DataPath(relative)); }

}  // namespace tryon::testing
