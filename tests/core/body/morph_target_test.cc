#include "core/body/morph_target.h"

#include <algorithm>
#include <cmath>
#include <iostream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tests/test_data.h"

namespace tryon::body {
namespace {

using ::testing::HasSubstr;

TEST(MorphTargetTest, ParsesOffsetsCommentsAndBlankLines) {
  const auto target = ParseMorphTarget(
      "# header comment\n"
      "\n"
      "3 0.5 -1 .25\n"
      "  0\t1e-3 0 -2   # trailing comment\r\n"
      "#\n"
      "3 1 1 1\n",
      "test", 4);
  ASSERT_TRUE(target.ok()) << target.status();
  EXPECT_EQ(target->name, "test");
  ASSERT_EQ(target->offsets.size(), 3u);
  EXPECT_EQ(target->offsets[0].vertex, 3);
  EXPECT_EQ(target->offsets[0].offset, Eigen::Vector3d(0.5, -1.0, 0.25));
  EXPECT_EQ(target->offsets[1].vertex, 0);
  EXPECT_EQ(target->offsets[1].offset, Eigen::Vector3d(1e-3, 0.0, -2.0));
  EXPECT_TRUE(ParseMorphTarget("", "empty").ok());
}

TEST(MorphTargetTest, RejectsMalformedLinesWithTheLineNumber) {
  struct Case {
    const char* text;
    const char* message;
  };
  for (const Case& c :
       {Case{"1 0 0\n", "line 1: expected `vertex dx dy dz`, got 3 fields"},
        Case{"1 0 0 0\n2 0 0 0 0\n", "line 2: expected"},
        Case{"x 0 0 0\n", "line 1: bad vertex index"}, Case{"1.5 0 0 0\n", "bad vertex index"},
        Case{"1 0 zero 0\n", "bad offset component 'zero'"},
        Case{"1 0 nan 0\n", "bad offset component 'nan'"},
        Case{"-1 0 0 0\n", "vertex index -1 out of range"},
        Case{"\n\n10 0 0 0\n", "line 3: vertex index 10 out of range [0, 10)"}}) {
    const auto target = ParseMorphTarget(c.text, "bad.target", 10);
    ASSERT_FALSE(target.ok()) << c.text;
    EXPECT_EQ(target.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(target.status().message(), HasSubstr(c.message));
    EXPECT_THAT(target.status().message(), HasSubstr("bad.target"));
  }
  // Without a vertex count only negative indices are out of range.
  EXPECT_TRUE(ParseMorphTarget("100000 0 0 0\n", "unchecked").ok());
}

TEST(MorphTargetTest, AppliesWithAWeight) {
  const auto target = ParseMorphTarget("1 1 2 3\n2 -1 0 0\n2 0 0 4\n", "t", 3);
  ASSERT_TRUE(target.ok());
  mesh::Positions positions = mesh::Positions::Ones(3, 3);
  ASSERT_TRUE(ApplyMorphTarget(*target, 0.5, positions).ok());
  EXPECT_EQ(positions.row(0), Eigen::RowVector3d(1, 1, 1));
  EXPECT_EQ(positions.row(1), Eigen::RowVector3d(1.5, 2.0, 2.5));
  EXPECT_EQ(positions.row(2), Eigen::RowVector3d(0.5, 1.0, 3.0));  // duplicates add up

  const auto offsets = MorphTargetOffsets(*target, 3, -1.0);
  ASSERT_TRUE(offsets.ok());
  EXPECT_EQ(offsets->row(1), Eigen::RowVector3d(-1, -2, -3));
  EXPECT_EQ(offsets->row(2), Eigen::RowVector3d(1, 0, -4));
}

TEST(MorphTargetTest, ApplyRejectsOutOfRangeIndicesAndLeavesPositionsUntouched) {
  const auto target = ParseMorphTarget("0 1 1 1\n5 1 1 1\n", "t");
  ASSERT_TRUE(target.ok());
  mesh::Positions positions = mesh::Positions::Zero(3, 3);
  const absl::Status status = ApplyMorphTarget(*target, 1.0, positions);
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(status.message(), HasSubstr("vertex 5 out of range"));
  EXPECT_EQ(positions, mesh::Positions::Zero(3, 3));
  EXPECT_EQ(ApplyMorphTarget(*target, std::nan(""), positions).code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(MorphTargetTest, MissingFileIsNotFound) {
  EXPECT_EQ(ReadMorphTarget("/nonexistent/dir/x.target").status().code(),
            absl::StatusCode::kNotFound);
}

// The real MakeHuman targets for base.obj (19,158 vertices; offsets in decimetres).
TEST(MorphTargetTest, ReadsMakeHumanTargets) {
  TRYON_REQUIRE_DATA("makehuman/targets/measure/measure-waist-circ-incr.target");
  constexpr int kBaseVertices = 19158;
  const auto waist = ReadMorphTarget(
      tryon::testing::DataPath("makehuman/targets/measure/measure-waist-circ-incr.target"),
      kBaseVertices);
  ASSERT_TRUE(waist.ok()) << waist.status();
  EXPECT_GT(waist->offsets.size(), 1000u);
  double largest = 0.0;
  for (const MorphOffset& entry : waist->offsets) largest = std::max(largest, entry.offset.norm());
  // A waist-circumference target moves the waist by centimetres: well under 1 dm.
  EXPECT_GT(largest, 0.01);
  EXPECT_LT(largest, 1.0);

  const auto female = ReadMorphTarget(
      tryon::testing::DataPath("makehuman/targets/macrodetails/caucasian-female-young.target"),
      kBaseVertices);
  ASSERT_TRUE(female.ok()) << female.status();
  EXPECT_GT(female->offsets.size(), 19000u);
  std::cout << "waist target: " << waist->offsets.size() << " vertices, largest offset "
            << largest * 100.0 << " mm; female target: " << female->offsets.size() << " vertices\n";
}

}  // namespace
}  // namespace tryon::body
