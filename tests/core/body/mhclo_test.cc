#include "core/body/mhclo.h"

#include <cmath>
#include <iostream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/geometry/triangle_index.h"
#include "core/mesh/obj_io.h"
#include "tests/shared_data_fixtures.h"
#include "tests/test_data.h"

namespace tryon::body {
namespace {

using ::testing::HasSubstr;

TEST(MhcloTest, ParsesAndRefitsWithPerAxisScales) {
  const auto binding = ParseMhclo(
      "# comment\nname t\nobj_file t.obj\nx_scale 0 1 2.0\ny_scale 0 2 1.0\n"
      "verts 0\n0 1 2 0.5 0.5 0 1 1 1\n2\n\ndelete_verts\n3 - 5 7\n",
      "t.mhclo");
  ASSERT_TRUE(binding.ok()) << binding.status();
  EXPECT_EQ(binding->obj_file, "t.obj");
  ASSERT_EQ(binding->vertices.size(), 2u);
  EXPECT_EQ(binding->delete_vertices, (std::vector<int>{3, 4, 5, 7}));
  mesh::Positions body(3, 3);
  body << 0, 0, 0,  //
      4, 0, 0,      //
      0, 3, 0;
  const auto refit = RefitMhclo(*binding, body);
  ASSERT_TRUE(refit.ok()) << refit.status();
  // x scale |4 - 0| / 2 = 2, y scale |0 - 3| / 1 = 3, z unscaled.
  EXPECT_TRUE(refit->row(0).isApprox(Eigen::RowVector3d(2 + 2, 0 + 3, 1)));
  EXPECT_TRUE(refit->row(1).isApprox(Eigen::RowVector3d(0, 3, 0)));
  EXPECT_EQ(RefitMhclo(*binding, body.topRows(2)).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(MhcloTest, RejectsMalformedLines) {
  for (const char* text : {"verts 0\n1 2 3 0.5\n", "x_scale 1 2\nverts 0\n1\n",
                           "verts 0\n1 2 x 0 0 0 0 0 0\n", "name only\n"}) {
    const auto binding = ParseMhclo(text, "bad.mhclo");
    ASSERT_FALSE(binding.ok()) << text;
    EXPECT_EQ(binding.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(binding.status().message(), HasSubstr("bad.mhclo"));
  }
}

// Found by tests/fuzz/fuzz_mhclo: a 40-byte file whose delete_verts range spans 2^31 vertices made
// ParseMhclo allocate 8 GB (and its loop variable overflow at INT_MAX).
TEST(MhcloTest, RefusesHugeDeleteVertsRanges) {
  const auto binding = ParseMhclo("verts 0\n0\ndelete_verts\n0 - 2147483647\n", "huge.mhclo");
  ASSERT_FALSE(binding.ok());
  EXPECT_EQ(binding.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(binding.status().message(), HasSubstr("delete_verts lists over 2000000 vertices"));
  // Many short ranges count together.
  std::string text = "verts 0\n0\ndelete_verts\n";
  for (int i = 0; i < 3; ++i) text += "0 - 999999\n";
  EXPECT_EQ(ParseMhclo(text, "many.mhclo").status().code(), absl::StatusCode::kInvalidArgument);
  // Up to the limit is fine.
  const auto at_limit = ParseMhclo("verts 0\n0\ndelete_verts\n0 - 1999999\n", "limit.mhclo");
  ASSERT_TRUE(at_limit.ok()) << at_limit.status();
  EXPECT_EQ(at_limit->delete_vertices.size(), 2000000u);
}

TEST(MhcloTest, RefitsTheMakeHumanSuitOntoBaseObj) {
  TRYON_REQUIRE_DATA("makehuman/clothes/female_casualsuit01/female_casualsuit01.mhclo");
  const auto garment = ReadMhcloGarment(
      testing::DataPath("makehuman/clothes/female_casualsuit01/female_casualsuit01.mhclo"));
  ASSERT_TRUE(garment.ok()) << garment.status();
  EXPECT_EQ(garment->mesh.num_vertices(), 2197);
  const body::BodyTemplate* mh = testing::SharedMakeHumanTemplate();
  ASSERT_NE(mh, nullptr);
  const auto base = mesh::ReadObj(testing::DataPath("makehuman/base.obj"));
  ASSERT_TRUE(base.ok());
  // The scale references are close to, not equal to, this base.obj's extents (measured ratios
  // 1.059, 1.057, 1.041: the body was reshaped after the suit was made), so offsets grow ~5%.
  for (int axis = 0; axis < 3; ++axis) {
    const MhcloScale& s = garment->binding.scales[axis];
    ASSERT_TRUE(s.present());
    const double extent =
        std::abs(base->positions(s.vertex_a, axis) - base->positions(s.vertex_b, axis));
    EXPECT_NEAR(extent / s.reference, 1.0, 0.1) << axis;
  }
  const mesh::Positions base_mm = 100.0 * base->positions;  // decimetres -> mm
  const auto refit = RefitMhclo(garment->binding, base_mm);
  ASSERT_TRUE(refit.ok()) << refit.status();
  // A suit hugs the body: the refit must lie within millimetres of the skin (a wrong index, axis
  // or unit puts vertices decimetres off). Measured: mean |distance| 5.4 mm, 85% within 10 mm, 21%
  // of the vertices inside the skin (10% deeper than 2 mm: the suit is skin-tight and binds to the
  // tights layer; the data README's 0.7% we could not reproduce).
  const geometry::TriangleIndex skin(mh->mesh.positions, mh->mesh.faces);
  int inside = 0, deep = 0, near = 0;
  double sum = 0;
  for (int v = 0; v < refit->rows(); ++v) {
    const double d = skin.SignedDistance(refit->row(v).transpose());
    inside += d < 0;
    deep += d < -2.0;
    near += std::abs(d) < 10.0;
    sum += std::abs(d);
  }
  std::cout << "suit refit on base.obj: mean |distance to skin| " << sum / refit->rows() << " mm, "
            << near << " of " << refit->rows() << " within 10 mm, " << inside << " inside (" << deep
            << " deeper than 2 mm)\n";
  EXPECT_LT(sum / refit->rows(), 10.0);
  EXPECT_GT(near, 0.8 * refit->rows());  // measured 85%: collar, cuffs and hems stand off
}

}  // namespace
}  // namespace tryon::body
