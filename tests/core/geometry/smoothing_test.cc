#include "core/geometry/smoothing.h"

#include <cmath>
#include <iostream>
#include <random>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "core/geometry/primitives.h"

namespace tryon::geometry {
namespace {

double SignedVolume(const mesh::Positions& p, const mesh::Triangles& faces) {
  double volume = 0.0;
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const Eigen::Vector3d a = p.row(faces(f, 0));
    const Eigen::Vector3d b = p.row(faces(f, 1));
    const Eigen::Vector3d c = p.row(faces(f, 2));
    volume += a.dot(b.cross(c)) / 6.0;
  }
  return volume;
}

// RMS of |p| - radius over all vertices: how far the points are from the ideal sphere.
double RmsRadialError(const mesh::Positions& p, double radius) {
  return std::sqrt((p.rowwise().norm().array() - radius).square().mean());
}

mesh::TriMesh NoisySphere(double radius, double noise, unsigned seed) {
  mesh::TriMesh sphere = MakeSubdividedIcosphere(4, radius);  // 2562 vertices
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uniform(-noise, noise);
  for (int v = 0; v < sphere.num_vertices(); ++v) {
    sphere.positions.row(v) *= 1.0 + uniform(rng) / radius;
  }
  return sphere;
}

TEST(SmoothingTest, NoisySphereGetsCloserToTheSphere) {
  const double radius = 100.0;
  const mesh::TriMesh noisy = NoisySphere(radius, 2.0, 7);
  const double before = RmsRadialError(noisy.positions, radius);
  const double taubin = RmsRadialError(TaubinSmooth(noisy), radius);
  const double humphrey = RmsRadialError(HumphreySmooth(noisy), radius);
  std::cout << "sphere r=100, noise +-2: rms radial error before " << before << ", Taubin "
            << taubin << ", HC " << humphrey << "\n";
  // Uniform noise of +-2 has rms 1.15; both filters remove more than half of it with the default
  // 10 iterations (measured: Taubin 0.48, HC 0.41; Taubin's remainder includes a slight
  // inflation of the whole sphere).
  EXPECT_LT(taubin, 0.5 * before);
  EXPECT_LT(humphrey, 0.5 * before);
}

TEST(SmoothingTest, TaubinAndHumphreyShrinkFarLessThanLaplacian) {
  const double radius = 100.0;
  const mesh::TriMesh noisy = NoisySphere(radius, 2.0, 11);
  const double v0 = SignedVolume(noisy.positions, noisy.faces);
  auto shrinkage = [&](const mesh::Positions& p) {
    return 1.0 - SignedVolume(p, noisy.faces) / v0;
  };
  const double laplacian = shrinkage(LaplacianSmooth(noisy, {.iterations = 20, .lambda = 0.5}));
  const double taubin = shrinkage(TaubinSmooth(noisy, {.iterations = 20}));
  const double humphrey = shrinkage(HumphreySmooth(noisy, {.iterations = 20}));
  std::cout << "volume shrinkage after 20 iterations: Laplacian " << laplacian << ", Taubin "
            << taubin << ", HC " << humphrey << "\n";
  EXPECT_GT(laplacian, 0.005);
  EXPECT_LT(std::abs(taubin), 0.1 * laplacian);
  EXPECT_LT(std::abs(humphrey), 0.1 * laplacian);
}

// A tilted plane with in-plane noise: every filter and every boundary rule keeps it planar.
TEST(SmoothingTest, PlaneStaysAPlane) {
  mesh::TriMesh grid = MakeGrid(20, 15, 2.0, 1.5);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> jitter(-0.02, 0.02);
  for (int v = 0; v < grid.num_vertices(); ++v) {
    grid.positions(v, 0) += jitter(rng);
    grid.positions(v, 1) += jitter(rng);
  }
  const Eigen::Matrix3d rotation =
      (Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized())).toRotationMatrix();
  const Eigen::Vector3d normal = rotation.col(2);
  const Eigen::RowVector3d shift(5.0, -2.0, 1.0);
  grid.positions = (grid.positions * rotation.transpose()).rowwise() + shift;
  const double offset = shift.dot(normal.transpose());
  for (SmoothingBoundary boundary :
       {SmoothingBoundary::kAlongBoundary, SmoothingBoundary::kFixed, SmoothingBoundary::kFree}) {
    for (const mesh::Positions& p :
         {TaubinSmooth(grid, {.iterations = 20, .boundary = boundary}),
          HumphreySmooth(grid, {.iterations = 20, .boundary = boundary}),
          LaplacianSmooth(grid, {.iterations = 20, .boundary = boundary})}) {
      const double distance = ((p * normal).array() - offset).abs().maxCoeff();
      EXPECT_LT(distance, 1e-12) << "boundary rule " << static_cast<int>(boundary);
    }
  }
}

