// The pattern-driven transfer job on real garments: the two Korosteleva 2021 tees (one template,
// two designs: tee B is longer, with shorter, higher sleeves and twice the triangles). A posed
// and wrinkled tee A is made by a semantic deformation (core/pattern/synthetic_pose.h); the same
// deformation applied to tee B is the ground truth that the transfer A -> B must reproduce.

#include <algorithm>
#include <cstdio>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include "core/geometry/subdivision.h"
#include "core/geometry/triangle_index.h"
#include "core/jobs/transfer_job.h"
#include "core/pattern/synthetic_pose.h"
#include "tests/shared_data_fixtures.h"
#include "tests/test_data.h"

namespace tryon::jobs {
namespace {

using testing::kTeeA;
using testing::kTeeB;
using testing::kTeesDir;
using testing::SharedTee;

MeshPtr Share(const mesh::TriMesh& m) { return std::make_shared<const mesh::TriMesh>(m); }

// The default synthetic pose: sleeves bent 35 degrees, a 15 degree turn, folds of 2% of the
// panel width (about 8 mm on the tees' fronts).
MeshPtr Posed(const mesh::TriMesh& m, const pattern::SyntheticPoseOptions& options = {}) {
  auto positions = pattern::SyntheticGarmentPose(m, options);
  EXPECT_TRUE(positions.ok()) << positions.status();
  auto posed = std::make_shared<mesh::TriMesh>(m);
  posed->name = m.name + "_posed";
  if (positions.ok()) posed->positions = *std::move(positions);
  return posed;
}

// The pattern-mode job on one pose. The ground truths deform the garments as given, so the
// references are not smoothed here (smoothing would move the result by the smoothing's own
// ~1 mm and blur the comparison).
absl::StatusOr<TransferJobOutput> PatternTransfer(const mesh::TriMesh& source,
                                                  const mesh::TriMesh& target, MeshPtr pose,
                                                  RecordingObserver* observer) {
  TransferJobInput input;
  input.references.source_reference = Share(source);
  input.references.target = Share(target);
  input.source_deformed = {std::move(pose)};
  TransferJobOptions options;
  options.mode = TransferMode::kPattern;
  options.smoothing = Smoothing::kNone;
  StageRunner runner(*observer, NeverCancelled());
  return RunTransferJob(input, options, {}, runner);
}

double Quality(const TransferJobOutput& out, const std::string& key) {
  for (const auto& [k, v] : out.quality)
    if (k == key) return v;
  ADD_FAILURE() << "no quality figure " << key;
  return 0;
}

double Percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(q * (v.size() - 1))];
}

