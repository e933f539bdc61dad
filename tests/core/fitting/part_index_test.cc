#include <gtest/gtest.h>

#include "core/fitting/body_part_index.h"
#include "core/geometry/primitives.h"

namespace tryon::fitting {
namespace {

// A 4 x 4 grid (x, y in [0, 400]) whose vertices left of x = 150 are the left arm and the rest
// torso: the faces of the column between x = 100 and x = 200 have corners in both parts.
struct TwoPartGrid {
  mesh::TriMesh body = geometry::MakeGrid(4, 4, 400, 400);
  BodySegmentation segmentation;
  TwoPartGrid() {
    body.name = "grid";
    for (int v = 0; v < body.num_vertices(); ++v) {
      segmentation.vertex_part.push_back(
          static_cast<uint8_t>(body.positions(v, 0) < 150 ? BodyPart::kLeftArm : BodyPart::kTorso));
    }
  }
};

TEST(BodyPartIndexTest, SearchesFacesWithACornerInThePart) {
  const TwoPartGrid grid;
  auto index = BodyPartIndex::Build(grid.body, grid.segmentation);
  ASSERT_TRUE(index.ok()) << index.status();
  const geometry::TriangleIndex& surface = (*index)->surface();
  // Far right of the grid: the closest arm face is in the mixed column, reaching x = 200.
  const Eigen::Vector3d right(390, 200, 10);
  const auto arm = surface.ClosestIf(right, BodyPartIndex::WithACornerIn(BodyPart::kLeftArm));
  ASSERT_GE(arm.face, 0);
  EXPECT_NEAR(arm.point.x(), 200, 1e-9);
  // The torso's faces include the mixed column too; no face touches a leg.
  const Eigen::Vector3d left(10, 200, 10);
  const auto torso = surface.ClosestIf(left, BodyPartIndex::WithACornerIn(BodyPart::kTorso));
  ASSERT_GE(torso.face, 0);
  EXPECT_NEAR(torso.point.x(), 100, 1e-9);
  EXPECT_EQ(surface.ClosestIf(left, BodyPartIndex::WithACornerIn(BodyPart::kLeftLeg)).face, -1);
  // Unfiltered searches ignore the parts.
  EXPECT_NEAR(surface.Closest(right).point.x(), 390, 1e-9);
}

TEST(BodyPartIndexTest, RejectsASegmentationThatDoesNotFit) {
  TwoPartGrid grid;
  grid.segmentation.vertex_part.pop_back();
  EXPECT_EQ(BodyPartIndex::Build(grid.body, grid.segmentation).status().code(),
            absl::StatusCode::kInvalidArgument);
  grid.segmentation.vertex_part.push_back(kNumBodyParts);
  EXPECT_EQ(BodyPartIndex::Build(grid.body, grid.segmentation).status().code(),
            absl::StatusCode::kInvalidArgument);
  grid.segmentation.vertex_part.back() = 0;
  ASSERT_TRUE(BodyPartIndex::Build(grid.body, grid.segmentation).ok());
  grid.body.faces(0, 2) = grid.body.num_vertices();  // one past the last vertex
  EXPECT_EQ(BodyPartIndex::Build(grid.body, grid.segmentation).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace tryon::fitting