// On a regular grid every interior vertex already is the mean of its one-ring, so with fixed
// borders nothing moves; smoothing along the border moves only the four corners (they round off).
TEST(SmoothingTest, RegularGridIsAFixedPoint) {
  const mesh::TriMesh grid = MakeGrid(10, 8, 1.0, 0.8);
  for (const mesh::Positions& p : {TaubinSmooth(grid, {.boundary = SmoothingBoundary::kFixed}),
                                   HumphreySmooth(grid, {.boundary = SmoothingBoundary::kFixed})}) {
    EXPECT_LT((p - grid.positions).cwiseAbs().maxCoeff(), 1e-12);
  }
  const mesh::Positions along = LaplacianSmooth(grid, {.iterations = 1});
  int moved = 0;
  for (int v = 0; v < grid.num_vertices(); ++v) {
    moved += (along.row(v) - grid.positions.row(v)).norm() > 1e-12;
  }
  EXPECT_EQ(moved, 4);
}

// An open tube with radial noise: the border rings keep their plane (y) when smoothed along the
// border, stay exactly put when fixed, and are pulled towards the interior when free.
TEST(SmoothingTest, OpenBorderRules) {
  mesh::TriMesh tube = MakeTube(40, 20, 1.0, 2.0);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> noise(-0.03, 0.03);
  for (int v = 0; v < tube.num_vertices(); ++v) {
    const double scale = 1.0 + noise(rng);
    tube.positions(v, 0) *= scale;
    tube.positions(v, 2) *= scale;
  }
  const int ring = 40;
  const int last_ring = 20 * ring;
  auto border_y_error = [&](const mesh::Positions& p) {
    double error = 0.0;
    for (int k = 0; k < ring; ++k) {
      error = std::max(error, std::abs(p(k, 1) - 0.0));
      error = std::max(error, std::abs(p(last_ring + k, 1) - 2.0));
    }
    return error;
  };
  const mesh::Positions along = TaubinSmooth(tube, {.boundary = SmoothingBoundary::kAlongBoundary});
  const mesh::Positions fixed = HumphreySmooth(tube, {.boundary = SmoothingBoundary::kFixed});
  const mesh::Positions free = TaubinSmooth(tube, {.boundary = SmoothingBoundary::kFree});
  EXPECT_LT(border_y_error(along), 1e-12);
  EXPECT_LT(border_y_error(HumphreySmooth(tube)), 1e-12);
  EXPECT_LT((fixed.topRows(ring) - tube.positions.topRows(ring)).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_GT(border_y_error(free), 1e-3);
  // The border ring itself got smoother along the border: its radial noise went down (measured
  // 0.012 from 0.019: a 40-vertex curve keeps its lowest noise frequencies in Taubin's pass band).
  auto ring_radial_rms = [&](const mesh::Positions& p) {
    double sum = 0.0;
    for (int k = 0; k < ring; ++k) sum += std::pow(std::hypot(p(k, 0), p(k, 2)) - 1.0, 2);
    return std::sqrt(sum / ring);
  };
  EXPECT_LT(ring_radial_rms(along), 0.8 * ring_radial_rms(tube.positions));
}

TEST(SmoothingTest, IsolatedVerticesNeverMove) {
  mesh::TriMesh sphere = NoisySphere(1.0, 0.01, 1);
  sphere.positions.conservativeResize(sphere.num_vertices() + 1, 3);
  sphere.positions.row(sphere.num_vertices() - 1) << 3.0, 4.0, 5.0;
  for (const mesh::Positions& p :
       {TaubinSmooth(sphere), HumphreySmooth(sphere), LaplacianSmooth(sphere)}) {
    EXPECT_EQ(p.row(p.rows() - 1), Eigen::RowVector3d(3.0, 4.0, 5.0));
  }
}

}  // namespace
}  // namespace tryon::geometry
