// End-to-end tests of the tryon service: a real server on loopback, a real client.

#include <arpa/inet.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdio>
#include <thread>

#include <Eigen/Geometry>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/geometry/primitives.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "server/sha256.h"
#include "tests/server/test_server.h"

namespace tryon::testing {
namespace {

using ::testing::HasSubstr;
using Clock = std::chrono::steady_clock;

// A similarity (rotation and uniform scale). Its deformation gradient, fourth vertex included,
// is the map itself on every triangle, so Sumner-Popovic transfer reproduces it exactly on ANY
// target. (A general affine map is exact only when target == source reference: the fourth
// vertex follows the deformed normal, not A n; see docs/ALGORITHMS.md.)
Eigen::Matrix3d Similarity() {
  return 1.15 * Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 0.5).normalized()).toRotationMatrix();
}

mesh::TriMesh Mapped(const mesh::TriMesh& m, const Eigen::Matrix3d& a, const Eigen::Vector3d& t) {
  mesh::TriMesh out = m;
  for (int i = 0; i < m.num_vertices(); ++i) {
    out.positions.row(i) = (a * m.positions.row(i).transpose() + t).transpose();
  }
  return out;
}

// Same topology as MakeTube(around, along, ...), a different shape: an elliptic, tapered tube.
mesh::TriMesh OtherShape(int around, int along) {
  mesh::TriMesh m = geometry::MakeTube(around, along, 70, 500);
  for (int i = 0; i < m.num_vertices(); ++i) {
    const double taper = 1.0 - 0.3 * m.positions(i, 1) / 500;
    m.positions(i, 0) *= 1.4 * taper;
    m.positions(i, 2) *= taper;
  }
  return m;
}

std::vector<v1::JobEvent> RunJob(client::TryonClient& client, const v1::JobRequest& request,
                                 grpc::Status* status) {
  std::vector<v1::JobEvent> events;
  *status = client.Run(request, [&](const v1::JobEvent& e) { events.push_back(e); });
  return events;
}

TEST(ServiceTest, TransferReproducesASimilarityOnAnotherShape) {
  TestServer server;
  ASSERT_TRUE(server.start_status().ok()) << server.start_status();
  const mesh::TriMesh source = geometry::MakeTube(32, 40, 50, 400);
  const Eigen::Vector3d t(10, -20, 30);
  const mesh::TriMesh target = OtherShape(32, 40);
  auto client = server.Client();
  grpc::Status status;
  auto events =
      RunJob(client, TransferRequest(source, Mapped(source, Similarity(), t), target), &status);
  ASSERT_TRUE(status.ok()) << status.error_message();

  // Accepted first, each stage once in order, the result last.
  ASSERT_GE(events.size(), 3u);
  EXPECT_TRUE(events.front().has_accepted());
  ASSERT_TRUE(events.back().has_result());
  std::vector<std::string> stages;
  for (const auto& e : events) {
    if (e.has_stage_finished()) stages.push_back(e.stage_finished().name());
    EXPECT_EQ(e.job_id(), events.front().job_id());
  }
  // The poses decode while "prepare" factors the target; "decode_poses" collects them.
  EXPECT_THAT(stages, ::testing::ElementsAre("decode", "validate", "prepare", "decode_poses",
                                             "transfer", "encode"));

  const v1::JobResult& result = events.back().result();
  ASSERT_EQ(result.meshes_size(), 1);
  auto solved = mesh::DecodeDraco(result.meshes(0).draco(), "result");
  ASSERT_TRUE(solved.ok()) << solved.status();
  ASSERT_EQ(solved->num_vertices(), target.num_vertices());
  EXPECT_EQ(solved->faces, target.faces);
  // The target must come out mapped by it exactly, up to float32 transport of the meshes
  // (positions ~500 mm: float32 steps are ~3e-5 mm, the solve adds far less).
  const mesh::TriMesh expected = Mapped(target, Similarity(), t);
  const Eigen::RowVector3d centroid_offset =
      solved->positions.colwise().mean() - expected.positions.colwise().mean();
  const double max_error = (solved->positions.rowwise() - centroid_offset - expected.positions)
                               .rowwise()
                               .norm()
                               .maxCoeff();
  EXPECT_LT(max_error, 1e-3) << "mm";
}

// Largest distance between `got` and `a x + t` applied to `target`'s vertices.
double MaxErrorToMapped(const mesh::TriMesh& got, const mesh::TriMesh& target,
                        const Eigen::Matrix3d& a, const Eigen::Vector3d& t) {
  return (got.positions - Mapped(target, a, t).positions).rowwise().norm().maxCoeff();
}

