#include <chrono>
#include <cmath>
#include <iostream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/fitting/body_segmentation.h"
#include "core/geometry/primitives.h"
#include "core/geometry/vertex_adjacency.h"
#include "core/mesh/obj_io.h"
#include "tests/shared_data_fixtures.h"
#include "tests/test_data.h"

namespace tryon::fitting {
namespace {

using ::testing::HasSubstr;

// Connected pieces of the vertices labelled `part`, joined by mesh edges.
int PiecesOf(const mesh::TriMesh& body, const BodySegmentation& seg, BodyPart part) {
  const geometry::VertexAdjacency adjacency =
      geometry::BuildVertexAdjacency(body.num_vertices(), body.faces);
  std::vector<char> seen(body.num_vertices(), 0);
  int pieces = 0;
  for (int s = 0; s < body.num_vertices(); ++s) {
    if (seen[s] || seg.part(s) != part || adjacency.degree(s) == 0) continue;
    ++pieces;
    std::vector<int> stack = {s};
    seen[s] = 1;
    while (!stack.empty()) {
      const int v = stack.back();
      stack.pop_back();
      for (int i = adjacency.offsets[v]; i < adjacency.offsets[v + 1]; ++i) {
        const int w = adjacency.neighbors[i];
        if (!seen[w] && seg.part(w) == part) {
          seen[w] = 1;
          stack.push_back(w);
        }
      }
    }
  }
  return pieces;
}

TEST(HeatGeodesicTest, MatchesGreatCircleDistanceOnASphere) {
  const mesh::TriMesh sphere = geometry::MakeSubdividedIcosphere(4, 2.0);  // 2,562 vertices
  const auto d = HeatGeodesicDistance(sphere, 0);
  ASSERT_TRUE(d.ok()) << d.status();
  const Eigen::Vector3d s = sphere.positions.row(0).normalized();
  double sum = 0, worst = 0;
  for (int v = 0; v < sphere.num_vertices(); ++v) {
    const double exact =
        2.0 * std::acos(std::clamp(sphere.positions.row(v).normalized().dot(s), -1.0, 1.0));
    sum += std::abs((*d)[v] - exact);
    worst = std::max(worst, std::abs((*d)[v] - exact));
  }
  const double mean = sum / sphere.num_vertices();
  std::cout << "sphere r=2: mean |error| " << mean << ", max " << worst << " (half circle 6.28)\n";
  // The heat method with t = h^2 is accurate to about h (here h ~ 0.1) at worst, much better on
  // average (Crane et al. 2013 report ~1% mean error on such meshes).
  EXPECT_LT(mean, 0.02 * M_PI * 2.0);
  EXPECT_LT(worst, 0.2);
  EXPECT_EQ((*d)[0], 0.0);
}

TEST(HeatGeodesicTest, RejectsBadInputAndLeavesOtherComponentsUnreachable) {
  mesh::TriMesh empty;
  empty.name = "nothing";
  EXPECT_EQ(HeatGeodesicDistance(empty, 0).status().code(), absl::StatusCode::kInvalidArgument);
  mesh::TriMesh two = geometry::MakeSubdividedIcosphere(1, 1.0);
  const int n = two.num_vertices();
  mesh::TriMesh other = geometry::MakeSubdividedIcosphere(1, 1.0);
  two.positions.conservativeResize(2 * n, 3);
  two.positions.bottomRows(n) = other.positions.rowwise() + Eigen::RowVector3d(5, 0, 0);
  const int f = two.num_faces();
  two.faces.conservativeResize(2 * f, 3);
  two.faces.bottomRows(f) = other.faces.array() + n;
  EXPECT_EQ(HeatGeodesicDistance(two, -1).status().code(), absl::StatusCode::kInvalidArgument);
  const auto d = HeatGeodesicDistance(two, 0);
  ASSERT_TRUE(d.ok()) << d.status();
  EXPECT_TRUE(std::isfinite((*d)[n - 1]));
  EXPECT_TRUE(std::isinf((*d)[n]));
}

TEST(MorseSegmentationTest, RejectsAShapeWithoutLimbs) {
  mesh::TriMesh sphere = geometry::MakeSubdividedIcosphere(3, 100.0);
  sphere.name = "ball";
  const auto seg = SegmentBodyByMorse(sphere);
  ASSERT_FALSE(seg.ok());
  EXPECT_EQ(seg.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(seg.status().message(), HasSubstr("ball"));
  EXPECT_THAT(seg.status().message(), HasSubstr("limbs"));
}

TEST(BodyUnitsTest, TellsMetresFromMillimetres) {
  mesh::TriMesh tube = geometry::MakeTube(8, 4, 0.1, 1.7);
  EXPECT_EQ(*DetectBodyUnits(tube), BodyUnits::kMetres);
  tube.positions *= 1000.0;
  EXPECT_EQ(*DetectBodyUnits(tube), BodyUnits::kMillimetres);
  tube.positions /= 10.0;  // centimetres: neither
  tube.name = "cm_body";
  const auto units = DetectBodyUnits(tube);
  ASSERT_FALSE(units.ok());
  EXPECT_THAT(units.status().message(), HasSubstr("cm_body"));
}

TEST(MorseSegmentationTest, AgreesWithTheSkeletonOnMakeHuman) {
  TRYON_REQUIRE_DATA("makehuman/base.obj");
  const body::BodyTemplate* mh = testing::SharedMakeHumanTemplate();
  ASSERT_NE(mh, nullptr);
  const auto by_weights = SegmentBodyBySkinWeights(mh->mesh, mh->skeleton, mh->weights);
  ASSERT_TRUE(by_weights.ok()) << by_weights.status();
  const auto start = std::chrono::steady_clock::now();
  const auto by_morse = SegmentBodyByMorse(mh->mesh);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_TRUE(by_morse.ok()) << by_morse.status();
  int agree = 0;
  Eigen::Matrix<int, kNumBodyParts, kNumBodyParts> confusion =
      Eigen::Matrix<int, kNumBodyParts, kNumBodyParts>::Zero();
  for (int v = 0; v < mh->mesh.num_vertices(); ++v) {
    agree += by_weights->vertex_part[v] == by_morse->vertex_part[v];
    ++confusion(by_weights->vertex_part[v], by_morse->vertex_part[v]);
  }
  const double ratio = static_cast<double>(agree) / mh->mesh.num_vertices();
  std::cout << "MakeHuman: Morse vs skin-weight segmentation agree on " << 100 * ratio << "% of "
            << mh->mesh.num_vertices() << " vertices (" << seconds << " s); levels neck "
            << by_morse->neck_level << " armpit " << by_morse->armpit_level << " crotch "
            << by_morse->crotch_level
            << " mm\nconfusion (rows skin weights, cols Morse; head torso LA RA LL RL):\n"
            << confusion << "\n";
  // The two disagree only in bands around the cuts: the Morse cuts are geodesic iso-contours
  // (a level ring round the shoulder and the thigh top), the skin-weight cuts follow the bones'
  // influence. A band of ~3 cm at each of the five cuts is ~10% of the vertices.
  EXPECT_GE(ratio, 0.85);
  for (int p = 0; p < kNumBodyParts; ++p) {
    EXPECT_EQ(PiecesOf(mh->mesh, *by_morse, static_cast<BodyPart>(p)), 1)
        << BodyPartName(static_cast<BodyPart>(p));
  }
}

TEST(MorseSegmentationTest, SegmentsTheSmplTemplateInOnePiecePerPart) {
  TRYON_REQUIRE_DATA("garments/pattern_generator/bodies/f_smpl_template.obj");
  auto smpl =
      mesh::ReadObj(testing::DataPath("garments/pattern_generator/bodies/f_smpl_template.obj"));
  ASSERT_TRUE(smpl.ok()) << smpl.status();
  EXPECT_EQ(*DetectBodyUnits(*smpl), BodyUnits::kMetres);  // stored in metres, used as is
  const auto seg = SegmentBodyByMorse(*smpl);
  ASSERT_TRUE(seg.ok()) << seg.status();
  Eigen::Vector3d centroid[kNumBodyParts];
  for (int p = 0; p < kNumBodyParts; ++p) {
    const BodyPart part = static_cast<BodyPart>(p);
    EXPECT_EQ(PiecesOf(*smpl, *seg, part), 1) << BodyPartName(part);
    centroid[p].setZero();
    int count = 0;
    for (int v = 0; v < smpl->num_vertices(); ++v) {
      if (seg->part(v) != part) continue;
      centroid[p] += smpl->positions.row(v).transpose();
      ++count;
    }
    ASSERT_GT(count, 100) << BodyPartName(part);
    centroid[p] /= count;
    std::cout << "SMPL " << BodyPartName(part) << ": " << count << " vertices, centroid "
              << centroid[p].transpose() << "\n";
  }
  const auto c = [&](BodyPart p) { return centroid[static_cast<int>(p)]; };
  // T-pose, Y up, facing +Z: the arms stretch out sideways (left +X) above the legs, the legs
  // hang below the torso, the head is highest.
  EXPECT_GT(c(BodyPart::kLeftArm).x(), c(BodyPart::kTorso).x() + 0.3);
  EXPECT_LT(c(BodyPart::kRightArm).x(), c(BodyPart::kTorso).x() - 0.3);
  EXPECT_GT(c(BodyPart::kLeftLeg).x(), c(BodyPart::kTorso).x());
  EXPECT_LT(c(BodyPart::kRightLeg).x(), c(BodyPart::kTorso).x());
  EXPECT_LT(c(BodyPart::kLeftLeg).y(), c(BodyPart::kTorso).y() - 0.4);
  EXPECT_LT(c(BodyPart::kRightLeg).y(), c(BodyPart::kTorso).y() - 0.4);
  EXPECT_GT(c(BodyPart::kHead).y(), c(BodyPart::kTorso).y() + 0.3);
  EXPECT_GT(c(BodyPart::kLeftArm).y(), c(BodyPart::kLeftLeg).y() + 0.5);
}

}  // namespace
}  // namespace tryon::fitting
