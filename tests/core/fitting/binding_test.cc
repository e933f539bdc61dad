#include <cmath>
#include <fstream>
#include <iostream>
#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/body/mhclo.h"
#include "core/body/morph_target.h"
#include "core/fitting/garment_binding.h"
#include "core/geometry/primitives.h"
#include "core/geometry/triangle_index.h"
#include "core/mesh/obj_io.h"
#include "tests/shared_data_fixtures.h"
#include "tests/test_data.h"

namespace tryon::fitting {
namespace {

TEST(GarmentBindingTest, ABoundVertexMovesRigidlyWithItsTriangle) {
  mesh::TriMesh body = geometry::MakeGrid(4, 4, 400, 400);
  body.name = "plate";
  BodySegmentation seg;
  seg.vertex_part.assign(body.num_vertices(), static_cast<uint8_t>(BodyPart::kTorso));
  mesh::TriMesh garment = geometry::MakeGrid(3, 3, 300, 300);
  garment.positions.rowwise() += Eigen::RowVector3d(50, 50, 12);  // 12 mm in front of the plate
  const auto binding = BindGarment(garment, body, seg);
  ASSERT_TRUE(binding.ok()) << binding.status();
  EXPECT_EQ(binding->normal_check_failures, 0);
  for (const Eigen::Vector3d& o : binding->offset) EXPECT_NEAR(o.z(), 12.0, 1e-9);
  const Eigen::Matrix3d r =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::RowVector3d t(10, -20, 30);
  const mesh::Positions moved = (body.positions * r.transpose()).rowwise() + t;
  const auto carried = ApplyBinding(*binding, body, moved);
  ASSERT_TRUE(carried.ok()) << carried.status();
  const mesh::Positions expected = (garment.positions * r.transpose()).rowwise() + t;
  EXPECT_LT((*carried - expected).cwiseAbs().maxCoeff(), 1e-9);
  // Unmoved body: the garment comes back exactly.
  const auto same = ApplyBinding(*binding, body, body.positions);
  EXPECT_LT((*same - garment.positions).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(GarmentBindingTest, NormalCheckSkipsTheTriangleFacingAway) {
  // Two parallel plates 20 mm apart, the far one facing away (-Z): a garment sheet between them
  // facing +Z is nearer the far plate but binds to the near one.
  mesh::TriMesh body = geometry::MakeGrid(2, 2, 100, 100);
  mesh::TriMesh back = body;
  back.positions.col(2).setConstant(20.0);
  back.faces.col(1).swap(back.faces.col(2));  // facing -Z
  const int n = body.num_vertices();
  body.positions.conservativeResize(2 * n, 3);
  body.positions.bottomRows(n) = back.positions;
  const int f = body.num_faces();
  body.faces.conservativeResize(2 * f, 3);
  body.faces.bottomRows(f) = back.faces.array() + n;
  body.name = "two_plates";
  BodySegmentation seg;
  seg.vertex_part.assign(body.num_vertices(), static_cast<uint8_t>(BodyPart::kTorso));
  mesh::TriMesh garment = geometry::MakeGrid(2, 2, 80, 80);
  garment.positions.rowwise() += Eigen::RowVector3d(10, 10, 15);
  BindingOptions options;
  options.orient_garment_normals = false;
  const auto binding = BindGarment(garment, body, seg, options);
  ASSERT_TRUE(binding.ok()) << binding.status();
  EXPECT_EQ(binding->normal_check_failures, garment.num_vertices());
  for (int v = 0; v < garment.num_vertices(); ++v) {
    EXPECT_LT(binding->face[v], f) << v;
    EXPECT_NEAR(binding->offset[v].z(), 15.0, 1e-9);
  }
}

TEST(GarmentTransferTest, RejectsBodiesInMetres) {
  mesh::TriMesh body = geometry::MakeTube(12, 8, 150, 1700);  // mm
  body.name = "tube_mm";
  mesh::TriMesh metres = body;
  metres.positions /= 1000.0;
  metres.name = "tube_m";
  BodySegmentation seg;
  seg.vertex_part.assign(body.num_vertices(), static_cast<uint8_t>(BodyPart::kTorso));
  mesh::TriMesh garment = geometry::MakeGrid(2, 2, 50, 50);
  garment.positions.rowwise() += Eigen::RowVector3d(-25, 800, 170);
  const auto out = TransferGarment(garment, body, seg, metres, seg);
  ASSERT_FALSE(out.ok());
  EXPECT_EQ(out.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(out.status().message(), ::testing::HasSubstr("tube_m"));
  EXPECT_THAT(out.status().message(), ::testing::HasSubstr("metres"));
  const auto same = TransferGarment(garment, body, seg, body, seg);
  ASSERT_TRUE(same.ok()) << same.status();
  EXPECT_LT((same->positions - garment.positions).cwiseAbs().maxCoeff(), 1e-9);
}

// ---- Real data: MakeHuman suits, reference answer = the .mhclo refit on the target body ----

struct Deviation {
  double mean = 0, max = 0;
  double valid_mean = 0, valid_max = 0;  // over the vertices marked valid
  int valid = 0;
  int worst = -1;
};

Deviation Compare(const TransferredGarment& got, const mesh::Positions& reference) {
  Deviation d;
  for (int v = 0; v < reference.rows(); ++v) {
    const double e = (got.positions.row(v) - reference.row(v)).norm();
    d.mean += e;
    if (e > d.max) d.worst = v;
    d.max = std::max(d.max, e);
    d.valid += got.valid[v];
    if (got.valid[v]) {
      d.valid_mean += e;
      d.valid_max = std::max(d.valid_max, e);
    }
  }
  d.mean /= reference.rows();
  d.valid_mean /= std::max(1, d.valid);
  return d;
}

class MakeHumanTransferTest : public ::testing::Test {
 protected:
  void SetUp() override {
    TRYON_REQUIRE_DATA("makehuman/clothes/female_casualsuit01/female_casualsuit01.mhclo");
    mh_ = testing::SharedMakeHumanTemplate();
    base_ = testing::SharedFullBase();
    ASSERT_NE(mh_, nullptr);
    ASSERT_NE(base_, nullptr);
    reference_ = body::TemplateAtSourcePositions(*mh_, base_->mm, "makehuman_base");
    auto seg = SegmentBodyBySkinWeights(reference_, mh_->skeleton, mh_->weights);
    ASSERT_TRUE(seg.ok()) << seg.status();
    reference_seg_ = *seg;
  }

  // Transfers `suit` from the base body onto `full_target` and compares with the mhclo refit.
  void Check(const std::string& suit, const mesh::Positions& full_target, const std::string& what,
             double mean_limit, double valid_max_limit, double max_limit,
             bool parameterised = false) {
    const auto garment = body::ReadMhcloGarment(
        testing::DataPath("makehuman/clothes/" + suit + "/" + suit + ".mhclo"));
    ASSERT_TRUE(garment.ok()) << garment.status();
    mesh::TriMesh on_base = garment->mesh;
    auto placed = body::RefitMhclo(garment->binding, base_->mm);
    ASSERT_TRUE(placed.ok());
    on_base.positions = *placed;
    const mesh::TriMesh target = body::TemplateAtSourcePositions(*mh_, full_target, what);
    TransferOptions options;
    BodySegmentation target_seg;
    if (parameterised) {
      options.matching.force_parameterised = true;
      auto ref_morse = SegmentBodyByMorse(reference_);
      auto target_morse = SegmentBodyByMorse(target);
      ASSERT_TRUE(ref_morse.ok()) << ref_morse.status();
      ASSERT_TRUE(target_morse.ok()) << target_morse.status();
      reference_seg_ = *ref_morse;
      target_seg = *target_morse;
    } else {
      auto seg = SegmentBodyBySkinWeights(target, mh_->skeleton, mh_->weights);
      ASSERT_TRUE(seg.ok());
      target_seg = *seg;
    }
    const auto got =
        TransferGarment(on_base, reference_, reference_seg_, target, target_seg, options);
    ASSERT_TRUE(got.ok()) << got.status();
    const auto expected = body::RefitMhclo(garment->binding, full_target);
    ASSERT_TRUE(expected.ok());
    const Deviation d = Compare(*got, *expected);
    Eigen::Vector3d scale_change;
    for (int axis = 0; axis < 3; ++axis) {
      const body::MhcloScale& sc = garment->binding.scales[axis];
      scale_change[axis] =
          std::abs(full_target(sc.vertex_a, axis) - full_target(sc.vertex_b, axis)) /
              std::abs(base_->mm(sc.vertex_a, axis) - base_->mm(sc.vertex_b, axis)) -
          1.0;
    }
    std::cout << "  mhclo offset scale change x/y/z " << scale_change.transpose()
              << ", garment-skin offset mean " << got->stats.mean_offset << " max "
              << got->stats.max_offset << " mm\n";
    std::cout << suit << " -> " << what << (parameterised ? " (parameterised match)" : "")
              << ": deviation from the mhclo refit mean " << d.mean << " mm, max " << d.max
              << " mm (valid vertices: mean " << d.valid_mean << ", max " << d.valid_max
              << "); worst vertex " << d.worst << " segment " << int(got->segment[d.worst])
              << " valid " << int(got->valid[d.worst]) << "; valid " << d.valid << " / "
              << got->positions.rows() << ", normal-check " << got->stats.normal_check_failures
              << ", border " << got->stats.border_vertices << "; bind "
              << got->stats.seconds_binding * 1e3 << " ms, match "
              << got->stats.seconds_matching * 1e3 << " ms\n";
    EXPECT_LT(d.mean, mean_limit);
    EXPECT_LT(d.valid_max, valid_max_limit);
    EXPECT_LT(d.max, max_limit);
  }

  mesh::Positions Morphed(const std::string& target_file, double weight) {
    auto target = body::ReadMorphTarget(testing::DataPath("makehuman/targets/" + target_file),
                                        base_->mm.rows());
    EXPECT_TRUE(target.ok()) << target.status();
    mesh::Positions out = base_->mm;
    EXPECT_TRUE(body::ApplyMorphTarget(*target, 100.0 * weight, out).ok());  // dm offsets -> mm
    return out;
  }

  const body::BodyTemplate* mh_ = nullptr;
  const testing::FullBase* base_ = nullptr;
  mesh::TriMesh reference_;
  BodySegmentation reference_seg_;
};

// Thresholds. The reference answer is another deformation model: the .mhclo binds the suit to
// the `helper-tights` layer (which the targets move a little differently from the skin) with
// offsets scaled per WORLD axis by the body's extents, while we bind to the skin with offsets in
// the triangle's frame kept at their length (size-preserving). So we ask for agreement on the
// scale of the suit's clearance over the skin (mean 5.4 mm female suit, 13 mm male suit; max 32
// and 45 mm): a mean deviation below that clearance and a worst valid vertex below the largest
// clearance; vertices flagged invalid (segment borders) are left to part 2.

TEST_F(MakeHumanTransferTest, SameBodyGivesTheGarmentBack) {
  Check("female_casualsuit01", base_->mm, "base", 1e-6, 1e-6, 1e-6);
}

// Whole-body gender macros (offset scales change 3-6%): measured mean 5.0 / 6.8 mm, valid max 32.
TEST_F(MakeHumanTransferTest, FemaleAndMaleMacroTargets) {
  Check("female_casualsuit01", Morphed("macrodetails/caucasian-female-young.target", 1.0), "female",
        8.0, 40.0, 45.0);
  Check("male_casualsuit02", Morphed("macrodetails/caucasian-male-young.target", 1.0), "male", 8.0,
        40.0, 45.0);
}

// Local measure targets: the two models agree closely away from the changed region (measured
// mean 0.4 / 0.3 mm, valid max 5.6 / 5.4 mm).
TEST_F(MakeHumanTransferTest, MeasureTargets) {
  Check("female_casualsuit01", Morphed("measure/measure-waist-circ-incr.target", 1.0), "waist+",
        1.0, 10.0, 15.0);
  Check("female_casualsuit01", Morphed("measure/measure-upperarm-length-incr.target", 1.0),
        "upperarm+", 1.0, 10.0, 15.0);
}

// A walk1.bvh frame posed by LBS (helpers skinned with their own weights): measured mean 1.8 mm,
// valid max 35 mm (the tights layer and the skin bend differently at hip and armpit), 58 mm at a
// border vertex.
TEST_F(MakeHumanTransferTest, WalkPoseByLinearBlendSkinning) {
  const mesh::Positions* posed = testing::SharedWalkPose();
  ASSERT_NE(posed, nullptr);
  Check("female_casualsuit01", *posed, "walk1", 3.0, 40.0, 70.0);
}

// The topology-independent path on the same pair (the bodies share topology but the match is
// forced through the Morse parameterisation): far weaker, the torso's band parameterisation is
// the weak point (matching_test measures the body match itself). Measured mean 16.35 mm, max 49.5.
TEST_F(MakeHumanTransferTest, FemaleMacroThroughTheParameterisedMatch) {
  Check("female_casualsuit01", Morphed("macrodetails/caucasian-female-young.target", 1.0), "female",
        25.0, 70.0, 70.0, /*parameterised=*/true);
}

// Other topology, other pose, other units: the female suit from the MakeHuman base (A-pose, mm)
// onto the SMPL template (T-pose, stored in metres and scaled by 1000 here: the fitting takes mm).
// No reference answer exists, so we check the garment lands on the body: its distance to the SMPL
// skin should stay on the scale of its clearance on the reference (mean 5.4 mm).
TEST_F(MakeHumanTransferTest, OntoTheSmplTemplateOfOtherTopologyAndPose) {
  TRYON_REQUIRE_DATA("garments/pattern_generator/bodies/f_smpl_template.obj");
  auto smpl =
      mesh::ReadObj(testing::DataPath("garments/pattern_generator/bodies/f_smpl_template.obj"));
  ASSERT_TRUE(smpl.ok()) << smpl.status();
  smpl->positions *= 1000.0;  // metres -> mm
  smpl->name = "smpl_mm";
  const auto garment = body::ReadMhcloGarment(
      testing::DataPath("makehuman/clothes/female_casualsuit01/female_casualsuit01.mhclo"));
  ASSERT_TRUE(garment.ok());
  mesh::TriMesh on_base = garment->mesh;
  on_base.positions = *body::RefitMhclo(garment->binding, base_->mm);
  const auto ref_seg = SegmentBodyByMorse(reference_);
  const auto smpl_seg = SegmentBodyByMorse(*smpl);
  ASSERT_TRUE(ref_seg.ok()) << ref_seg.status();
  ASSERT_TRUE(smpl_seg.ok()) << smpl_seg.status();
  const auto got = TransferGarment(on_base, reference_, *ref_seg, *smpl, *smpl_seg);
  ASSERT_TRUE(got.ok()) << got.status();
  EXPECT_FALSE(got->stats.shared_topology);
  const geometry::TriangleIndex skin(smpl->positions, smpl->faces);
  double sum = 0;
  int inside = 0, far = 0;
  for (int v = 0; v < got->positions.rows(); ++v) {
    const double d = skin.SignedDistance(got->positions.row(v).transpose());
    sum += std::abs(d);
    inside += d < 0;
    far += std::abs(d) > 50.0;
  }
  const int n = static_cast<int>(got->positions.rows());
  std::cout << "suit -> SMPL: mean |distance to skin| " << sum / n << " mm, inside " << inside
            << ", farther than 50 mm " << far << ", valid " << got->stats.num_valid << " / " << n
            << "; match " << got->stats.seconds_matching * 1e3 << " ms\n";
  // Measured: mean 5.2 mm, none farther than 50 mm, 29% inside (skin-tight suit; part 2 pushes
  // those out). A wrong limb or a left/right swap puts hundreds of vertices decimetres off; the
  // bounds allow twice the reference clearance on average and 1% strays.
  EXPECT_LT(sum / n, 11.0);
  EXPECT_LT(far, 0.01 * n);
}

}  // namespace
}  // namespace tryon::fitting