// Two tubes of other resolutions (other topology), with UVs and front/back panel labels: the
// default mode runs the pattern correspondence, and a similarity of the source arrives on the
// target exactly (its gradient is the same on every triangle) and in place (the first-order
// component offsets are exact for affine motions). Another pose reuses the correspondence.
TEST(ServiceTest, PatternModeTransfersBetweenGarmentsOfOtherTopology) {
  TestServer server;
  ASSERT_TRUE(server.start_status().ok());
  auto client = server.Client();
  const mesh::TriMesh source = geometry::MakeTube(24, 12, 50, 400);
  const mesh::TriMesh target = geometry::MakeTube(31, 17, 50, 400);
  const Eigen::Vector3d t(10, -20, 30);
  grpc::Status status;
  auto events =
      RunJob(client, TransferRequest(source, Mapped(source, Similarity(), t), target), &status);
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_THAT(
      FinishedStages(events),
      ::testing::ElementsAre("decode", "validate", "smooth", "pattern", "icp", "match_triangles",
                             "prepare", "decode_poses", "transfer", "encode"));
  const v1::JobResult& result = events.back().result();
  EXPECT_EQ(result.quality().at("mode_pattern"), 1);
  EXPECT_GT(result.quality().at("pattern_markers"), 0);
  EXPECT_GE(result.quality().at("same_label_share"), 0.95);
  auto solved = mesh::DecodeDraco(result.meshes(0).draco(), "result");
  ASSERT_TRUE(solved.ok());
  ASSERT_EQ(solved->num_vertices(), target.num_vertices());
  // The default HC smoothing moves the target's references a little (an open tube's rims), so
  // the similarity arrives up to that: 1% of the 400 mm length.
  EXPECT_LT(MaxErrorToMapped(*solved, target, Similarity(), t), 4.0);

  // A second pose of the same pair: the correspondence comes from the cache.
  events =
      RunJob(client, TransferRequest(source, Mapped(source, Similarity(), -t), target), &status);
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_THAT(FinishedStages(events),
              ::testing::ElementsAre("decode", "validate", "smooth", "prepare", "decode_poses",
                                     "transfer", "encode"));
  EXPECT_EQ(events.back().result().quality().at("correspondence_cache_hit"), 1);
}

// A tube without UVs or labels (a plain mesh for the markers mode).
mesh::TriMesh PlainTube(int around, int along, double radius) {
  mesh::TriMesh m = geometry::MakeTube(around, along, radius, 400);
  m.uvs.resize(0, 2);
  m.uv_faces.resize(0, 3);
  m.face_labels.clear();
  m.label_names.clear();
  return m;
}

// Markers between PlainTube(20, 10, ...) and PlainTube(27, 13, ...): rim vertices at the same
// angles (vertex (k, i) of a tube with `around` columns is at index i * around + k).
void AddRimMarkers(v1::TransferJob* job) {
  for (int k = 0; k < 20; k += 5) {
    v1::Marker* bottom = job->add_markers();
    bottom->set_source(k);
    bottom->set_target(k * 27 / 20);
    v1::Marker* top = job->add_markers();
    top->set_source(10 * 20 + k);
    top->set_target(13 * 27 + k * 27 / 20);
  }
}

// Markers between two tubes of other topology, three poses in one job: one result each.
TEST(ServiceTest, MarkersModeTransfersSeveralPosesInOneJob) {
  TestServer server;
  ASSERT_TRUE(server.start_status().ok());
  auto client = server.Client();
  const mesh::TriMesh source = PlainTube(20, 10, 50);
  const mesh::TriMesh target = PlainTube(27, 13, 60);
  v1::JobRequest request;
  v1::TransferJob* job = request.mutable_transfer();
  *job = TransferRequest(source, source, target).transfer();
  job->clear_source_deformed();
  const Eigen::Vector3d shifts[3] = {{0, 0, 0}, {5, 0, 0}, {0, 0, 9}};
  for (const Eigen::Vector3d& shift : shifts) {
    job->add_source_deformed()->set_draco(*mesh::EncodeDraco(Mapped(source, Similarity(), shift)));
  }
  AddRimMarkers(job);
  grpc::Status status;
  auto events = RunJob(client, request, &status);
  ASSERT_TRUE(status.ok()) << status.error_message();
  const v1::JobResult& result = events.back().result();
  EXPECT_EQ(result.quality().at("mode_markers"), 1);
  ASSERT_EQ(result.meshes_size(), 3);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(result.meshes(i).name(), absl::StrCat("result_", i));
    auto solved = mesh::DecodeDraco(result.meshes(i).draco(), "result");
    ASSERT_TRUE(solved.ok());
    // Markers at matching angles but a thicker tube: the correspondence is approximate where
    // the radii differ, so the similarity arrives within a few mm on a 400 mm tube.
    EXPECT_LT(MaxErrorToMapped(*solved, target, Similarity(), shifts[i]), 10.0) << i;
  }

  // A marker out of range names itself and the mesh.
  job->mutable_markers(0)->set_target(100000);
  RunJob(client, request, &status);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("marker 0"));
}