TEST(PatternTransferJobTest, TeeAPoseAndWrinklesArriveOnTeeB) {
  TRYON_REQUIRE_DATA(kTeesDir);
  const mesh::TriMesh& a = *SharedTee(kTeeA);
  const mesh::TriMesh& b = *SharedTee(kTeeB);
  const MeshPtr truth = Posed(b);

  RecordingObserver observer;
  auto out = PatternTransfer(a, b, Posed(a), &observer);
  ASSERT_TRUE(out.ok()) << out.status();
  ASSERT_EQ(out->results.size(), 1u);
  const mesh::Positions& got = out->results[0].positions;
  ASSERT_EQ(got.rows(), b.num_vertices());

  std::vector<double> error(b.num_vertices()), motion(b.num_vertices());
  for (int v = 0; v < b.num_vertices(); ++v) {
    error[v] = (got.row(v) - truth->positions.row(v)).norm();
    motion[v] = (truth->positions.row(v) - b.positions.row(v)).norm();
  }
  const double mean_motion = [&] {
    double s = 0;
    for (double m : motion) s += m;
    return s / motion.size();
  }();
  double mean_error = 0;
  for (double e : error) mean_error += e;
  mean_error /= error.size();
  const double p95 = Percentile(error, 0.95);
  const double same_label = Quality(*out, "same_label_share");
  std::printf(
      "tee A -> tee B: mean motion %.2f cm; error mean %.2f cm (%.1f%%), p95 %.2f cm (%.1f%%), "
      "max %.2f cm; same-label triangles %.2f%%; icp residual %.3f cm\n",
      mean_motion, mean_error, 100 * mean_error / mean_motion, p95, 100 * p95 / mean_motion,
      *std::max_element(error.begin(), error.end()), 100 * same_label,
      Quality(*out, "icp_residual"));
  // The do-nothing result (the target unposed) errs by the motion itself: mean 100%, p95 this.
  const double unchanged_p95 = Percentile(motion, 0.95);
  std::printf("  the target left unposed: error mean 100%%, p95 %.1f%% of the mean motion\n",
              100 * unchanged_p95 / mean_motion);
  for (const StageReport& r : observer.reports)
    std::printf("  %-16s %8.1f ms\n", r.name.c_str(), r.wall_ms);
  // Sleeve direction: root-to-cuff axis of B's left sleeve (x > 0) in the result vs the truth.
  auto sleeve_axis = [&](const mesh::Positions& p) {
    Eigen::Vector3d root = Eigen::Vector3d::Zero(), cuff = Eigen::Vector3d::Zero();
    double lo = 1e30, hi = -1e30;
    for (int v = 0; v < b.num_vertices(); ++v)
      if (b.positions(v, 0) > 22)
        lo = std::min(lo, b.positions(v, 0)), hi = std::max(hi, b.positions(v, 0));
    int nr = 0, nc = 0;
    for (int v = 0; v < b.num_vertices(); ++v) {
      const double x = b.positions(v, 0);
      if (x > lo && x < lo + 0.15 * (hi - lo)) root += p.row(v).transpose(), ++nr;
      if (x > hi - 0.15 * (hi - lo)) cuff += p.row(v).transpose(), ++nc;
    }
    return Eigen::Vector3d((cuff / nc - root / nr).normalized());
  };
  const double sleeve_angle_error =
      std::acos(std::clamp(sleeve_axis(got).dot(sleeve_axis(truth->positions)), -1.0, 1.0)) * 180 /
      3.14159265358979;
  const double sleeve_bend =
      std::acos(
          std::clamp(sleeve_axis(b.positions).dot(sleeve_axis(truth->positions)), -1.0, 1.0)) *
      180 / 3.14159265358979;
  std::printf("  sleeve axis: truth turns %.1f deg, result off by %.1f deg\n", sleeve_bend,
              sleeve_angle_error);
  // The bound: the panels land on their counterparts. The figure is measured on the ICP
  // result without consulting labels (see correspondence_stages.h); the misses are triangles
  // along seams, where the two designs' seams differ by up to a triangle. Measured 98.0%.
  EXPECT_GE(same_label, 0.98);
  // What a transfer of local deformation gradients can reproduce exactly is reproduced: the
  // sleeves end up pointing where the truth points (measured 0.3 degrees off)...
  EXPECT_LT(sleeve_angle_error, 2.0);
  // ...but the truth is not itself a gradient-preserving map between two different designs: it
  // hinges each sleeve about its own garment's shoulder with an ease over half the sleeve, whose
  // shear differs on tee B's shorter, higher sleeve, and tee B's A-line skirt has no counterpart
  // on tee A. So the vertex error is bounded at about 1.3x what was measured (mean 32%, p95
  // 96% of the mean motion), to catch regressions rather than to claim exactness; the exact
  // cases are the remeshed tee below and the rigid turn. The target left unposed scores 100% mean
  // and 278% p95, and its sleeves are 41.2 degrees off the truth's, so each bound fails it.
  EXPECT_LT(mean_error, 0.40 * mean_motion);
  EXPECT_LT(p95, 1.25 * mean_motion);
}

}  // namespace
}  // namespace tryon::jobs

namespace tryon::jobs {
namespace {

// Two-sided distance between surfaces, sampled at the vertices: max over a's vertices of the
// distance to b's surface and the reverse.
double VertexHausdorff(const mesh::TriMesh& a, const mesh::TriMesh& b, double* mean_ab) {
  const geometry::TriangleIndex ia(a.positions, a.faces), ib(b.positions, b.faces);
  double worst = 0, sum = 0;
  for (int v = 0; v < a.num_vertices(); ++v) {
    const double d = std::sqrt(ib.Closest(a.positions.row(v).transpose()).squared_distance);
    worst = std::max(worst, d);
    sum += d;
  }
  for (int v = 0; v < b.num_vertices(); ++v)
    worst = std::max(worst, std::sqrt(ia.Closest(b.positions.row(v).transpose()).squared_distance));
  *mean_ab = sum / a.num_vertices();
  return worst;
}

TEST(PatternTransferJobTest, RemeshedTeeAGivesBackThePosedTee) {
  TRYON_REQUIRE_DATA(kTeesDir);
  const mesh::TriMesh& a = *SharedTee(kTeeA);
  mesh::TriMesh remeshed = geometry::SubdivideMidpoint(a);
  remeshed.name = "tee_A_subdivided";
  const MeshPtr posed = Posed(a);

  RecordingObserver observer;
  auto out = PatternTransfer(a, remeshed, posed, &observer);
  ASSERT_TRUE(out.ok()) << out.status();
  mesh::TriMesh result = remeshed;
  result.positions = out->results[0].positions;
  double mean = 0;
  const double hausdorff = VertexHausdorff(result, *posed, &mean);
  double motion = (posed->positions - a.positions).rowwise().norm().mean();
  std::printf(
      "tee A -> tee A subdivided: mean motion %.2f cm; distance to the posed tee mean %.3f cm, "
      "Hausdorff %.3f cm\n",
      motion, mean, hausdorff);
  // The same surface triangulated twice as finely: the transfer must give the posed tee back. The
  // only difference left is that a per-triangle gradient cannot follow the bend inside one
  // coarse triangle (measured: mean 0.02 mm, Hausdorff 0.37 mm of 74 mm mean motion), so 1% and
  // 5% of the motion leave room for numerics without letting a real error through.
  EXPECT_LT(mean, 0.01 * motion);
  EXPECT_LT(hausdorff, 0.05 * motion);
}

}  // namespace
}  // namespace tryon::jobs
