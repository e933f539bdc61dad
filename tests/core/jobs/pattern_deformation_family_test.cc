// A family of semantic deformations for the pattern-mode transfer (issue 14, item 3), written
// from the tees' own parts (core/pattern/synthetic_pose.h): a progressive sleeve bend with folds
// along the sleeves and a still torso, folds on the front panel only, a torso twist, a rigid
// turn. Each is applied to both Korosteleva tees and transferred both ways (A -> B, B -> A) by
// the job (smoothing off: the truths deform the garments as given), and, for comparison, through
// a naive correspondence built from the patterns alone ("naive" in the output): every triangle
// paired with the nearest triangle of the same panel in normalised pattern coordinates (each
// panel turned into the draped garment's x/y frame, its box mapped to the unit square). It is
// not an ideal: where the designs' panels differ in shape (tee B's sleeves are shorter and
// higher) it pairs the wrong places, and the job beats it on the sleeve bend. Errors are
// reported per panel relative to that panel's own mean motion.

#include <algorithm>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/SVD>
#include <gtest/gtest.h>

#include "absl/strings/str_format.h"
#include "core/correspondence/correspondence_transfer.h"
#include "core/geometry/point_index.h"
#include "core/jobs/transfer_job.h"
#include "core/pattern/synthetic_pose.h"
#include "tests/independent_measures.h"
#include "tests/shared_data_fixtures.h"
#include "tests/test_data.h"