// Markers mode runs Sumner's minimiser unless asked otherwise, takes the request's ICP options
// (checked before any mesh is decoded), and warns when a mesh's triangles are left unmatched.
TEST(ServiceTest, MarkersModeTakesIcpOptionsAndWarnsOfUnmatchedTriangles) {
  TestServer server;
  ASSERT_TRUE(server.start_status().ok());
  auto client = server.Client();
  const mesh::TriMesh source = PlainTube(20, 10, 50);
  const mesh::TriMesh target = PlainTube(27, 13, 60);
  v1::JobRequest request =
      TransferRequest(source, Mapped(source, Similarity(), Eigen::Vector3d::Zero()), target);
  v1::TransferJob* job = request.mutable_transfer();
  AddRimMarkers(job);
  job->set_correspondence_view(true);
  grpc::Status status;
  auto events = RunJob(client, request, &status);
  ASSERT_TRUE(status.ok()) << status.error_message();
  ASSERT_NE(FinishedStage(events, "icp"), nullptr);
  EXPECT_EQ(FinishedStage(events, "icp")->stats().at("fourth_vertex_unknowns"), 1);
  EXPECT_EQ(events.back().result().warnings_size(), 0);
  // The correspondence the job used: the source laid onto the thicker tube (radius 50 -> 60:
  // every deformed vertex within a few mm of radius 60), and pairs in range.
  const v1::CorrespondenceView& view = events.back().result().correspondence();
  auto deformed = mesh::DecodeDraco(view.deformed_source().draco(), "deformed_source");
  ASSERT_TRUE(deformed.ok()) << deformed.status();
  ASSERT_EQ(deformed->num_vertices(), source.num_vertices());
  double worst = 0;
  for (int v = 0; v < deformed->num_vertices(); ++v) {
    const double radius =
        Eigen::Vector2d(deformed->positions(v, 0), deformed->positions(v, 2)).norm();
    worst = std::max(worst, std::abs(radius - 60.0));
  }
  EXPECT_LT(worst, 5.0) << "the source at rest is 10 mm off";
  ASSERT_EQ(view.source_faces_size(), view.target_faces_size());
  EXPECT_GE(view.source_faces_size(), target.num_faces());
  for (int i = 0; i < view.source_faces_size(); ++i) {
    ASSERT_LT(view.source_faces(i), source.num_faces());
    ASSERT_LT(view.target_faces(i), target.num_faces());
  }
  job->set_correspondence_view(false);

  job->mutable_icp()->set_fourth_vertices(v1::FOURTH_VERTICES_LAGGED);
  job->mutable_icp()->set_iterations_per_step(2);
  events = RunJob(client, request, &status);
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_EQ(FinishedStage(events, "icp")->stats().at("fourth_vertex_unknowns"), 0);
  EXPECT_EQ(FinishedStage(events, "icp")->stats().at("iterations"), 4 * 2);
  EXPECT_EQ(events.back().result().quality().at("correspondence_cache_hit"), 0)
      << "the options are part of the correspondence's key";

  // A bad option is refused before anything is decoded, naming the field.
  job->mutable_icp()->set_identity_weight(-1);
  events = RunJob(client, request, &status);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("icp: "));
  EXPECT_THAT(status.error_message(), HasSubstr("identity_weight"));
  EXPECT_THAT(FinishedStages(events), ::testing::IsEmpty());
  job->mutable_icp()->Clear();

  // A second tube beside the target, far from anything of the source: its triangles have no
  // counterpart, and the result says so.
  mesh::TriMesh doubled = target;
  const int n = target.num_vertices(), f = target.num_faces();
  doubled.positions.conservativeResize(2 * n, 3);
  doubled.positions.bottomRows(n) = target.positions.rowwise() + Eigen::RowVector3d(1000, 0, 0);
  doubled.faces.conservativeResize(2 * f, 3);
  doubled.faces.bottomRows(f) = target.faces.array() + n;
  *job->mutable_target() = Inline(doubled);
  events = RunJob(client, request, &status);
  ASSERT_TRUE(status.ok()) << status.error_message();
  const v1::JobResult& result = events.back().result();
  ASSERT_EQ(result.warnings_size(), 1);
  EXPECT_THAT(result.warnings(0), HasSubstr("of the target's"));
  EXPECT_THAT(result.warnings(0), HasSubstr("no counterpart"));
}

