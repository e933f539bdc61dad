#include <cmath>
#include <iostream>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/fitting/body_registration.h"
#include "core/geometry/primitives.h"
#include "core/geometry/triangle_index.h"

namespace tryon::fitting {
namespace {

using ::testing::HasSubstr;

BodySegmentation AllTorso(const mesh::TriMesh& m) {
  BodySegmentation seg;
  seg.vertex_part.assign(m.num_vertices(), static_cast<uint8_t>(BodyPart::kTorso));
  return seg;
}

double RmsDistance(const mesh::Positions& a, const mesh::Positions& b) {
  return std::sqrt((a - b).rowwise().squaredNorm().mean());
}

// An ellipsoid (no rotational symmetry that would let the correspondence slide freely) as the
// reference; the target is the same ellipsoid turned by 40 degrees, moved and scaled by 1.1,
// another rigid-plus-scale pose, so the true image of every vertex is known. The rough
// correspondence is that image plus 5 mm of independent noise per vertex and coordinate: the
// vertex-by-vertex jitter the parameterised matching leaves.
TEST(BodyRegistrationTest, RemovesTheJitterOfARoughCorrespondence) {
  mesh::TriMesh reference = geometry::MakeSubdividedIcosphere(3, 1.0);
  reference.positions.col(0) *= 150.0;
  reference.positions.col(1) *= 300.0;
  reference.positions.col(2) *= 100.0;
  reference.name = "ellipsoid";
  const Eigen::Matrix3d turn =
      Eigen::AngleAxisd(40.0 * M_PI / 180.0, Eigen::Vector3d(1, 2, 0.5).normalized())
          .toRotationMatrix();
  const Eigen::RowVector3d shift(30, -50, 200);
  mesh::TriMesh target = reference;
  target.name = "turned";
  target.positions = ((1.1 * reference.positions) * turn.transpose()).rowwise() + shift;
  const mesh::Positions truth = target.positions;
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 5.0);
  mesh::Positions rough = truth;
  for (int i = 0; i < rough.rows(); ++i) {
    for (int k = 0; k < 3; ++k) rough(i, k) += noise(rng);
  }
  BodyRegistrationOptions options;
  const auto registered =
      RegisterBody(reference, AllTorso(reference), target, AllTorso(target), rough, {}, options);
  ASSERT_TRUE(registered.ok()) << registered.status();
  const double before = RmsDistance(rough, truth);
  const double after = RmsDistance(registered->positions, truth);
  std::cout << "ellipsoid, 5 mm jitter: rms error " << before << " -> " << after
            << " mm; distance to the surface";
  for (double d : registered->mean_distance) std::cout << " " << d;
  std::cout << "\n";
  // The noise is 8.6 mm rms in 3D. Smoothing over ~6 rings averages ~100 independent samples
  // (a tenth of the noise) and the closest points remove the normal part; the turned and scaled
  // Laplacian coordinates follow the 40-degree turn and the 1.1 scale without cost. Measured
  // 0.87 mm: the bound, 1.5 mm, is a sixth of the input error and a tenth of the ~20 mm edge.
  EXPECT_LT(after, 1.5);
  // On the surface: 0.01 mm on average (measured), bound 0.1 mm.
  EXPECT_LT(registered->mean_distance.back(), 0.1);
  EXPECT_EQ(registered->rejected, 0);
  // One factorisation per smoothness level, every closest-point iteration a solve.
  EXPECT_EQ(registered->factorizations, options.levels);
}

TEST(BodyRegistrationTest, AnExactCorrespondenceStaysPut) {
  mesh::TriMesh reference = geometry::MakeTube(24, 12, 50, 600);
  reference.name = "tube";
  mesh::TriMesh target = reference;
  target.positions *= 1.2;
  const auto registered =
      RegisterBody(reference, AllTorso(reference), target, AllTorso(target), target.positions, {});
  ASSERT_TRUE(registered.ok()) << registered.status();
  const double error = RmsDistance(registered->positions, target.positions);
  std::cout << "tube scaled by 1.2, exact correspondence: rms error " << error << " mm\n";
  // The bending term scales each ring's Laplacian coordinate by the ring's growth, so a uniform
  // scale costs nothing and the exact correspondence is a fixed point (2e-10 mm measured).
  EXPECT_LT(error, 1e-6);
}

TEST(BodyRegistrationTest, RejectsSizesThatDoNotFit) {
  const mesh::TriMesh body = geometry::MakeSubdividedIcosphere(1, 100.0);
  const BodySegmentation seg = AllTorso(body);
  mesh::Positions wrong(3, 3);
  wrong.setZero();
  auto out = RegisterBody(body, seg, body, seg, wrong, {});
  ASSERT_FALSE(out.ok());
  EXPECT_EQ(out.status().code(), absl::StatusCode::kInvalidArgument);
  out = RegisterBody(body, seg, body, seg, body.positions, std::vector<uint8_t>(2, 1));
  ASSERT_FALSE(out.ok());
  BodyRegistrationOptions bad;
  bad.levels = 0;
  out = RegisterBody(body, seg, body, seg, body.positions, {}, bad);
  ASSERT_FALSE(out.ok());
  EXPECT_THAT(out.status().message(), HasSubstr("levels"));
}

}  // namespace
}  // namespace tryon::fitting
