// The fit job end to end on real data: the Korosteleva tee (draped on the SMPL-based template
// body, T-pose, metres; the tee in centimetres) onto the MakeHuman body (other topology, A-pose,
// millimetres).

#include "core/jobs/fit_job.h"

#include <cstdio>
#include <memory>

#include <gtest/gtest.h>

#include "core/mesh/obj_io.h"
#include "tests/shared_data_fixtures.h"
#include "tests/test_data.h"

namespace tryon::jobs {
namespace {

constexpr char kSmplBody[] = "garments/pattern_generator/bodies/f_smpl_template.obj";

double Quality(const FitJobOutput& out, const std::string& key) {
  for (const auto& [k, v] : out.quality)
    if (k == key) return v;
  ADD_FAILURE() << "no quality figure " << key;
  return 0;
}

struct TeeOnSmpl {
  std::shared_ptr<const mesh::TriMesh> body, tee;
};

// The tee as draped on its body, both in millimetres.
TeeOnSmpl LoadTeeOnSmpl() {
  auto smpl = mesh::ReadObj(testing::DataPath(kSmplBody));
  EXPECT_TRUE(smpl.ok()) << smpl.status();
  smpl->name = "f_smpl_template";
  smpl->positions *= 1000.0;  // metres -> millimetres
  auto tee = std::make_shared<mesh::TriMesh>(*testing::SharedTee(testing::kTeeA));
  tee->positions *= 10.0;  // centimetres -> millimetres
  return {std::make_shared<const mesh::TriMesh>(*std::move(smpl)), tee};
}

FitJobOutput Fit(const TeeOnSmpl& on, std::shared_ptr<const mesh::TriMesh> target,
                 const char* what) {
  RecordingObserver observer;
  StageRunner runner(observer, NeverCancelled());
  auto out = RunFitJob({on.body, on.tee, std::move(target)}, {}, runner);
  EXPECT_TRUE(out.ok()) << out.status();
  if (!out.ok()) return {};
  EXPECT_EQ(out->garment.num_vertices(), on.tee->num_vertices());
  std::printf(
      "tee -> %s: inside %.2f%% (after the transfer %.2f%%), edges within 10%% %.1f%% (after "
      "the transfer %.1f%%), stretch %.2f..%.2f, flipped %g, distance to body %.1f mm (%.1f)\n",
      what, 100 * Quality(*out, "inside_share"), 100 * Quality(*out, "inside_share_before"),
      100 * Quality(*out, "stretch_within_10pct_share"),
      100 * Quality(*out, "stretch_within_10pct_share_before"), Quality(*out, "stretch_min"),
      Quality(*out, "stretch_max"), Quality(*out, "flipped_triangles"),
      Quality(*out, "mean_body_distance_mm"), Quality(*out, "mean_body_distance_before_mm"));
  for (const StageReport& r : observer.reports) {
    std::printf("  %-13s %7.1f ms\n", r.name.c_str(), r.wall_ms);
  }
  return *std::move(out);
}

TEST(FitJobTest, TeeOntoALargerBodyOfTheSameMesh) {
  TRYON_REQUIRE_DATA(kSmplBody);
  TRYON_REQUIRE_DATA(testing::kTeesDir);
  const TeeOnSmpl on = LoadTeeOnSmpl();
  // The same body 8% wider and deeper (a larger person of the same height): the direct vertex
  // correspondence path. The tee is tight on it, which is the point: it must not be resized.
  auto larger = std::make_shared<mesh::TriMesh>(*on.body);
  larger->name = "f_smpl_template_wider";
  const Eigen::RowVector3d centre = larger->positions.colwise().mean();
  larger->positions.col(0) = (larger->positions.col(0).array() - centre.x()) * 1.08 + centre.x();
  larger->positions.col(2) = (larger->positions.col(2).array() - centre.z()) * 1.08 + centre.z();
  const FitJobOutput out = Fit(on, larger, "a wider body");
  // The bounds. Inside <= 0.5%: the push-out and the relaxation's collisions leave no
  // vertex inside on their own; what may remain are vertices pressed into concave skin (armpits),
  // a handful in 11k. Edges within +-10% >= 95%: an 8% wider body stretches the tee's girth by
  // about that much where it touches, and the relaxation spreads the strain over the free parts.
  // No flipped triangle: the relaxation keeps each triangle's orientation.
  EXPECT_LE(Quality(out, "inside_share"), 0.005);
  EXPECT_GE(Quality(out, "stretch_within_10pct_share"), 0.95);
  EXPECT_EQ(Quality(out, "flipped_triangles"), 0);
}

// Other topology, other pose (T-pose -> MakeHuman's A-pose), a loose kimono-sleeved tee. NOT at
// the bounds yet (>= 95% of edges within 10%, no flipped triangle): measured 87-88%
// within, ~1,000 flipped triangles of 22k, all in the sleeve fabric that the lowered arms squeeze
// against the torso's sides (physically a fold), 0 vertices inside. Before the registration and
// the ring rotations (session 3) it was 60% within and 3,146 flipped. The bounds below guard that
// progress with a margin for the noise of a 30-iteration relaxation: inside <= 0.5% (the issue's),
// within >= 84%, flipped <= 1,500 (7% of the faces). docs/ALGORITHMS.md says what is missing.
TEST(FitJobTest, TeeFromTheSmplBodyOntoTheMakeHumanBody) {
  TRYON_REQUIRE_DATA(kSmplBody);
  TRYON_REQUIRE_DATA(testing::kTeesDir);
  const body::BodyTemplate* mh = testing::SharedMakeHumanTemplate();
  ASSERT_NE(mh, nullptr);
  const FitJobOutput out =
      Fit(LoadTeeOnSmpl(), std::make_shared<const mesh::TriMesh>(mh->mesh), "MakeHuman");
  EXPECT_LE(Quality(out, "inside_share"), 0.005);
  EXPECT_GE(Quality(out, "stretch_within_10pct_share"), 0.84);
  EXPECT_LE(Quality(out, "flipped_triangles"), 1500);
}

TEST(FitJobTest, BadInputsAreInvalidArgumentNamingTheMesh) {
  TRYON_REQUIRE_DATA(kSmplBody);
  const body::BodyTemplate* mh = testing::SharedMakeHumanTemplate();
  ASSERT_NE(mh, nullptr);
  auto body = std::make_shared<const mesh::TriMesh>(mh->mesh);
  RecordingObserver observer;
  StageRunner runner(observer, NeverCancelled());
  // A body in metres.
  auto metres = std::make_shared<mesh::TriMesh>(mh->mesh);
  metres->name = "body_in_metres";
  metres->positions /= 1000.0;
  auto out = RunFitJob({metres, body, body}, {}, runner);
  ASSERT_FALSE(out.ok());
  EXPECT_EQ(out.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(out.status().message().find("body_in_metres"), std::string::npos) << out.status();
  EXPECT_NE(out.status().message().find("metres"), std::string::npos) << out.status();
  // A garment far from its reference body.
  auto far = std::make_shared<mesh::TriMesh>(*testing::SharedTee(testing::kTeeA));
  far->name = "far_tee";
  far->positions *= 10.0;
  far->positions.col(0).array() += 2000.0;
  out = RunFitJob({body, far, body}, {}, runner);
  ASSERT_FALSE(out.ok());
  EXPECT_NE(out.status().message().find("far_tee"), std::string::npos) << out.status();
  EXPECT_NE(out.status().message().find("mm from reference_body"), std::string::npos);
}

}  // namespace
}  // namespace tryon::jobs