TEST(ServiceTest, SecondPoseOfTheSameTargetUsesTheCachedFactorization) {
  TestServer server;
  ASSERT_TRUE(server.start_status().ok());
  const mesh::TriMesh source = geometry::MakeTube(24, 24, 50, 400);
  const mesh::TriMesh target = OtherShape(24, 24);
  auto client = server.Client();
  auto prepare_cache_hit = [&](double angle) {
    const Eigen::Matrix3d r = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    grpc::Status status;
    auto events =
        RunJob(client, TransferRequest(source, Mapped(source, r, {0, 0, 0}), target), &status);
    EXPECT_TRUE(status.ok()) << status.error_message();
    const v1::StageTiming* prepare = FinishedStage(events, "prepare");
    return prepare != nullptr ? prepare->stats().at("cache_hit") : -1.0;
  };
  EXPECT_EQ(prepare_cache_hit(0.3), 0.0);
  EXPECT_EQ(prepare_cache_hit(0.6), 1.0);
  EXPECT_THAT(server.server().metrics().Scrape(),
              HasSubstr("tryon_cache_hits_total{cache=\"solvers\"} 1"));
}

TEST(ServiceTest, BadMeshesAreInvalidArgumentNamingTheMeshAndTheServerGoesOn) {
  TestServer server;
  ASSERT_TRUE(server.start_status().ok());
  const mesh::TriMesh source = geometry::MakeTube(16, 8, 50, 400);
  auto client = server.Client();
  grpc::Status status;

  v1::JobRequest garbage = TransferRequest(source, source, source);
  garbage.mutable_transfer()->mutable_source_reference()->set_draco("definitely not draco");
  RunJob(client, garbage, &status);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("source_reference"));

  // Another vertex count where the request insists on the same-topology mode (in the default
  // mode the meshes would be put in correspondence instead).
  const mesh::TriMesh other = geometry::MakeTube(16, 9, 50, 400);
  v1::JobRequest mismatch = TransferRequest(source, source, other);
  mismatch.mutable_transfer()->set_mode(v1::TRANSFER_MODE_SAME_TOPOLOGY);
  RunJob(client, mismatch, &status);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("target"));

  mesh::TriMesh nan = source;
  nan.positions(3, 1) = std::numeric_limits<double>::quiet_NaN();
  RunJob(client, TransferRequest(source, nan, source), &status);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("source_deformed"));

  v1::JobRequest declared = TransferRequest(source, source, source);
  declared.mutable_transfer()->mutable_target()->set_expected_vertices(7);
  RunJob(client, declared, &status);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("declares 7"));

  v1::JobRequest missing = TransferRequest(source, source, source);
  missing.mutable_transfer()->clear_target();
  RunJob(client, missing, &status);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("transfer.target is missing"));

  v1::JobRequest nothing;
  RunJob(client, nothing, &status);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);

  // And a good job still runs.
  RunJob(client, TransferRequest(source, source, source), &status);
  EXPECT_TRUE(status.ok()) << status.error_message();
  EXPECT_THAT(server.server().metrics().Scrape(),
              HasSubstr("tryon_jobs_total{code=\"INVALID_ARGUMENT\",type=\"transfer\"} 4"));
}

TEST(ServiceTest, BodyJobsWithoutTemplateOrSurveyAreFailedPreconditionAtOnce) {
  TestServer server;  // no --templates, no --ansur-dir
  ASSERT_TRUE(server.start_status().ok());
  auto client = server.Client();
  grpc::Status status;
  v1::JobRequest adapt;
  adapt.mutable_adapt_body()->set_gender("female");
  v1::SubmitResponse submitted;
  status = client.Submit(adapt, &submitted);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_THAT(status.error_message(), HasSubstr("tryon template import-makehuman"));
  auto stub =
      v1::Tryon::NewStub(grpc::CreateChannel(server.address(), grpc::InsecureChannelCredentials()));
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  v1::PredictRequest predict;
  predict.set_gender("female");
  v1::PredictResponse predicted;
  status = stub->Predict(&context, predict, &predicted);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_THAT(status.error_message(), HasSubstr("--ansur-dir"));
}

TEST(ServiceTest, FitWithoutMeshesIsInvalidArgumentNamingTheField) {
  TestServer server;
  ASSERT_TRUE(server.start_status().ok());
  auto client = server.Client();
  grpc::Status status;
  v1::JobRequest fit;
  fit.mutable_fit();
  RunJob(client, fit, &status);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("fit.reference_body"));
  v1::SubmitResponse response;
  status = client.Submit(fit, &response);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

