#include "core/body/gltf_skin.h"

#include <cstdio>

#include <gtest/gtest.h>

#include "core/body/skinning.h"
#include "tests/shared_data_fixtures.h"
#include "tests/test_data.h"

namespace tryon::body {
namespace {

// The MakeHuman template's skin as glTF's: every bone a joint (parents first), every vertex's
// four largest weights. Measured: the four keep 99.2% of the weight on average and 70% on the
// worst vertex (MakeHuman paints up to nine bones on one). The bound, 99% on average, is above
// what the largest influence alone keeps (75%, printed beside it), so a writer that dropped the
// others, or kept four arbitrary ones, fails it.
TEST(GltfSkinTest, TheMakeHumanSkinKeepsItsWeight) {
  TRYON_REQUIRE_DATA("makehuman/base.obj");
  const BodyTemplate* body = testing::SharedMakeHumanTemplate();
  ASSERT_NE(body, nullptr);
  auto skin = GltfSkin(*body);
  ASSERT_TRUE(skin.ok()) << skin.status();
  ASSERT_EQ(skin->joint_names.size(), body->skeleton.bones().size());
  for (size_t j = 0; j < skin->parents.size(); ++j)
    EXPECT_LT(skin->parents[j], static_cast<int>(j));
  const SkinWeights& w = body->weights;
  double mean_kept = 0, min_kept = 1, mean_first = 0;
  for (int v = 0; v < w.num_vertices(); ++v) {
    double all = 0, kept = 0;
    for (int k = 0; k < w.max_influences(); ++k) {
      if (w.bones(v, k) >= 0) all += w.weights(v, k);
    }
    for (int k = 0; k < 4; ++k) {
      if (skin->joints(v, k) >= 0) kept += skin->weights(v, k);
    }
    mean_kept += kept / all;
    mean_first += skin->weights(v, 0) / all;
    min_kept = std::min(min_kept, kept / all);
  }
  mean_kept /= w.num_vertices();
  std::printf(
      "glTF's four influences keep %.4f of the weight on average, %.3f at least "
      "(MakeHuman: up to %d a vertex); the largest alone %.4f\n",
      mean_kept, min_kept, w.max_influences(), mean_first / w.num_vertices());
  EXPECT_GE(mean_kept, 0.99);
  EXPECT_LT(mean_first / w.num_vertices(), 0.99);  // the bound tells four from one
  EXPECT_GE(min_kept, 0.5);
}

TEST(GltfSkinTest, WeightsThatDoNotFitAreRefused) {
  BodyTemplate body;
  body.mesh.name = "tiny";
  body.mesh.positions.setZero(3, 3);
  body.weights.bones.setZero(2, 1);
  body.weights.weights.setOnes(2, 1);
  EXPECT_EQ(GltfSkin(body).status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace tryon::body