namespace tryon::jobs {
namespace {

using correspondence::TriangleCorrespondence;
using correspondence::TrianglePair;

// Bounds on the job's shape error (mean error over the mean motion, the mean offset removed) and,
// where the torso is still, on the torso's motion over the sleeves'; per direction (A -> B,
// B -> A). 0 = reported only. Each bound is about 1.25x what was measured and below what the
// target left unposed scores (asserted too, so the bound can fail).
struct Deformation {
  const char* name;
  pattern::SyntheticPoseOptions options;
  double shape_bound[2] = {0, 0};
  double placed_bound[2] = {0, 0};
  double torso_bound[2] = {0, 0};
};

std::vector<Deformation> Family() {
  pattern::SyntheticPoseOptions still;
  still.sleeve_bend_degrees = 0;
  still.turn_degrees = 0;
  still.wrinkle_amplitude = 0;
  // Measured shape 55.5% / 36.0% (left unposed 173% / 140%), torso 2.2% / 5.9% of the sleeves'
  // motion. Issue 14 asks for 25% and 5%: not met (see docs/BENCHMARKS.md).
  Deformation sleeves{
      "progressive sleeve bend, torso still", still, {0.70, 0.45}, {}, {0.03, 0.075}};
  sleeves.options.sleeve_bend_degrees = 35;
  sleeves.options.sleeve_bend_span = 1.0;
  sleeves.options.sleeve_wrinkle_amplitude = 0.02;
  // Reported only: the job (189% / 302%) and the naive pattern correspondence (236% / 583%) do
  // worse than leaving the target unposed (111% / 105%): the folds' 15% stretch at their flanks
  // arrives where a fold's turn does not quite, the front widens and pushes the still sleeves
  // sideways (their error is nearly uniform: a translation). A known failure, not bounded.
  Deformation front{"folds on the front only", still};
  front.options.wrinkle_amplitude = 0.03;
  front.options.wrinkle_label = "front";
  // Measured 25.0% / 29.8% (the naive pattern correspondence 22.2% / 28.8%; unposed 100%).
  Deformation twist{"torso twist", still, {0.32, 0.38}};
  twist.options.torso_twist_degrees = 20;
  // Exact up to the placement: shape 0.0% both ways; placed 13.3% / 6.9% (the turn is about the
  // world's axis, and the two tees stand at different places from it; the semantic placement
  // moves the target by its counterpart's mean motion). Unposed: 98% / 100%.
  Deformation turn{"rigid turn", still, {0.005, 0.005}, {0.17, 0.09}};
  turn.options.turn_degrees = 25;
  return {sleeves, front, twist, turn};
}

// Each face's panel name and its centroid in normalised pattern coordinates. The two designs lay
// their panels out turned differently (the same sleeve is 17 degrees apart), so each panel's
// pattern is first put in the frame of the draped garment: the UV directions along which the
// garment's x and y grow (least-squares fits over the panel's wedges); then each axis is mapped
// to [0, 1] over the panel.
struct PatternFaces {
  std::vector<std::string> panel;
  std::vector<Eigen::Vector2d> at;
};

PatternFaces NormalisedPatternFaces(const mesh::TriMesh& m) {
  struct Fit {
    Eigen::Matrix3d normal = Eigen::Matrix3d::Zero();
    Eigen::Matrix<double, 3, 2> rhs = Eigen::Matrix<double, 3, 2>::Zero();
    Eigen::Matrix2d to_frame = Eigen::Matrix2d::Identity();  // rows: the x and y directions
    Eigen::AlignedBox2d box;
  };
  std::map<int, Fit> fits;
  for (int f = 0; f < m.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d row(m.uvs(m.uv_faces(f, k), 0), m.uvs(m.uv_faces(f, k), 1), 1.0);
      Fit& fit = fits[m.face_labels[f]];
      fit.normal += row * row.transpose();
      fit.rhs += row * m.positions.row(m.faces(f, k)).head<2>();
    }
  }
  for (auto& [label, fit] : fits) {
    const Eigen::Matrix<double, 3, 2> ab = fit.normal.ldlt().solve(fit.rhs);
    for (int axis = 0; axis < 2; ++axis) {
      const Eigen::Vector2d direction = ab.col(axis).head<2>();
      if (direction.norm() > 0) fit.to_frame.row(axis) = direction.normalized().transpose();
    }
  }
  auto frame_of = [&](int f) {
    Eigen::Vector2d c = Eigen::Vector2d::Zero();
    for (int k = 0; k < 3; ++k) c += m.uvs.row(m.uv_faces(f, k)).transpose() / 3.0;
    return Eigen::Vector2d(fits[m.face_labels[f]].to_frame * c);
  };
  for (int f = 0; f < m.num_faces(); ++f) fits[m.face_labels[f]].box.extend(frame_of(f));
  PatternFaces out;
  for (int f = 0; f < m.num_faces(); ++f) {
    const Eigen::AlignedBox2d& box = fits[m.face_labels[f]].box;
    out.at.push_back((frame_of(f) - box.min()).cwiseQuotient(box.sizes().cwiseMax(1e-12)));
    out.panel.push_back(m.label_names[m.face_labels[f]]);
  }
  return out;
}

// Nearest face of the same panel in normalised pattern coordinates, both ways.
TriangleCorrespondence NaivePatternCorrespondence(const mesh::TriMesh& source,
                                                  const mesh::TriMesh& target) {
  const PatternFaces s = NormalisedPatternFaces(source), t = NormalisedPatternFaces(target);
  struct Panel {
    std::vector<int> faces;
    std::unique_ptr<geometry::PointIndex3> index;
  };
  auto index_of = [](const PatternFaces& p) {
    std::map<std::string, Panel> panels;
    for (size_t f = 0; f < p.panel.size(); ++f) panels[p.panel[f]].faces.push_back(f);
    for (auto& [name, panel] : panels) {
      mesh::Positions points(panel.faces.size(), 3);
      for (size_t i = 0; i < panel.faces.size(); ++i) {
        points.row(i) << p.at[panel.faces[i]].x(), p.at[panel.faces[i]].y(), 0.0;
      }
      panel.index = std::make_unique<geometry::PointIndex3>(points);
    }
    return panels;
  };
  std::map<std::string, Panel> source_panels = index_of(s), target_panels = index_of(t);
  TriangleCorrespondence tc;
  tc.num_source_faces = source.num_faces();
  tc.num_target_faces = target.num_faces();
  auto nearest = [](std::map<std::string, Panel>& panels, const std::string& name,
                    const Eigen::Vector2d& at) {
    auto it = panels.find(name);
    if (it == panels.end()) return -1;
    return it->second.faces[it->second.index->Nearest(Eigen::Vector3d(at.x(), at.y(), 0))];
  };
  for (int f = 0; f < target.num_faces(); ++f) {
    const int other = nearest(source_panels, t.panel[f], t.at[f]);
    if (other >= 0) tc.pairs.push_back({other, f});
  }
  for (int f = 0; f < source.num_faces(); ++f) {
    const int other = nearest(target_panels, s.panel[f], s.at[f]);
    if (other >= 0) tc.pairs.push_back({f, other});
  }
  std::sort(tc.pairs.begin(), tc.pairs.end(), [](const TrianglePair& a, const TrianglePair& b) {
    return a.target_face != b.target_face ? a.target_face < b.target_face
                                          : a.source_face < b.source_face;
  });
  tc.pairs.erase(std::unique(tc.pairs.begin(), tc.pairs.end()), tc.pairs.end());
  return tc;
}

// Per panel of the target (each vertex's first face's label): mean and p95 of the shape error
// (the result's mean offset from the truth removed: the transfer places a garment by the
// semantic mean motion of its counterpart, which for a turn about the world's axis differs
// between two garments at different places) over the panel's mean motion, or over the whole
// garment's mean motion for a panel that moves less than a tenth of that (a still torso).
struct PanelScore {
  double mean = 0, p95 = 0;
  bool still = false;  // relative to the garment's motion
};
struct Score {
  std::map<std::string, PanelScore> panels;
  double placed = 0;       // mean error / mean motion
  double shape = 0;        // the same, the mean offset removed
  double rigid = 0;        // the same, after the best rigid alignment of the result to the truth
  double torso_moved = 0;  // the torso's motion in the result, its own mean offset removed, over
                           // the sleeves' mean motion
};

Score Measure(const mesh::TriMesh& target, const mesh::Positions& truth,
              const mesh::Positions& got) {
  std::vector<std::string> label(target.num_vertices());
  for (int f = target.num_faces() - 1; f >= 0; --f) {
    for (int k = 0; k < 3; ++k) {
      label[target.faces(f, k)] = target.label_names[target.face_labels[f]];
    }
  }
  auto is_sleeve = [&](int v) { return label[v].find("sleeve") != std::string::npos; };
  const Eigen::RowVector3d offset = (got - truth).colwise().mean();
  Eigen::RowVector3d torso_offset = Eigen::RowVector3d::Zero();
  int torso_count = 0;
  for (int v = 0; v < target.num_vertices(); ++v) {
    if (is_sleeve(v)) continue;
    torso_offset += got.row(v) - target.positions.row(v);
    ++torso_count;
  }
  torso_offset /= std::max(1, torso_count);
  std::map<std::string, std::vector<double>> errors, motions;
  std::vector<double> placed, shape, all_motions, torso, sleeves;
  for (int v = 0; v < target.num_vertices(); ++v) {
    const double e = (got.row(v) - offset - truth.row(v)).norm();
    const double m = (truth.row(v) - target.positions.row(v)).norm();
    errors[label[v]].push_back(e);
    motions[label[v]].push_back(m);
    placed.push_back((got.row(v) - truth.row(v)).norm());
    shape.push_back(e);
    all_motions.push_back(m);
    if (is_sleeve(v)) {
      sleeves.push_back(m);
    } else {
      torso.push_back((got.row(v) - torso_offset - target.positions.row(v)).norm());
    }
  }
  Score s;
  const double motion = testing::Mean(all_motions);
  for (const auto& [name, e] : errors) {
    const double own = testing::Mean(motions[name]);
    const bool still = own < 0.1 * motion;
    const double scale = still ? motion : own;
    s.panels[name] = {testing::Mean(e) / scale, testing::Quantile(e, 0.95) / scale, still};
  }
  {
    // Kabsch: the rotation that best aligns the centred result to the centred truth.
    const Eigen::RowVector3d gc = got.colwise().mean(), tc = truth.colwise().mean();
    const Eigen::Matrix3d h = (got.rowwise() - gc).transpose() * (truth.rowwise() - tc);
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
    d(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1 : 1;
    const Eigen::Matrix3d r = svd.matrixV() * d * svd.matrixU().transpose();
    const mesh::Positions aligned = ((got.rowwise() - gc) * r.transpose()).rowwise() + tc;
    s.rigid = (aligned - truth).rowwise().norm().mean() / motion;
  }
  s.placed = testing::Mean(placed) / motion;
  s.shape = testing::Mean(shape) / motion;
  // Only meaningful where the sleeves move (the sleeve bend, the twist, the turn): with the
  // folds on the front the truth's sleeves are still and the ratio is reported as n/a (NaN).
  const double sleeve_motion = sleeves.empty() ? 0 : testing::Mean(sleeves);
  s.torso_moved = sleeve_motion > 1e-6 * motion ? testing::Mean(torso) / sleeve_motion
                                                : std::numeric_limits<double>::quiet_NaN();
  return s;
}

void Print(const char* what, const Score& s) {
  const std::string torso = std::isnan(s.torso_moved)
                                ? std::string("n/a (the sleeves are still)")
                                : absl::StrFormat("%4.1f%% of the sleeves", 100 * s.torso_moved);
  std::printf(
      "    %-6s placed %5.1f%%, shape %5.1f%%, up to a rigid motion %5.1f%%; torso moved %s;", what,
      100 * s.placed, 100 * s.shape, 100 * s.rigid, torso.c_str());
  for (const auto& [name, p] : s.panels) {
    std::printf(" %s%s %.0f/%.0f%%", name.c_str(), p.still ? "*" : "", 100 * p.mean, 100 * p.p95);
  }
  std::printf("\n");
}

TEST(PatternDeformationFamilyTest, EachDeformationBothWaysPerPanel) {
  TRYON_REQUIRE_DATA(testing::kTeesDir);
  const mesh::TriMesh* tees[2] = {testing::SharedTee(testing::kTeeA),
                                  testing::SharedTee(testing::kTeeB)};
  ASSERT_TRUE(tees[0] != nullptr && tees[1] != nullptr);
  for (const Deformation& d : Family()) {
    for (int direction = 0; direction < 2; ++direction) {
      const mesh::TriMesh& source = *tees[direction];
      const mesh::TriMesh& target = *tees[1 - direction];
      SCOPED_TRACE(std::string(d.name) + (direction == 0 ? " A->B" : " B->A"));
      auto posed = pattern::SyntheticGarmentPose(source, d.options);
      auto truth = pattern::SyntheticGarmentPose(target, d.options);
      ASSERT_TRUE(posed.ok() && truth.ok());
      auto pose = std::make_shared<mesh::TriMesh>(source);
      pose->positions = *posed;

      TransferJobInput input;
      input.references.source_reference = std::make_shared<const mesh::TriMesh>(source);
      input.references.target = std::make_shared<const mesh::TriMesh>(target);
      input.source_deformed = {pose};
      TransferJobOptions options;
      options.mode = TransferMode::kPattern;
      options.smoothing = Smoothing::kNone;
      RecordingObserver observer;
      StageRunner runner(observer, NeverCancelled());
      auto out = RunTransferJob(input, options, {}, runner);
      ASSERT_TRUE(out.ok()) << out.status();
      double same_label = 0;
      for (const auto& [k, v] : out->quality)
        if (k == "same_label_share") same_label = v;

      auto naive = correspondence::CorrespondenceTransfer::Prepare(
          target, source.faces, source.num_vertices(), NaivePatternCorrespondence(source, target));
      ASSERT_TRUE(naive.ok()) << naive.status();
      auto naive_out = (*naive)->Apply(source.positions, *posed);
      ASSERT_TRUE(naive_out.ok()) << naive_out.status();

      const Score job = Measure(target, *truth, out->results[0].positions);
      const Score naive_score = Measure(target, *truth, *naive_out);
      const Score still = Measure(target, *truth, target.positions);
      std::printf("%s, %s (same-label %.2f%%):\n", d.name, direction == 0 ? "A -> B" : "B -> A",
                  100 * same_label);
      Print("job", job);
      Print("naive", naive_score);
      Print("still", still);
      if (const double bound = d.shape_bound[direction]; bound > 0) {
        EXPECT_LT(job.shape, bound);
        EXPECT_GT(still.shape, bound) << "the bound must fail a target left unposed";
      }
      if (const double bound = d.placed_bound[direction]; bound > 0) {
        EXPECT_LT(job.placed, bound);
        EXPECT_GT(still.placed, bound);
      }
      if (const double bound = d.torso_bound[direction]; bound > 0) {
        EXPECT_LT(job.torso_moved, bound);
      }
      // The panels land on their counterparts (measured 98.03% / 98.54%).
      EXPECT_GT(same_label, 0.975);
    }
  }
}

}  // namespace
}  // namespace tryon::jobs