TEST(ServiceTest, UnknownIdsAreNotFound) {
  TestServer server;
  ASSERT_TRUE(server.start_status().ok());
  auto client = server.Client();
  v1::JobStatus job;
  EXPECT_EQ(client.Get("nope", false, &job).error_code(), grpc::StatusCode::NOT_FOUND);
  v1::CancelResponse cancelled;
  EXPECT_EQ(client.Cancel("nope", &cancelled).error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(client.Watch("nope", [](const v1::JobEvent&) {}).error_code(),
            grpc::StatusCode::NOT_FOUND);
  const mesh::TriMesh source = geometry::MakeTube(8, 4, 50, 400);
  v1::JobRequest request = TransferRequest(source, source, source);
  request.mutable_transfer()->mutable_target()->set_asset_sha256(std::string(64, 'a'));
  grpc::Status status;
  RunJob(client, request, &status);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_THAT(status.error_message(), HasSubstr("upload it again"));
}

TEST(ServiceTest, PutAssetReturnsTheSha256AndJobsCanNameIt) {
  TestServer server;
  ASSERT_TRUE(server.start_status().ok());
  auto client = server.Client();
  const mesh::TriMesh source = geometry::MakeTube(64, 64, 50, 400);  // > 64 KiB of Draco
  const std::string bytes = *mesh::EncodeDraco(source);
  ASSERT_GT(bytes.size(), 64u << 10);
  v1::AssetRef ref;
  ASSERT_TRUE(client.PutAsset(bytes, &ref).ok());
  EXPECT_EQ(ref.sha256(), server::Sha256Hex(bytes));
  EXPECT_EQ(ref.size_bytes(), static_cast<int64_t>(bytes.size()));

  v1::JobRequest request;
  request.mutable_transfer()->mutable_source_reference()->set_asset_sha256(ref.sha256());
  request.mutable_transfer()->add_source_deformed()->set_asset_sha256(ref.sha256());
  request.mutable_transfer()->mutable_target()->set_asset_sha256(ref.sha256());
  grpc::Status status;
  auto events = RunJob(client, request, &status);
  ASSERT_TRUE(status.ok()) << status.error_message();
  // Three references, one decode: the target in "decode" and the pose in "decode_poses" come
  // from the decoded-mesh cache.
  double hits = 0, bytes_decoded = 0;
  for (const auto& e : events) {
    if (e.has_stage_finished() &&
        (e.stage_finished().name() == "decode" || e.stage_finished().name() == "decode_poses")) {
      hits += e.stage_finished().stats().at("cache_hits");
      bytes_decoded += e.stage_finished().stats().at("bytes");
    }
  }
  EXPECT_EQ(hits, 2);
  EXPECT_EQ(bytes_decoded, static_cast<double>(bytes.size()));
}

TEST(ServiceTest, OversizedAssetChunkIsInvalidArgument) {
  TestServer server;
  ASSERT_TRUE(server.start_status().ok());
  auto stub =
      v1::Tryon::NewStub(grpc::CreateChannel(server.address(), grpc::InsecureChannelCredentials()));
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  v1::AssetRef ref;
  auto writer = stub->PutAsset(&context, &ref);
  v1::AssetChunk chunk;
  chunk.set_data(std::string((64 << 10) + 1, 'x'));
  writer->Write(chunk);
  writer->WritesDone();
  grpc::Status status = writer->Finish();
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("chunk"));
}

// A job that runs for seconds and checks its cancel token often: many poses of one mesh, all
// naming one uploaded asset (so the request stays small).
v1::JobRequest LongJob(client::TryonClient& client) {
  const mesh::TriMesh source = geometry::MakeTube(100, 200, 50, 400);
  v1::AssetRef ref;
  EXPECT_TRUE(client.PutAsset(*mesh::EncodeDraco(source), &ref).ok());
  v1::JobRequest request;
  v1::TransferJob* job = request.mutable_transfer();
  job->mutable_source_reference()->set_asset_sha256(ref.sha256());
  job->mutable_target()->set_asset_sha256(ref.sha256());
  for (int i = 0; i < 256; ++i) job->add_source_deformed()->set_asset_sha256(ref.sha256());
  return request;
}

