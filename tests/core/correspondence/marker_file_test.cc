#include "core/correspondence/marker_file.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace tryon::correspondence {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

TEST(MarkerFileTest, ReadsPairsCommentsAndBlankLines) {
  const auto markers =
      ParseMarkerFile("# head, hands\n12 7\n\n  3\t40   # left wrist\r\n5,6\n", "markers.txt");
  ASSERT_TRUE(markers.ok()) << markers.status();
  EXPECT_THAT(*markers, ElementsAre(Marker{12, 7}, Marker{3, 40}, Marker{5, 6}));
}

TEST(MarkerFileTest, NamesTheFileAndLineOfABadPair) {
  for (const char* bad :
       {"1 2\n3\n", "1 2\n3 4 5\n", "1 2\n-3 4\n", "1 2\nx 4\n", "1 2\n3 4.5\n"}) {
    const auto markers = ParseMarkerFile(bad, "m.txt");
    ASSERT_FALSE(markers.ok()) << bad;
    EXPECT_EQ(markers.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(markers.status().message(), HasSubstr("m.txt:2:")) << bad;
  }
}

TEST(MarkerFileTest, AFileWithoutMarkersIsAnError) {
  const auto markers = ParseMarkerFile("# nothing here\n\n", "empty.txt");
  ASSERT_FALSE(markers.ok());
  EXPECT_THAT(markers.status().message(), HasSubstr("no marker pairs"));
}

}  // namespace
}  // namespace tryon::correspondence
