// DracoEncodeOptions::compress_attributes = false: the values are stored without Draco's
// prediction and entropy coding; everything the default layout keeps must still come back.

#include <string>

#include <gtest/gtest.h>

#include "core/geometry/primitives.h"
#include "core/mesh/draco_codec.h"
#include "core/mesh/obj_io.h"
#include "tests/test_data.h"

namespace tryon::mesh {
namespace {

double F32(double x) { return static_cast<double>(static_cast<float>(x)); }

std::string EncodeOrDie(const TriMesh& m, const DracoEncodeOptions& options) {
  auto bytes = EncodeDraco(m, options);
  EXPECT_TRUE(bytes.ok()) << bytes.status();
  return bytes.ok() ? *bytes : std::string();
}

// A tube (per-wedge uvs with a seam, two panel labels) plus normals, a vertex attribute and
// metadata: every kind of data the tryon layout carries.
TriMesh Everything() {
  TriMesh m = geometry::MakeTube(12, 9, 50, 600);
  m.name = "tube";
  m.normals = m.positions.rowwise().normalized();
  m.vertex_attributes["weight"] = m.positions.leftCols(2) * (1.0 / 3.0);
  m.metadata["units"] = "mm";
  m.metadata["empty"] = "";
  return m;
}

TEST(DracoUncompressed, RoundTripKeepsEverythingInOrder) {
  const TriMesh m = Everything();
  ASSERT_TRUE(m.has_uvs());
  DracoEncodeOptions options;
  options.compress_attributes = false;
  auto decoded = DecodeDraco(EncodeOrDie(m, options), "result");
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  const TriMesh& d = *decoded;
  ASSERT_EQ(d.num_vertices(), m.num_vertices());
  for (int v = 0; v < m.num_vertices(); ++v) {
    for (int k = 0; k < 3; ++k) {
      ASSERT_EQ(d.positions(v, k), F32(m.positions(v, k))) << "vertex " << v;
      ASSERT_EQ(d.normals(v, k), F32(m.normals(v, k))) << "vertex " << v;
    }
    for (int c = 0; c < 2; ++c) {
      ASSERT_EQ(d.vertex_attributes.at("weight")(v, c),
                F32(m.vertex_attributes.at("weight")(v, c)));
    }
  }
  EXPECT_EQ(d.faces, m.faces);
  EXPECT_EQ(d.uv_faces, m.uv_faces);
  ASSERT_EQ(d.uvs.rows(), m.uvs.rows());
  for (int t = 0; t < m.uvs.rows(); ++t) {
    EXPECT_EQ(d.uvs(t, 0), F32(m.uvs(t, 0)));
    EXPECT_EQ(d.uvs(t, 1), F32(m.uvs(t, 1)));
  }
  EXPECT_EQ(d.face_labels, m.face_labels);
  EXPECT_EQ(d.label_names, m.label_names);
  EXPECT_EQ(d.metadata, m.metadata);
}

// The same bytes whether or not the option is named, when it is left on.
TEST(DracoUncompressed, DefaultIsCompressed) {
  const TriMesh m = Everything();
  DracoEncodeOptions on, off;
  off.compress_attributes = false;
  EXPECT_EQ(EncodeOrDie(m, on), EncodeOrDie(m, DracoEncodeOptions{}));
  EXPECT_GT(EncodeOrDie(m, off).size(), EncodeOrDie(m, on).size());
}

TEST(DracoUncompressedRealData, MakeHumanBaseMeshExactAndSize) {
  TRYON_REQUIRE_DATA("makehuman/base.obj");
  auto parsed = ReadObj(tryon::testing::DataPath("makehuman/base.obj"));
  ASSERT_TRUE(parsed.ok()) << parsed.status();
  const TriMesh& m = *parsed;  // decimetres (the README): exactness does not depend on units
  DracoEncodeOptions compressed, raw;
  raw.compress_attributes = false;
  const std::string small = EncodeOrDie(m, compressed);
  const std::string big = EncodeOrDie(m, raw);
  auto decoded = DecodeDraco(big, "base");
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  ASSERT_EQ(decoded->num_vertices(), 19158);
  int differing = 0;
  for (int v = 0; v < m.num_vertices(); ++v) {
    for (int k = 0; k < 3; ++k) differing += decoded->positions(v, k) != F32(m.positions(v, k));
  }
  EXPECT_EQ(differing, 0);
  EXPECT_EQ(decoded->faces, m.faces);
  // Lossless positions dominate both files (raw float32 either way); what grows is the ids and
  // uv rows left unpacked. Measured 1.15-1.2x on the 100k-triangle tube; 1.5x would mean the
  // positions lost their coding too.
  const double ratio = static_cast<double>(big.size()) / static_cast<double>(small.size());
  std::printf("base.obj lossless: %zu bytes compressed, %zu uncompressed (%.2fx)\n", small.size(),
              big.size(), ratio);
  EXPECT_GT(ratio, 1.0);
  EXPECT_LT(ratio, 1.5);
}

}  // namespace
}  // namespace tryon::mesh