// Waits until the job has started its `stage` (bounded), via Get.
bool WaitForStage(client::TryonClient& client, const std::string& job_id, const std::string& stage,
                  std::chrono::seconds limit = std::chrono::seconds(30)) {
  const auto deadline = Clock::now() + limit;
  while (Clock::now() < deadline) {
    v1::JobStatus job;
    if (!client.Get(job_id, true, &job).ok()) return false;
    for (const auto& s : job.stages()) {
      if (s.name() == stage) return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

// Milliseconds until no worker is busy (bounded at 5 s).
double MsUntilIdle(server::TryonServer& server) {
  const auto start = Clock::now();
  while (server.pool().busy() > 0 && Clock::now() - start < std::chrono::seconds(5)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

TEST(ServiceTest, FullQueueIsResourceExhausted) {
  TestServer server(TestConfig(/*workers=*/1, /*queue_size=*/1));
  ASSERT_TRUE(server.start_status().ok());
  auto client = server.Client();
  const v1::JobRequest request = LongJob(client);
  v1::SubmitResponse running, queued, refused;
  ASSERT_TRUE(client.Submit(request, &running).ok());
  // After "prepare" the job is in its pose loop, which checks the token between poses (the
  // factorisation itself cannot be interrupted).
  ASSERT_TRUE(WaitForStage(client, running.job_id(), "prepare"));
  ASSERT_TRUE(client.Submit(request, &queued).ok());
  EXPECT_EQ(queued.queue_position(), 0);
  grpc::Status status = client.Submit(request, &refused);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_THAT(status.error_message(), HasSubstr("queue is full"));

  // Cancelling the queued job ends it at once; the running one at its next check.
  v1::CancelResponse cancelled;
  ASSERT_TRUE(client.Cancel(queued.job_id(), &cancelled).ok());
  EXPECT_EQ(cancelled.state(), v1::JOB_STATE_CANCELLED);
  ASSERT_TRUE(client.Cancel(running.job_id(), &cancelled).ok());
  EXPECT_LT(MsUntilIdle(server.server()), 200 * kTimingScale);
  EXPECT_THAT(
      server.server().metrics().Scrape(),
      HasSubstr("tryon_rpc_rejected_total{code=\"RESOURCE_EXHAUSTED\",method=\"Submit\"} 1"));
}

TEST(ServiceTest, CancelledJobFreesItsWorkerWithin200Ms) {
  TestServer server(TestConfig(/*workers=*/1));
  ASSERT_TRUE(server.start_status().ok());
  auto client = server.Client();
  v1::SubmitResponse submitted;
  ASSERT_TRUE(client.Submit(LongJob(client), &submitted).ok());
  ASSERT_TRUE(WaitForStage(client, submitted.job_id(), "prepare"));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));  // well inside the pose loop
  v1::CancelResponse cancelled;
  ASSERT_TRUE(client.Cancel(submitted.job_id(), &cancelled).ok());
  const double ms = MsUntilIdle(server.server());
  EXPECT_LT(ms, 200 * kTimingScale);
  std::printf("worker freed %.1f ms after Cancel\n", ms);
  v1::JobStatus job;
  ASSERT_TRUE(client.Get(submitted.job_id(), false, &job).ok());
  EXPECT_EQ(job.state(), v1::JOB_STATE_CANCELLED);
  EXPECT_EQ(job.error().code_name(), "CANCELLED");
}

TEST(ServiceTest, ExpiredJobFreesItsWorkerWithin200Ms) {
  TestServer server(TestConfig(/*workers=*/1));
  ASSERT_TRUE(server.start_status().ok());
  auto client = server.Client();
  v1::JobRequest request = LongJob(client);
  request.set_timeout_ms(700);
  v1::SubmitResponse submitted;
  const auto start = Clock::now();
  ASSERT_TRUE(client.Submit(request, &submitted).ok());
  std::this_thread::sleep_until(start + std::chrono::milliseconds(700));
  const double ms = MsUntilIdle(server.server());
  EXPECT_LT(ms, 200 * kTimingScale);
  std::printf("worker freed %.1f ms after the deadline\n", ms);
  v1::JobStatus job;
  ASSERT_TRUE(client.Get(submitted.job_id(), false, &job).ok());
  EXPECT_EQ(job.error().code_name(), "DEADLINE_EXCEEDED");
}

TEST(ServiceTest, ClientCancellingRunCancelsTheJob) {
  TestServer server(TestConfig(/*workers=*/1));
  ASSERT_TRUE(server.start_status().ok());
  auto client = server.Client();
  const v1::JobRequest request = LongJob(client);
  grpc::ClientContext context;
  std::atomic<bool> cancelled_at_set{false};
  Clock::time_point cancelled_at;
  grpc::Status status = client.Run(
      request,
      [&](const v1::JobEvent& e) {
        if (e.has_stage_finished() && e.stage_finished().name() == "prepare") {
          cancelled_at = Clock::now();
          cancelled_at_set = true;
          context.TryCancel();
        }
      },
      &context);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::CANCELLED);
  ASSERT_TRUE(cancelled_at_set);
  MsUntilIdle(server.server());
  const double ms = std::chrono::duration<double, std::milli>(Clock::now() - cancelled_at).count();
  EXPECT_LT(ms, 200 * kTimingScale);
}

// Idempotent submits: a retry with the same request_id and request gets the job it made, by
// Submit or Run, also when retries race; another request with that id is ALREADY_EXISTS.
TEST(ServiceTest, RetriesWithTheSameRequestIdGetTheSameJob) {
  TestServer server;
  ASSERT_TRUE(server.start_status().ok());
  auto client = server.Client();
  const mesh::TriMesh source = geometry::MakeTube(16, 8, 50, 400);
  v1::JobRequest request =
      TransferRequest(source, Mapped(source, Similarity(), Eigen::Vector3d::Zero()), source);
  request.set_request_id("order-1234");
  v1::SubmitResponse first, again;
  ASSERT_TRUE(client.Submit(request, &first).ok());
  EXPECT_FALSE(first.existing());
  ASSERT_TRUE(client.Submit(request, &again).ok());
  EXPECT_TRUE(again.existing());
  EXPECT_EQ(again.job_id(), first.job_id());
  // Run with the same id attaches to that job and streams it to its result.
  grpc::Status status;
  const std::vector<v1::JobEvent> events = RunJob(client, request, &status);
  ASSERT_TRUE(status.ok()) << status.error_message();
  ASSERT_FALSE(events.empty());
  EXPECT_EQ(events.back().job_id(), first.job_id());
  EXPECT_TRUE(events.back().has_result());
  // The same id with another request.
  v1::JobRequest other = request;
  other.set_timeout_ms(12345);
  v1::SubmitResponse refused;
  status = client.Submit(other, &refused);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::ALREADY_EXISTS);
  EXPECT_THAT(status.error_message(), HasSubstr(first.job_id()));
  // Another id is another job; an id over 128 bytes is refused.
  other.set_request_id("order-1235");
  v1::SubmitResponse second;
  ASSERT_TRUE(client.Submit(other, &second).ok());
  EXPECT_NE(second.job_id(), first.job_id());
  other.set_request_id(std::string(129, 'x'));
  EXPECT_EQ(client.Submit(other, &refused).error_code(), grpc::StatusCode::INVALID_ARGUMENT);

  // Four retries racing: one job, made once.
  request.set_request_id("order-race");
  std::vector<v1::SubmitResponse> responses(4);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] { EXPECT_TRUE(client.Submit(request, &responses[t]).ok()); });
  }
  for (std::thread& thread : threads) thread.join();
  int made = 0;
  for (const v1::SubmitResponse& r : responses) {
    EXPECT_EQ(r.job_id(), responses[0].job_id());
    made += r.existing() ? 0 : 1;
  }
  EXPECT_EQ(made, 1);
}

