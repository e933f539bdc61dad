// DracoResultEncoder: EncodeDraco split into a layout made ahead of the positions and the coding.

#include <string>

#include <gtest/gtest.h>

#include "core/geometry/primitives.h"
#include "core/mesh/draco_codec.h"
#include "core/mesh/obj_io.h"
#include "tests/test_data.h"

namespace tryon::mesh {
namespace {

TriMesh WithNewPositions(const TriMesh& m) {
  TriMesh out = m;
  out.name = "result";
  out.positions = m.positions * 1.25;
  out.positions.col(1).array() += 7.5;
  return out;
}

TriMesh Tube() {
  TriMesh m = geometry::MakeTube(14, 9, 50, 600);
  m.vertex_attributes["weight"] = m.positions.leftCols(2) * 0.5;
  m.metadata["units"] = "mm";
  return m;
}

TEST(DracoResultEncoder, SameBytesAsEncodeDraco) {
  const TriMesh topology = Tube();
  const TriMesh result = WithNewPositions(topology);
  for (bool compressed : {true, false}) {
    SCOPED_TRACE(compressed ? "compressed" : "raw attributes");
    DracoEncodeOptions options;
    options.compress_attributes = compressed;
    auto encoder = DracoResultEncoder::Create(topology, options);
    ASSERT_TRUE(encoder.ok()) << encoder.status();
    ASSERT_TRUE((*encoder)->Matches(result));
    auto bytes = (*encoder)->Encode(result);
    ASSERT_TRUE(bytes.ok()) << bytes.status();
    auto expected = EncodeDraco(result, options);
    ASSERT_TRUE(expected.ok()) << expected.status();
    EXPECT_EQ(*bytes, *expected);
    // Once only.
    EXPECT_FALSE((*encoder)->Matches(result));
    EXPECT_EQ((*encoder)->Encode(result).status().code(), absl::StatusCode::kInvalidArgument);
  }
}

TEST(DracoResultEncoder, RefusesAnotherTopology) {
  const TriMesh topology = Tube();
  auto encoder = DracoResultEncoder::Create(topology);
  ASSERT_TRUE(encoder.ok()) << encoder.status();
  TriMesh flipped = WithNewPositions(topology);
  std::swap(flipped.faces(0, 1), flipped.faces(0, 2));
  EXPECT_FALSE((*encoder)->Matches(flipped));
  TriMesh relabelled = WithNewPositions(topology);
  relabelled.face_labels[3] = 1 - relabelled.face_labels[3];
  EXPECT_FALSE((*encoder)->Matches(relabelled));
  TriMesh with_normals = WithNewPositions(topology);
  with_normals.normals = with_normals.positions.rowwise().normalized();
  EXPECT_FALSE((*encoder)->Matches(with_normals));
  TriMesh retagged = WithNewPositions(topology);
  retagged.metadata["units"] = "cm";
  EXPECT_FALSE((*encoder)->Matches(retagged));
  EXPECT_EQ((*encoder)->Encode(flipped).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE((*encoder)->Encode(WithNewPositions(topology)).ok());  // still unused
}

TEST(DracoResultEncoder, RefusesWhatEncodeDracoRefuses) {
  TriMesh empty = Tube();
  empty.faces.resize(0, 3);
  empty.uv_faces.resize(0, 3);
  empty.face_labels.resize(0);
  EXPECT_EQ(DracoResultEncoder::Create(empty).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(DracoResultEncoderRealData, MakeHumanBaseMeshSameBytes) {
  TRYON_REQUIRE_DATA("makehuman/base.obj");
  auto parsed = ReadObj(tryon::testing::DataPath("makehuman/base.obj"));  // decimetres
  ASSERT_TRUE(parsed.ok()) << parsed.status();
  const TriMesh result = WithNewPositions(*parsed);
  ASSERT_EQ(result.num_vertices(), 19158);
  auto encoder = DracoResultEncoder::Create(*parsed);
  ASSERT_TRUE(encoder.ok()) << encoder.status();
  auto bytes = (*encoder)->Encode(result);
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  EXPECT_EQ(*bytes, *EncodeDraco(result));
  auto decoded = DecodeDraco(*bytes, "result");
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  EXPECT_EQ(decoded->num_vertices(), 19158);
  EXPECT_EQ(decoded->faces, result.faces);
}

}  // namespace
}  // namespace tryon::mesh
