// OutputOptions.raw_positions: transfer results as raw float32 positions, no Draco bytes.

#include <cstring>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/geometry/primitives.h"
#include "core/mesh/draco_codec.h"
#include "tests/server/test_server.h"

namespace tryon::testing {
namespace {

using ::testing::HasSubstr;

mesh::TriMesh Shifted(const mesh::TriMesh& m, double dz) {
  mesh::TriMesh out = m;
  out.positions.col(2).array() += dz;
  return out;
}

v1::JobResult RunOk(client::TryonClient& client, const v1::JobRequest& request) {
  v1::JobResult result;
  grpc::Status status = client.Run(request, [&](const v1::JobEvent& e) {
    if (e.has_result()) result = e.result();
  });
  EXPECT_TRUE(status.ok()) << status.error_message();
  return result;
}

// Raw positions are the Draco result's positions bit for bit (both are the solve rounded to
// float32), in the target's vertex order, and the encode stage still reports.
TEST(RawOutputTest, RawPositionsEqualTheDracoResult) {
  TestServer server;
  ASSERT_TRUE(server.start_status().ok()) << server.start_status();
  auto client = server.Client();
  const mesh::TriMesh source = geometry::MakeTube(20, 16, 50, 400);
  const mesh::TriMesh target = geometry::MakeTube(20, 16, 65, 380);  // same topology
  v1::JobRequest request = TransferRequest(source, Shifted(source, 12.5), target);
  const v1::JobResult draco = RunOk(client, request);
  request.mutable_output()->set_raw_positions(true);
  const v1::JobResult raw = RunOk(client, request);
  ASSERT_EQ(draco.meshes_size(), 1);
  ASSERT_EQ(raw.meshes_size(), 1);
  const v1::MeshOutput& out = raw.meshes(0);
  EXPECT_EQ(out.name(), "result");
  EXPECT_TRUE(out.draco().empty());
  EXPECT_EQ(out.num_vertices(), target.num_vertices());
  EXPECT_EQ(out.num_faces(), target.num_faces());
  ASSERT_EQ(out.positions_f32().size(), static_cast<size_t>(target.num_vertices()) * 12);
  auto decoded = mesh::DecodeDraco(draco.meshes(0).draco(), "result");
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  int differing = 0;
  for (int v = 0; v < target.num_vertices(); ++v) {
    for (int k = 0; k < 3; ++k) {
      float value;
      std::memcpy(&value, out.positions_f32().data() + (3 * v + k) * sizeof(float), sizeof(float));
      differing += static_cast<double>(value) != decoded->positions(v, k);
    }
  }
  EXPECT_EQ(differing, 0);
  // A z shift of the source moves the target by the same shift: a check of the values' layout
  // (x y z per vertex) on the raw bytes themselves.
  float z0;
  std::memcpy(&z0, out.positions_f32().data() + 2 * sizeof(float), sizeof(float));
  EXPECT_NEAR(z0, target.positions(0, 2) + 12.5, 1e-3);
  std::vector<std::string> stages;
  for (const v1::StageTiming& s : raw.stages()) stages.push_back(s.name());
  EXPECT_THAT(stages, ::testing::Contains("encode"));
}

TEST(RawOutputTest, RefusedWithQuantizationOrForOtherJobs) {
  TestServer server;
  ASSERT_TRUE(server.start_status().ok()) << server.start_status();
  auto client = server.Client();
  const mesh::TriMesh source = geometry::MakeTube(8, 6, 50, 400);
  v1::JobRequest quantized = TransferRequest(source, source, source);
  quantized.mutable_output()->set_raw_positions(true);
  quantized.mutable_output()->set_position_quantization_bits(12);
  grpc::Status status = client.Run(quantized, [](const v1::JobEvent&) {});
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("position_quantization_bits"));

  v1::JobRequest fit;
  fit.mutable_fit();
  *fit.mutable_fit()->mutable_reference_body() = quantized.transfer().source_reference();
  *fit.mutable_fit()->mutable_garment() = quantized.transfer().source_reference();
  *fit.mutable_fit()->mutable_target_body() = quantized.transfer().source_reference();
  fit.mutable_output()->set_raw_positions(true);
  status = client.Run(fit, [](const v1::JobEvent&) {});
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("transfer jobs only"));
}

}  // namespace
}  // namespace tryon::testing