// With a request_id, a Run stream that drops does not cancel the job: the retry attaches to it.
TEST(ServiceTest, ADroppedRunWithARequestIdLeavesItsJobRunning) {
  TestServer server(TestConfig(/*workers=*/1));
  ASSERT_TRUE(server.start_status().ok());
  auto client = server.Client();
  v1::JobRequest request = LongJob(client);
  request.set_request_id("long-1");
  grpc::ClientContext context;
  std::string job_id;
  grpc::Status status = client.Run(
      request,
      [&](const v1::JobEvent& e) {
        job_id = e.job_id();
        if (e.has_stage_finished() && e.stage_finished().name() == "prepare") context.TryCancel();
      },
      &context);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::CANCELLED);
  ASSERT_FALSE(job_id.empty());
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  v1::JobStatus state;
  status = client.Get(job_id, true, &state);
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_NE(state.state(), v1::JOB_STATE_CANCELLED);
  v1::SubmitResponse retry;
  ASSERT_TRUE(client.Submit(request, &retry).ok());
  EXPECT_TRUE(retry.existing());
  EXPECT_EQ(retry.job_id(), job_id);
  v1::CancelResponse cancelled;
  EXPECT_TRUE(client.Cancel(job_id, &cancelled).ok());  // so the test ends without waiting
}

TEST(ServiceTest, RunDeadlineCancelsTheJob) {
  TestServer server(TestConfig(/*workers=*/1));
  ASSERT_TRUE(server.start_status().ok());
  auto setup = server.Client();
  const v1::JobRequest request = LongJob(setup);
  auto client = server.Client(std::chrono::milliseconds(800));
  grpc::Status status = client.Run(request, [](const v1::JobEvent&) {});
  EXPECT_EQ(status.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED);
  EXPECT_LT(MsUntilIdle(server.server()), 200 * kTimingScale);
}

