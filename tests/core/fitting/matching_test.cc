#include <cmath>
#include <iostream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/body/morph_target.h"
#include "core/fitting/body_matching.h"
#include "core/geometry/primitives.h"
#include "tests/shared_data_fixtures.h"
#include "tests/test_data.h"

namespace tryon::fitting {
namespace {

using ::testing::HasSubstr;

// A tube standing for one limb: every vertex in the left arm, the Morse function its height.
BodySegmentation LimbSegmentation(const mesh::TriMesh& tube) {
  BodySegmentation seg;
  seg.vertex_part.assign(tube.num_vertices(), static_cast<uint8_t>(BodyPart::kLeftArm));
  seg.morse = tube.positions.col(1);
  return seg;
}

mesh::TriMesh Tube(int around, int along, double radius, double length) {
  mesh::TriMesh tube = geometry::MakeTube(around, along, radius, length);
  tube.positions.col(1).array() += 100.0;  // height ~1 m: millimetres
  tube.positions.col(1) *= 1.0;
  tube.name = "tube";
  return tube;
}

TEST(BodyMatchingTest, SharedTopologyIsTheVertexCorrespondence) {
  const mesh::TriMesh a = Tube(16, 10, 50, 800);
  mesh::TriMesh b = a;
  b.positions *= 1.1;
  const auto match = MatchBodies(a, LimbSegmentation(a), b, LimbSegmentation(b));
  ASSERT_TRUE(match.ok()) << match.status();
  EXPECT_TRUE(match->shared_topology);
  EXPECT_EQ(match->image, b.positions);
  EXPECT_TRUE(SharesTopology(a, b));
}

// Reference and target tubes of other radius, length and resolution (other topology): a vertex at
// height y and angle t lands at height y (size-preserving) or y * L_T / L_R (design-preserving),
// angle t, on the target's surface.
TEST(BodyMatchingTest, CylindricalCoordinatesAcrossTopologies) {
  const double length_ref = 800, length_target = 1000, radius_target = 60;
  const mesh::TriMesh ref = Tube(24, 16, 50, length_ref);
  const mesh::TriMesh target = Tube(40, 50, radius_target, length_target);
  ASSERT_FALSE(SharesTopology(ref, target));
  for (const int sweeps : {0, 50, -1})
    for (MatchMode mode : {MatchMode::kSizePreserving, MatchMode::kDesignPreserving}) {
      // sweeps -1: the default smoothing, then the registration (body_registration.h).
      BodyMatchingOptions options;
      options.mode = mode;
      options.register_bodies = sweeps < 0;
      if (sweeps >= 0) options.smoothing_iterations = sweeps;
      const auto match =
          MatchBodies(ref, LimbSegmentation(ref), target, LimbSegmentation(target), options);
      ASSERT_TRUE(match.ok()) << match.status();
      EXPECT_FALSE(match->shared_topology);
      double worst = 0;
      int trusted = 0;
      for (int v = 0; v < ref.num_vertices(); ++v) {
        const Eigen::Vector3d p = ref.positions.row(v);
        const double y = p.y() - 100.0;
        const double expected_y =
            100.0 + (mode == MatchMode::kSizePreserving ? y : y * length_target / length_ref);
        const Eigen::Vector3d radial = Eigen::Vector3d(p.x(), 0, p.z()).normalized();
        const Eigen::Vector3d expected = radius_target * radial + Eigen::Vector3d(0, expected_y, 0);
        worst = std::max(worst, (match->image.row(v).transpose() - expected).norm());
        trusted += match->trusted[v];
      }
      std::cout << (mode == MatchMode::kSizePreserving ? "size" : "design") << "-preserving, "
                << sweeps << " sweeps, tube match: max error " << worst << " mm, trusted "
                << trusted << " / " << ref.num_vertices() << "\n";
      // The target is a 40-gon: its chord sags radius (1 - cos(pi / 40)) = 0.18 mm below the
      // circle, and snapping to it moves a point by up to that; 0.5 mm leaves room for rounding.
      // Smoothing the displacements (radial, so not harmonic on the tube) and snapping back costs
      // up to 0.7 mm more (measured). The registration's bending term expects each ring to turn
      // and scale uniformly; the size-preserving match grows the tube's girth by 20% and not its
      // length, which it can only follow to within 3.9 mm at the tube's cut ends (measured; 1.2
      // mm design-preserving): 5 mm, a tenth of the radius.
      EXPECT_LT(worst, sweeps == 0 ? 0.5 : sweeps > 0 ? 1.0 : 5.0);
      EXPECT_EQ(trusted, ref.num_vertices());
    }
}

TEST(BodyMatchingTest, RejectsMixedUnitsAndMissingParts) {
  const mesh::TriMesh ref = Tube(16, 10, 50, 800);
  mesh::TriMesh metres = ref;
  metres.positions /= 1000.0;
  metres.name = "in_metres";
  const auto mixed = MatchBodies(ref, LimbSegmentation(ref), metres, LimbSegmentation(metres));
  ASSERT_FALSE(mixed.ok());
  EXPECT_THAT(mixed.status().message(), HasSubstr("in_metres"));
  mesh::TriMesh other = Tube(20, 12, 50, 800);
  BodySegmentation leg = LimbSegmentation(other);
  leg.vertex_part.assign(other.num_vertices(), static_cast<uint8_t>(BodyPart::kLeftLeg));
  const auto missing = MatchBodies(ref, LimbSegmentation(ref), other, leg);
  ASSERT_FALSE(missing.ok());
  EXPECT_THAT(missing.status().message(), HasSubstr("left_arm"));
}

// The parameterised match on two MakeHuman bodies of one topology, so the true correspondence is
// known: how far each reference vertex's image lands from its own vertex on the target.
TEST(BodyMatchingTest, ParameterisedMatchAgainstTheTrueCorrespondenceOnMakeHuman) {
  TRYON_REQUIRE_DATA("makehuman/targets/macrodetails/caucasian-female-young.target");
  const body::BodyTemplate* mh = testing::SharedMakeHumanTemplate();
  ASSERT_NE(mh, nullptr);
  auto morph = body::ReadMorphTarget(
      testing::DataPath("makehuman/targets/macrodetails/caucasian-female-young.target"));
  ASSERT_TRUE(morph.ok());
  mesh::Positions full = mesh::Positions::Zero(19158, 3);
  for (int v = 0; v < mh->mesh.num_vertices(); ++v) {
    full.row(mh->original_vertex_index[v]) = mh->mesh.positions.row(v);
  }
  ASSERT_TRUE(body::ApplyMorphTarget(*morph, 100.0, full).ok());  // dm offsets -> mm
  const mesh::TriMesh target = body::TemplateAtSourcePositions(*mh, full, "female");
  const auto ref_seg = SegmentBodyByMorse(mh->mesh);
  const auto target_seg = SegmentBodyByMorse(target);
  ASSERT_TRUE(ref_seg.ok()) << ref_seg.status();
  ASSERT_TRUE(target_seg.ok()) << target_seg.status();
  BodyMatchingOptions options;
  options.force_parameterised = true;
  for (MatchMode mode : {MatchMode::kSizePreserving, MatchMode::kDesignPreserving}) {
    options.mode = mode;
    const auto match = MatchBodies(mh->mesh, *ref_seg, target, *target_seg, options);
    ASSERT_TRUE(match.ok()) << match.status();
    double sum[kNumBodyParts] = {0}, all = 0;
    int count[kNumBodyParts] = {0}, trusted = 0;
    for (int v = 0; v < target.num_vertices(); ++v) {
      const double e = (match->image.row(v) - target.positions.row(v)).norm();
      sum[ref_seg->vertex_part[v]] += e;
      ++count[ref_seg->vertex_part[v]];
      all += e;
      trusted += match->trusted[v];
    }
    std::cout << (mode == MatchMode::kSizePreserving ? "size" : "design")
              << "-preserving match base -> female, mean |image - true vertex|: all "
              << all / target.num_vertices() << " mm";
    for (int p = 0; p < kNumBodyParts; ++p) {
      std::cout << ", " << BodyPartName(static_cast<BodyPart>(p)) << " " << sum[p] / count[p];
    }
    std::cout << "; trusted " << trusted << " / " << target.num_vertices() << "\n";
    // Measured (12 bands, 50 smoothing sweeps, the torso from the armpit line, registered):
    // design-preserving mean 10.2 mm (arms 3.2, legs 9.0, torso 15.4), size-preserving 14.7 mm
    // (legs 27.1: the female legs are shorter and the size-preserving map keeps lengths, so it
    // departs from the correspondence by design). Before the armpit origin and the registration:
    // 12.5 and 18.2 mm. The bounds (set then) stay, far below the ~60 mm a segment or left/right
    // mix-up gives.
    const bool design = mode == MatchMode::kDesignPreserving;
    EXPECT_LT(all / target.num_vertices(), design ? 16.0 : 23.0);
    if (design) {
      EXPECT_LT(
          sum[static_cast<int>(BodyPart::kLeftArm)] / count[static_cast<int>(BodyPart::kLeftArm)],
          6.0);
    }
  }
}

}  // namespace
}  // namespace tryon::fitting
