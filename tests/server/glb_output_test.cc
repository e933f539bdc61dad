// OutputOptions.format = MESH_FORMAT_GLB: results as glTF 2.0 binaries, with the job's figures.

#include <cstring>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/geometry/primitives.h"
#include "core/mesh/draco_codec.h"
#include "core/mesh/gltf_codec.h"
#include "tests/server/test_server.h"

namespace tryon::testing {
namespace {

using ::testing::HasSubstr;

v1::JobResult RunOk(client::TryonClient& client, const v1::JobRequest& request) {
  v1::JobResult result;
  grpc::Status status = client.Run(request, [&](const v1::JobEvent& e) {
    if (e.has_result()) result = e.result();
  });
  EXPECT_TRUE(status.ok()) << status.error_message();
  return result;
}

// The JSON chunk of a .glb, read by the test (glTF 2.0 §4.4).
nlohmann::json JsonChunk(const std::string& glb) {
  uint32_t length = 0;
  std::memcpy(&length, glb.data() + 12, 4);
  return nlohmann::json::parse(glb.substr(20, length));
}

// A transfer's .glb holds the Draco result's geometry (in metres, within the 14-bit quantization
// of a 0.4 m tube: 0.03 mm), no Draco bytes beside it, and the job's quality and stage timings
// in its extras; the plain variant has no Draco extension.
TEST(GlbOutputTest, TransferResultsAsGlbCarryTheJobsFigures) {
  TestServer server;
  ASSERT_TRUE(server.start_status().ok()) << server.start_status();
  auto client = server.Client();
  const mesh::TriMesh source = geometry::MakeTube(20, 16, 50, 400);
  const mesh::TriMesh target = geometry::MakeTube(20, 16, 65, 380);
  mesh::TriMesh shifted = source;
  shifted.positions.col(2).array() += 12.5;
  v1::JobRequest request = TransferRequest(source, shifted, target);
  const v1::JobResult draco = RunOk(client, request);
  request.mutable_output()->set_format(v1::MESH_FORMAT_GLB);
  const v1::JobResult glb = RunOk(client, request);
  ASSERT_EQ(glb.meshes_size(), 1);
  const v1::MeshOutput& out = glb.meshes(0);
  EXPECT_TRUE(out.draco().empty());
  ASSERT_TRUE(mesh::LooksLikeGlb(out.glb()));
  EXPECT_EQ(out.num_vertices(), target.num_vertices());
  auto expected = mesh::DecodeDraco(draco.meshes(0).draco(), "draco");
  ASSERT_TRUE(expected.ok()) << expected.status();
  auto decoded = mesh::DecodeGlb(out.glb(), "glb");
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  EXPECT_EQ(decoded->num_faces(), target.num_faces());
  // The result's vertices, matched by nearest position (glTF orders them its own way).
  double worst = 0;
  for (int v = 0; v < expected->num_vertices(); v += 7) {
    double best = 1e18;
    for (int w = 0; w < decoded->num_vertices(); ++w) {
      best = std::min(best, (decoded->positions.row(w) - expected->positions.row(v)).norm());
    }
    worst = std::max(worst, best);
  }
  EXPECT_LT(worst, 0.05);
  const nlohmann::json json = JsonChunk(out.glb());
  EXPECT_THAT(json["extensionsRequired"].dump(), HasSubstr("KHR_draco_mesh_compression"));
  const nlohmann::json& extras = json["extras"]["tryon"];
  EXPECT_EQ(extras["job_type"], "transfer");
  EXPECT_TRUE(extras["result"]["quality"].contains("mean_vertex_motion"));
  std::vector<std::string> stages;
  for (const auto& s : extras["result"]["stages"]) stages.push_back(s["name"]);
  EXPECT_THAT(stages, ::testing::Contains("encode"));
  EXPECT_THAT(stages, ::testing::Contains("transfer"));

  request.mutable_output()->set_glb_uncompressed(true);
  const v1::JobResult plain = RunOk(client, request);
  ASSERT_EQ(plain.meshes_size(), 1);
  EXPECT_FALSE(JsonChunk(plain.meshes(0).glb()).contains("extensionsRequired"));
  EXPECT_GT(plain.meshes(0).glb().size(), 3 * out.glb().size());
}

TEST(GlbOutputTest, BadCombinationsAreRefusedNamingTheField) {
  TestServer server;
  ASSERT_TRUE(server.start_status().ok()) << server.start_status();
  auto client = server.Client();
  const mesh::TriMesh tube = geometry::MakeTube(8, 6, 50, 400);
  v1::JobRequest request = TransferRequest(tube, tube, tube);
  auto refused = [&](const v1::JobRequest& r, const std::string& what) {
    grpc::Status status = client.Run(r, [](const v1::JobEvent&) {});
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << what;
    EXPECT_THAT(status.error_message(), HasSubstr(what));
  };
  v1::JobRequest raw = request;
  raw.mutable_output()->set_format(v1::MESH_FORMAT_GLB);
  raw.mutable_output()->set_raw_positions(true);
  refused(raw, "raw_positions");
  v1::JobRequest uncompressed = request;
  uncompressed.mutable_output()->set_glb_uncompressed(true);
  refused(uncompressed, "glb_uncompressed");
  v1::JobRequest unknown = request;
  unknown.mutable_output()->set_format(static_cast<v1::MeshFormat>(7));
  refused(unknown, "output.format");
  v1::JobRequest with_body = request;  // a transfer has no body to show
  with_body.mutable_output()->set_format(v1::MESH_FORMAT_GLB);
  with_body.mutable_output()->set_glb_with_body(true);
  refused(with_body, "glb_with_body");
}

}  // namespace
}  // namespace tryon::testing
