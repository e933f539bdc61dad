// The fit job through the RPC: the Korosteleva tee, draped on the SMPL-based template body,
// fitted onto that body 8% wider (shared topology, the direct correspondence path).

#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/mesh/draco_codec.h"
#include "core/mesh/obj_io.h"
#include "core/pattern/vertex_labels.h"
#include "tests/independent_measures.h"
#include "tests/server/test_server.h"
#include "tests/test_data.h"

namespace tryon {
namespace {

using ::testing::HasSubstr;
using testing::TestServer;

constexpr char kBody[] = "garments/pattern_generator/bodies/f_smpl_template.obj";
constexpr char kTee[] = "garments/korosteleva2021_tees/tee_0ADQ2LDQJA/tee_0ADQ2LDQJA_sim";

struct FitMeshes {
  mesh::TriMesh body, wider, tee;
};

FitMeshes Load() {
  FitMeshes m;
  auto body = mesh::ReadObj(testing::DataPath(kBody));
  auto tee = mesh::ReadObj(testing::DataPath(std::string(kTee) + ".obj"));
  auto labels =
      pattern::ReadVertexLabels(testing::DataPath(std::string(kTee) + "_segmentation.txt"));
  EXPECT_TRUE(body.ok() && tee.ok() && labels.ok());
  m.body = *std::move(body);
  m.body.positions *= 1000.0;  // metres -> millimetres
  m.tee = *std::move(tee);
  m.tee.positions *= 10.0;  // centimetres -> millimetres
  EXPECT_TRUE(pattern::ApplyVertexLabels(*labels, &m.tee).ok());
  m.wider = m.body;
  const Eigen::RowVector3d c = m.wider.positions.colwise().mean();
  for (int axis : {0, 2}) {
    m.wider.positions.col(axis) = (m.wider.positions.col(axis).array() - c[axis]) * 1.08 + c[axis];
  }
  return m;
}

// The decoded garment's distance to the wider body, by the test's own measure: measured 29.0 mm
// mean and 131.6 mm p95 (the loose tee keeps its clearance); the tee moved 1 m away is 546 / 769
// mm off, the tee left unchanged 27.2 / 127.1 mm but 33% inside, which the inside bound catches.
constexpr double kFitMeanMm = 40, kFitP95Mm = 160;

v1::JobRequest FitRequest(const FitMeshes& m) {
  v1::JobRequest request;
  v1::FitJob* fit = request.mutable_fit();
  fit->mutable_reference_body()->set_draco(*mesh::EncodeDraco(m.body));
  fit->mutable_garment()->set_draco(*mesh::EncodeDraco(m.tee));
  fit->mutable_target_body()->set_draco(*mesh::EncodeDraco(m.wider));
  return request;
}

TEST(FitServiceTest, TeeOntoAWiderBodyThroughTheRpc) {
  TRYON_REQUIRE_DATA(kBody);
  TRYON_REQUIRE_DATA("garments/korosteleva2021_tees");
  TestServer server;
  ASSERT_TRUE(server.start_status().ok());
  auto client = server.Client();
  const FitMeshes m = Load();
  std::vector<v1::JobEvent> events;
  grpc::Status status =
      client.Run(FitRequest(m), [&](const v1::JobEvent& e) { events.push_back(e); });
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_THAT(testing::FinishedStages(events),
              ::testing::ElementsAre("decode", "validate", "segment", "transfer", "smooth_field",
                                     "push_out", "relax", "repair", "unfold", "quality", "encode"));
  const v1::JobResult& result = events.back().result();
  ASSERT_EQ(result.meshes_size(), 1);
  EXPECT_EQ(result.meshes(0).name(), "garment");
  auto fitted = mesh::DecodeDraco(result.meshes(0).draco(), "garment");
  ASSERT_TRUE(fitted.ok());
  EXPECT_EQ(fitted->num_vertices(), m.tee.num_vertices());  // the garment's order and count
  EXPECT_EQ(fitted->faces, m.tee.faces);
  // The decoded garment measured by the test's own code (tests/independent_measures.h), against
  // the wider body: the bounds of FitJobTest.TeeOntoALargerBodyOfTheSameMesh (core/jobs), now
  // through decode and encode, which that test explains. The server's own figures are only
  // checked to agree with the measure.
  const testing::SurfaceProbe wider(m.wider.positions, m.wider.faces);
  const testing::DistanceSummary on_body = testing::MeasureAgainstSurface(fitted->positions, wider);
  const testing::StretchSummary stretch =
      testing::MeasureStretch(m.tee.positions, fitted->positions, m.tee.faces);
  const testing::DistanceSummary unchanged = testing::MeasureAgainstSurface(m.tee.positions, wider);
  std::printf(
      "fitted: distance mean %.1f mm, p95 %.1f mm, inside %.2f%%, edges within 10%% "
      "%.1f%%; the garment unchanged: mean %.1f, p95 %.1f mm, inside %.1f%%\n",
      on_body.mean, on_body.p95, 100 * on_body.inside_share, 100 * stretch.within_10pct_share,
      unchanged.mean, unchanged.p95, 100 * unchanged.inside_share);
  EXPECT_LE(on_body.mean, kFitMeanMm);
  EXPECT_LE(on_body.p95, kFitP95Mm);
  EXPECT_LE(on_body.inside_share, 0.005);
  EXPECT_GE(stretch.within_10pct_share, 0.95);
  EXPECT_NEAR(result.quality().at("stretch_within_10pct_share"), stretch.within_10pct_share, 0.01);
  EXPECT_EQ(result.quality().at("flipped_triangles"), 0);

  // Without relaxation the stage is skipped; a bad option names its field.
  v1::JobRequest no_relax = FitRequest(m);
  no_relax.mutable_fit()->mutable_options()->set_relaxation_steps(-1);
  events.clear();
  status = client.Run(no_relax, [&](const v1::JobEvent& e) { events.push_back(e); });
  ASSERT_TRUE(status.ok()) << status.error_message();
  const std::vector<std::string> stages = testing::FinishedStages(events);
  EXPECT_EQ(std::count(stages.begin(), stages.end(), "relax"), 0);
  EXPECT_EQ(std::count(stages.begin(), stages.end(), "repair"), 0);
  EXPECT_EQ(std::count(stages.begin(), stages.end(), "unfold"), 0);
  v1::JobRequest no_repair = FitRequest(m);
  no_repair.mutable_fit()->mutable_options()->set_repair_rounds(-1);
  events.clear();
  status = client.Run(no_repair, [&](const v1::JobEvent& e) { events.push_back(e); });
  ASSERT_TRUE(status.ok()) << status.error_message();
  const std::vector<std::string> without = testing::FinishedStages(events);
  EXPECT_EQ(std::count(without.begin(), without.end(), "relax"), 1);
  EXPECT_EQ(std::count(without.begin(), without.end(), "repair"), 0);
  EXPECT_EQ(std::count(without.begin(), without.end(), "unfold"), 0);

  v1::JobRequest bad = FitRequest(m);
  bad.mutable_fit()->mutable_options()->set_clearance_mm(100);
  status = client.Run(bad, [](const v1::JobEvent&) {});
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("fit.options.clearance_mm"));
  bad = FitRequest(m);
  bad.mutable_fit()->mutable_options()->set_repair_rounds(21);
  status = client.Run(bad, [](const v1::JobEvent&) {});
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("fit.options.repair_rounds"));
}

}  // namespace
}  // namespace tryon
