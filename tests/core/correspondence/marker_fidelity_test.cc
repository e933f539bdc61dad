// Marker-mode transfer between bodies of different shape and triangulation (tests/core/
// correspondence/body_pair.h: female 14k -> heavier male 10k triangles, 55 markers, five poses),
// held to a plain reimplementation of Sumner & Popovic's correspondence phase
// (reference_correspondence.h) on the same data. Both correspondences go through the same triangle
// matching and transfer, so the difference between their errors is the correspondence phase's.
// The truth is the target posed by its own skinning; errors are reported per pose in % of the
// target's bounding-box diagonal (the measure of Sumner's cat -> lion figures) and per body part
// relative to that part's motion.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <vector>

#include <gtest/gtest.h>

#include "core/correspondence/correspondence_transfer.h"
#include "core/correspondence/nonrigid_icp.h"
#include "core/correspondence/triangle_correspondence.h"
#include "tests/core/correspondence/body_pair.h"
#include "tests/core/correspondence/reference_correspondence.h"
#include "tests/independent_measures.h"
#include "tests/test_data.h"

namespace tryon::correspondence {
namespace {

using testing::BodyPart;
using testing::kNumBodyParts;
using testing::PosedBodyPair;

struct Score {
  double mean_percent = 0;                 // over poses, % of the diagonal
  double mean_shape_percent = 0;           // likewise, each pose's mean offset removed
  std::vector<double> pose_percent;        // per pose
  std::vector<double> shape_percent;       // per pose, the mean offset removed
  double part_mean[kNumBodyParts] = {};    // mm, over poses
  double part_p95[kNumBodyParts] = {};     // mm, over poses
  double part_motion[kNumBodyParts] = {};  // mm, the truth's mean motion
  int unmatched_target_faces = 0;
  double mean_distance_to_target = 0;  // of the deformed source (mm)
};

// The transfer through `deformed` (the source reference laid onto the target) scored on every pose.
Score Evaluate(const PosedBodyPair& pair, const mesh::Positions& deformed_positions) {
  Score score;
  mesh::TriMesh deformed = pair.source;
  deformed.positions = deformed_positions;
  const testing::SurfaceProbe target_surface(pair.target.positions, pair.target.faces);
  score.mean_distance_to_target =
      testing::MeasureAgainstSurface(deformed_positions, target_surface).mean;
  absl::StatusOr<TriangleCorrespondence> pairs = BuildTriangleCorrespondence(deformed, pair.target);
  EXPECT_TRUE(pairs.ok()) << pairs.status();
  if (!pairs.ok()) return score;
  score.unmatched_target_faces = pairs->unmatched_target_faces;
  auto transfer = CorrespondenceTransfer::Prepare(pair.target, pair.source.faces,
                                                  pair.source.num_vertices(), *pairs);
  EXPECT_TRUE(transfer.ok()) << transfer.status();
  if (!transfer.ok()) return score;
  std::vector<double> part_errors[kNumBodyParts], part_motions[kNumBodyParts];
  for (size_t p = 0; p < pair.source_poses.size(); ++p) {
    absl::StatusOr<mesh::Positions> out =
        (*transfer)->Apply(pair.source.positions, pair.source_poses[p]);
    EXPECT_TRUE(out.ok()) << out.status();
    if (!out.ok()) return score;
    const Eigen::VectorXd error = (*out - pair.target_poses[p]).rowwise().norm();
    // The shape alone: the error left after removing the result's mean offset from the truth
    // (the transfer places the result by the semantic mean motion, linear blend skinning by its
    // root; the two differ by ~1 cm on this pair).
    const mesh::Positions difference = *out - pair.target_poses[p];
    const Eigen::RowVector3d offset = difference.colwise().mean();
    score.shape_percent.push_back(100.0 * (difference.rowwise() - offset).rowwise().norm().mean() /
                                  pair.target_diagonal);
    const Eigen::VectorXd motion = (pair.target_poses[p] - pair.target.positions).rowwise().norm();
    score.pose_percent.push_back(100.0 * error.mean() / pair.target_diagonal);
    for (int v = 0; v < pair.target.num_vertices(); ++v) {
      const int part = static_cast<int>(pair.target_part[v]);
      part_errors[part].push_back(error[v]);
      part_motions[part].push_back(motion[v]);
    }
  }
  score.mean_percent = testing::Mean(score.pose_percent);
  score.mean_shape_percent = testing::Mean(score.shape_percent);
  for (int part = 0; part < kNumBodyParts; ++part) {
    score.part_mean[part] = testing::Mean(part_errors[part]);
    score.part_p95[part] = testing::Quantile(part_errors[part], 0.95);
    score.part_motion[part] = testing::Mean(part_motions[part]);
  }
  return score;
}

void Print(const char* name, const Score& s) {
  std::cout << std::fixed << std::setprecision(3) << name << ": mean " << s.mean_percent
            << "% of the diagonal (poses";
  for (double p : s.pose_percent) std::cout << " " << p;
  std::cout << "), shape alone " << s.mean_shape_percent << "%; deformed source "
            << s.mean_distance_to_target << " mm from the target, " << s.unmatched_target_faces
            << " target faces unmatched\n";
  for (int part = 0; part < kNumBodyParts; ++part) {
    std::cout << "    " << testing::BodyPartName(static_cast<BodyPart>(part)) << ": mean "
              << s.part_mean[part] << " mm, p95 " << s.part_p95[part] << " mm, motion "
              << s.part_motion[part] << " mm\n";
  }
}

TEST(MarkerFidelityTest, DefaultMinimiserIsAsGoodAsThePapers) {
  TRYON_REQUIRE_DATA("makehuman/base.obj");
  TRYON_REQUIRE_DATA("makehuman/poses/walk1.bvh");
  TRYON_REQUIRE_DATA("makehuman/poses/tpose.bvh");
  const PosedBodyPair* pair = testing::SharedPosedBodyPair();
  ASSERT_NE(pair, nullptr);
  std::cout << "pair: " << pair->source.num_faces() << " -> " << pair->target.num_faces()
            << " triangles, " << pair->markers.size() << " markers, diagonal "
            << pair->target_diagonal << " mm\n";

  std::vector<std::pair<int, int>> markers;
  for (const Marker& m : pair->markers) markers.emplace_back(m.source, m.target);
  const Score reference =
      Evaluate(*pair, testing::ReferenceCorrespondence(pair->source, pair->target, markers));
  Print("reference (V+F, paper's weights, direct)", reference);

  // Wall times are printed for the record (docs/BENCHMARKS.md), not asserted.
  auto timed = [&](const NonRigidIcpOptions& options, double* seconds) {
    const auto start = std::chrono::steady_clock::now();
    absl::StatusOr<NonRigidIcpResult> r =
        NonRigidIcp(pair->source, pair->target, pair->markers, options);
    *seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return r;
  };
  double icp_s = 0, lagged_s = 0;
  absl::StatusOr<NonRigidIcpResult> icp = timed({}, &icp_s);
  ASSERT_TRUE(icp.ok()) << icp.status();
  const Score ours = Evaluate(*pair, icp->deformed);
  Print("NonRigidIcp defaults", ours);

  NonRigidIcpOptions lagged_options;
  lagged_options.fourth_vertices = FourthVertices::kFromPositions;
  absl::StatusOr<NonRigidIcpResult> lagged = timed(lagged_options, &lagged_s);
  ASSERT_TRUE(lagged.ok()) << lagged.status();
  Print("NonRigidIcp lagged fourth vertices", Evaluate(*pair, lagged->deformed));
  std::cout << "ICP wall time: defaults " << icp_s << " s (" << icp->factorizations
            << " factorisations), lagged " << lagged_s << " s (" << lagged->cg_iterations
            << " CG iterations)\n";

  // Do nothing: the target left at rest.
  std::vector<double> still;
  for (size_t p = 0; p < pair->target_poses.size(); ++p) {
    still.push_back(100.0 *
                    (pair->target_poses[p] - pair->target.positions).rowwise().norm().mean() /
                    pair->target_diagonal);
  }
  std::cout << "target left at rest: mean " << testing::Mean(still) << "%\n";

  // The bar: no worse than the paper's minimiser on the same data (measured: equal to the third
  // digit, 0.541% both; the 2% margin is for round-off between two solvers, not for a method).
  EXPECT_LE(ours.mean_percent, 1.02 * reference.mean_percent);
  EXPECT_LE(ours.mean_shape_percent, 1.02 * reference.mean_shape_percent);
  // Absolute bounds, each between the measured result and what a broken correspondence scores.
  // Measured: 0.541% placed, 0.28% shape alone (5.5-6.8 mm); lagged fourth vertices 1.19% and
  // 1.1%; the target left at rest 7.6%. Bounds: 0.65% and 0.40%, about a fifth over measured.
  EXPECT_LT(ours.mean_percent, 0.65);
  EXPECT_LT(ours.mean_shape_percent, 0.40);
  // Per part, p95 in mm: measured 15.3-19.7 (the lagged mode's arms 83.8, the arms move 277 mm on
  // average); bound 25.
  for (int part = 0; part < kNumBodyParts; ++part) {
    SCOPED_TRACE(testing::BodyPartName(static_cast<BodyPart>(part)));
    EXPECT_LT(ours.part_p95[part], 25.0);
  }
  // The deformed source covers the target: measured 0 of 9,998 target faces unmatched (lagged:
  // 261, the crumpled source); bound 0.1%.
  EXPECT_LT(ours.unmatched_target_faces, pair->target.num_faces() / 1000);
}

}  // namespace
}  // namespace tryon::correspondence