grpc::health::v1::HealthCheckResponse::ServingStatus Health(const std::string& address) {
  auto stub = grpc::health::v1::Health::NewStub(
      grpc::CreateChannel(address, grpc::InsecureChannelCredentials()));
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(2));
  grpc::health::v1::HealthCheckRequest request;
  grpc::health::v1::HealthCheckResponse response;
  if (!stub->Check(&context, request, &response).ok()) {
    return grpc::health::v1::HealthCheckResponse::UNKNOWN;
  }
  return response.status();
}

TEST(ServiceTest, DrainTurnsHealthNotServingRefusesNewJobsAndCancelsAfterGrace) {
  TestServer server(TestConfig(/*workers=*/1));
  ASSERT_TRUE(server.start_status().ok());
  EXPECT_EQ(Health(server.address()), grpc::health::v1::HealthCheckResponse::SERVING);
  auto client = server.Client();
  const v1::JobRequest request = LongJob(client);
  v1::SubmitResponse submitted;
  ASSERT_TRUE(client.Submit(request, &submitted).ok());
  ASSERT_TRUE(WaitForStage(client, submitted.job_id(), "decode"));

  std::thread drain([&] { server.server().Drain(std::chrono::milliseconds(500)); });
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(Health(server.address()), grpc::health::v1::HealthCheckResponse::NOT_SERVING);
  v1::SubmitResponse refused;
  EXPECT_EQ(client.Submit(request, &refused).error_code(), grpc::StatusCode::UNAVAILABLE);
  v1::JobStatus job;
  ASSERT_TRUE(client.Get(submitted.job_id(), true, &job).ok());  // still served while draining
  drain.join();
  EXPECT_EQ(server.server().pool().busy(), 0);
}

std::string HttpGet(int port, const std::string& path) {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
    close(fd);
    return "";
  }
  const std::string request = "GET " + path + " HTTP/1.0\r\nHost: localhost\r\n\r\n";
  (void)!write(fd, request.data(), request.size());
  std::string response;
  char buffer[4096];
  ssize_t n;
  while ((n = read(fd, buffer, sizeof(buffer))) > 0) response.append(buffer, n);
  close(fd);
  return response;
}

TEST(ServiceTest, MetricsEndpointServesTheDocumentedSeriesAndPassesPromtool) {
  TestServer server(TestConfig(2, 16, /*serve_metrics=*/true));
  ASSERT_TRUE(server.start_status().ok());
  const mesh::TriMesh source = geometry::MakeTube(16, 8, 50, 400);
  auto client = server.Client();
  grpc::Status status;
  RunJob(client, TransferRequest(source, source, source), &status);
  ASSERT_TRUE(status.ok());
  const std::string response = HttpGet(server.server().metrics_port(), "/metrics");
  for (const char* series :
       {"tryon_jobs_total{code=\"OK\",type=\"transfer\"} 1", "tryon_job_duration_seconds_bucket",
        "tryon_stage_duration_seconds_bucket{stage=\"prepare\",type=\"transfer\"",
        "tryon_queue_wait_seconds_count 1", "tryon_queue_depth 0", "tryon_workers_busy",
        "tryon_cache_bytes{cache=\"solvers\"}", "tryon_cache_misses_total{cache=\"solvers\"} 1"}) {
    EXPECT_THAT(response, HasSubstr(series));
  }
  if (access("/usr/bin/promtool", X_OK) != 0) GTEST_SKIP() << "promtool not installed";
  const std::string body = response.substr(response.find("\r\n\r\n") + 4);
  FILE* promtool = popen("/usr/bin/promtool check metrics > /tmp/tryon_promtool.txt 2>&1", "w");
  ASSERT_NE(promtool, nullptr);
  fwrite(body.data(), 1, body.size(), promtool);
  const int rc = pclose(promtool);
  EXPECT_EQ(rc, 0) << "promtool check metrics failed; see /tmp/tryon_promtool.txt";
}

TEST(ServiceTest, PortInUseIsAClearStartError) {
  TestServer first(TestConfig(2, 16, /*serve_metrics=*/true));
  ASSERT_TRUE(first.start_status().ok());
  server::ServerConfig config = TestConfig();
  config.metrics_listen = "127.0.0.1:" + std::to_string(first.server().metrics_port());
  server::TryonServer second(config);
  const absl::Status status = second.Start();
  EXPECT_FALSE(status.ok());
  EXPECT_THAT(std::string(status.message()), HasSubstr("cannot serve metrics"));
}

}  // namespace
}  // namespace tryon::testing
