#include "core/mesh/gltf_codec.h"

#include <cstdint>
#include <cstring>
#include <set>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/mesh/obj_io.h"
#include "tests/test_data.h"

namespace tryon::mesh {
namespace {

using ::testing::HasSubstr;

// Two panels of a square, each two triangles, with a UV seam between them (per-wedge UVs).
TriMesh TwoPanels() {
  TriMesh m;
  m.name = "two_panels";
  m.positions.resize(6, 3);
  m.positions << 0, 0, 0, 100, 0, 0, 200, 0, 0, 0, 100, 0, 100, 100, 0, 200, 100, 0;
  m.faces.resize(4, 3);
  m.faces << 0, 1, 4, 0, 4, 3, 1, 2, 5, 1, 5, 4;
  m.uvs.resize(8, 2);
  m.uvs << 0, 0, 0.5, 0, 0.5, 1, 0, 1,  // left panel
      0.6, 0, 1, 0, 1, 1, 0.6, 1;       // right panel: its own copy of the shared edge
  m.uv_faces.resize(4, 3);
  m.uv_faces << 0, 1, 2, 0, 2, 3, 4, 5, 6, 4, 6, 7;
  m.face_labels = {0, 0, 1, 1};
  m.label_names = {"front", "back"};
  m.normals = Positions::Zero(6, 3);
  m.normals.col(2).setOnes();
  return m;
}

uint32_t U32(const std::string& bytes, size_t at) {
  uint32_t v = 0;
  std::memcpy(&v, bytes.data() + at, 4);
  return v;
}

// The JSON chunk of a .glb, read by the test itself (glTF 2.0 §4.4: 12-byte header, then chunks).
nlohmann::json JsonChunk(const std::string& glb) {
  EXPECT_EQ(U32(glb, 0), 0x46546C67u);
  EXPECT_EQ(U32(glb, 8), glb.size());
  EXPECT_EQ(U32(glb, 16), 0x4E4F534Au);
  return nlohmann::json::parse(glb.substr(20, U32(glb, 12)));
}

TEST(GltfCodecTest, PlainRoundTripKeepsGeometryUvsAndPanels) {
  const TriMesh m = TwoPanels();
  GlbOptions plain;
  plain.draco = false;
  auto glb = EncodeGlb(m, plain);
  ASSERT_TRUE(glb.ok()) << glb.status();
  const nlohmann::json json = JsonChunk(*glb);
  EXPECT_FALSE(json.contains("extensionsUsed"));
  ASSERT_EQ(json["meshes"].size(), 1u);
  EXPECT_EQ(json["meshes"][0]["primitives"].size(), 2u);  // one per panel
  std::set<std::string> materials;
  for (const auto& mat : json["materials"]) materials.insert(mat["name"].get<std::string>());
  EXPECT_EQ(materials, (std::set<std::string>{"front", "back"}));
  // Positions in metres: the square is 0.2 m wide.
  const auto& position =
      json["accessors"][json["meshes"][0]["primitives"][0]["attributes"]["POSITION"].get<int>()];
  EXPECT_NEAR(position["max"][0].get<double>(), 0.1, 1e-6);

  auto back = DecodeGlb(*glb, "back");
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->num_vertices(), 6);  // the seam copies welded again
  EXPECT_EQ(back->num_faces(), 4);
  ASSERT_TRUE(back->has_face_labels());
  // Each face's label and UVs, matched by its vertex positions.
  for (int f = 0; f < 4; ++f) {
    const Eigen::Vector3d centroid =
        (m.positions.row(m.faces(f, 0)) + m.positions.row(m.faces(f, 1)) +
         m.positions.row(m.faces(f, 2))) /
        3.0;
    int found = -1;
    for (int g = 0; g < back->num_faces(); ++g) {
      const Eigen::Vector3d c =
          (back->positions.row(back->faces(g, 0)) + back->positions.row(back->faces(g, 1)) +
           back->positions.row(back->faces(g, 2))) /
          3.0;
      if ((c - centroid).norm() < 1e-3) found = g;
    }
    ASSERT_GE(found, 0) << f;
    EXPECT_EQ(back->label_names[back->face_labels[found]], m.label_names[m.face_labels[f]]);
    for (int k = 0; k < 3; ++k) {
      const int v = back->faces(found, k);
      int original = -1;
      for (int j = 0; j < 3; ++j) {
        if ((m.positions.row(m.faces(f, j)) - back->positions.row(v)).norm() < 1e-3) original = j;
      }
      ASSERT_GE(original, 0);
      EXPECT_NEAR(back->uvs(back->uv_faces(found, k), 0), m.uvs(m.uv_faces(f, original), 0), 1e-6);
      EXPECT_NEAR(back->uvs(back->uv_faces(found, k), 1), m.uvs(m.uv_faces(f, original), 1), 1e-6);
    }
  }
}

// The plain file read by the test itself: every glTF vertex's _VERTEX_ID names a vertex of the
// mesh, at that vertex's position in metres, and every vertex is named (a seam copy carries its
// vertex's id). A writer that lost the order or the ids fails here.
TEST(GltfCodecTest, VertexIdsNameEachGltfVertexsVertex) {
  const TriMesh m = TwoPanels();
  GlbOptions plain;
  plain.draco = false;
  auto glb = EncodeGlb(m, plain);
  ASSERT_TRUE(glb.ok()) << glb.status();
  const nlohmann::json json = JsonChunk(*glb);
  const size_t bin = 20 + U32(*glb, 12) + 8;
  auto floats = [&](int accessor_index, int components, size_t i, int k) {
    const auto& accessor = json["accessors"][accessor_index];
    const auto& view = json["bufferViews"][accessor["bufferView"].get<int>()];
    const size_t offset = view.value("byteOffset", 0) + accessor.value("byteOffset", 0);
    float value;
    std::memcpy(&value, glb->data() + bin + offset + 4 * (components * i + k), 4);
    return value;
  };
  std::set<int> named;
  for (const auto& primitive : json["meshes"][0]["primitives"]) {
    ASSERT_TRUE(primitive["attributes"].contains("_VERTEX_ID"));
    const int ids = primitive["attributes"]["_VERTEX_ID"].get<int>();
    const int xyz = primitive["attributes"]["POSITION"].get<int>();
    const size_t count = json["accessors"][ids]["count"].get<size_t>();
    for (size_t i = 0; i < count; ++i) {
      const int v = static_cast<int>(floats(ids, 1, i, 0));
      ASSERT_GE(v, 0);
      ASSERT_LT(v, m.num_vertices());
      named.insert(v);
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(floats(xyz, 3, i, k), m.positions(v, k) * 1e-3, 1e-7);
    }
  }
  EXPECT_EQ(named.size(), 6u);
}

TEST(GltfCodecTest, DracoCompressedByDefault) {
  const TriMesh m = TwoPanels();
  auto glb = EncodeGlb(m);
  ASSERT_TRUE(glb.ok()) << glb.status();
  const nlohmann::json json = JsonChunk(*glb);
  ASSERT_TRUE(json.contains("extensionsRequired"));
  EXPECT_THAT(json["extensionsRequired"].dump(), HasSubstr("KHR_draco_mesh_compression"));
  auto back = DecodeGlb(*glb, "back");
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->num_faces(), 4);
  // 14 bits over a 200 mm extent: 0.012 mm steps.
  for (int v = 0; v < back->num_vertices(); ++v) {
    double best = 1e9;
    for (int w = 0; w < m.num_vertices(); ++w) {
      best = std::min(best, (back->positions.row(v) - m.positions.row(w)).norm());
    }
    EXPECT_LT(best, 0.02) << v;
  }
}

TEST(GltfCodecTest, ExtrasAreSetAndTheBinaryChunkKept) {
  auto glb = EncodeGlb(TwoPanels());
  ASSERT_TRUE(glb.ok()) << glb.status();
  auto stamped = WithGlbExtras(*glb, R"({"quality": {"error_mm": 1.5}, "stages": []})");
  ASSERT_TRUE(stamped.ok()) << stamped.status();
  EXPECT_EQ(stamped->size() % 4, 0u);
  const nlohmann::json json = JsonChunk(*stamped);
  EXPECT_DOUBLE_EQ(json["extras"]["quality"]["error_mm"].get<double>(), 1.5);
  // The BIN chunk is the original's, byte for byte.
  const size_t old_bin = 20 + U32(*glb, 12), new_bin = 20 + U32(*stamped, 12);
  EXPECT_EQ(stamped->substr(new_bin), glb->substr(old_bin));
  EXPECT_TRUE(DecodeGlb(*stamped, "stamped").ok());
}

// A two-joint skin: the file has a skin of two joint nodes (the child 100 mm up: 0.1 m, parent-
// relative), their inverse bind matrices, and JOINTS_0 / WEIGHTS_0 on the mesh's node; a skin
// that does not fit is refused.
TEST(GltfCodecTest, SkinsAreWrittenAsGltfSkins) {
  const TriMesh m = TwoPanels();
  GlbSkin skin;
  skin.joint_names = {"root", "child"};
  skin.parents = {-1, 0};
  skin.heads = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, 100, 0)};
  skin.joints.setConstant(6, 4, -1);
  skin.weights.setZero(6, 4);
  for (int v = 0; v < 6; ++v) {
    skin.joints(v, 0) = 0;
    skin.joints(v, 1) = 1;
    skin.weights(v, 0) = 3.0;  // normalised when written: 0.75 / 0.25
    skin.weights(v, 1) = 1.0;
  }
  GlbOptions plain;
  plain.draco = false;
  auto glb = EncodeGlb(m, plain, &skin);
  ASSERT_TRUE(glb.ok()) << glb.status();
  const nlohmann::json json = JsonChunk(*glb);
  ASSERT_EQ(json["skins"].size(), 1u);
  const auto& joints = json["skins"][0]["joints"];
  ASSERT_EQ(joints.size(), 2u);
  const auto& child = json["nodes"][joints[1].get<int>()];
  EXPECT_EQ(child["name"], "child");
  EXPECT_NEAR(child["translation"][1].get<double>(), 0.1, 1e-9);
  EXPECT_EQ(json["accessors"][json["skins"][0]["inverseBindMatrices"].get<int>()]["count"], 2);
  int skinned_nodes = 0;
  for (const auto& node : json["nodes"]) skinned_nodes += node.contains("skin");
  EXPECT_GE(skinned_nodes, 1);
  for (const auto& primitive : json["meshes"][0]["primitives"]) {
    EXPECT_TRUE(primitive["attributes"].contains("JOINTS_0"));
    EXPECT_TRUE(primitive["attributes"].contains("WEIGHTS_0"));
  }
  GlbSkin two_roots = skin;
  two_roots.parents = {-1, -1};
  EXPECT_THAT(EncodeGlb(m, plain, &two_roots).status().message(), HasSubstr("one root"));
  GlbSkin short_rows = skin;
  short_rows.joints.conservativeResize(3, 4);
  EXPECT_EQ(EncodeGlb(m, plain, &short_rows).status().code(), absl::StatusCode::kInvalidArgument);
  GlbSkin weightless = skin;
  weightless.weights.row(2).setZero();
  EXPECT_THAT(EncodeGlb(m, plain, &weightless).status().message(), HasSubstr("vertex 2"));
}

TEST(GltfCodecTest, BadInputsAreClearErrors) {
  TriMesh empty = TwoPanels();
  empty.faces.resize(0, 3);
  empty.uv_faces.resize(0, 3);
  empty.face_labels.clear();
  EXPECT_EQ(EncodeGlb(empty).status().code(), absl::StatusCode::kInvalidArgument);
  TriMesh bad_label = TwoPanels();
  bad_label.face_labels[0] = 7;
  EXPECT_THAT(EncodeGlb(bad_label).status().message(), HasSubstr("label"));
  EXPECT_EQ(DecodeGlb("not a gltf at all", "junk").status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_FALSE(LooksLikeGlb("glTF"));
  EXPECT_EQ(WithGlbExtras("nope", "{}").status().code(), absl::StatusCode::kInvalidArgument);
  auto glb = EncodeGlb(TwoPanels());
  ASSERT_TRUE(glb.ok());
  EXPECT_EQ(WithGlbExtras(*glb, "[1, 2]").status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(WithGlbExtras(glb->substr(0, 30), "{}").status().code(),
            absl::StatusCode::kInvalidArgument);
}

// The MakeHuman base body (13,380 vertices in decimetres here scaled to mm, per-wedge UVs and
// its OBJ groups as labels) through a Draco .glb and back: every vertex within the quantization
// step of 14 bits over its ~1.7 m extent (0.1 mm; the bound 0.2 mm), every face and group kept.
// A writer that dropped the UV seams or the groups would fail the counts.
TEST(GltfCodecTest, TheMakeHumanBodyRoundTrips) {
  TRYON_REQUIRE_DATA("makehuman/base.obj");
  auto obj = ReadObj(tryon::testing::DataPath("makehuman/base.obj"));
  ASSERT_TRUE(obj.ok()) << obj.status();
  TriMesh m = *obj;
  m.positions *= 100.0;  // decimetres -> mm
  m.normals.resize(0, 3);
  auto glb = EncodeGlb(m);
  ASSERT_TRUE(glb.ok()) << glb.status();
  auto back = DecodeGlb(*glb, "back");
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->num_faces(), m.num_faces());
  EXPECT_EQ(back->label_names.size(), m.label_names.size());
  // Welding by position may join vertices the OBJ had apart at the same place; never more.
  EXPECT_LE(back->num_vertices(), m.num_vertices());
  EXPECT_GE(back->num_vertices(), m.num_vertices() - 50);
  const double extent =
      (m.positions.colwise().maxCoeff() - m.positions.colwise().minCoeff()).maxCoeff();
  std::printf("base body: %d vertices, %d faces, %zu groups, %zu bytes as .glb (extent %.0f mm)\n",
              m.num_vertices(), m.num_faces(), m.label_names.size(), glb->size(), extent);
  // Every 25th vertex, both ways: its nearest counterpart (faces are reordered by Draco and by
  // the split into one primitive per group, so no index is compared).
  auto nearest = [](const TriMesh& from, int v, const TriMesh& to) {
    double best = 1e18;
    for (int w = 0; w < to.num_vertices(); ++w) {
      best = std::min(best, (from.positions.row(v) - to.positions.row(w)).squaredNorm());
    }
    return std::sqrt(best);
  };
  double worst = 0;
  for (int v = 0; v < m.num_vertices(); v += 25) worst = std::max(worst, nearest(m, v, *back));
  for (int v = 0; v < back->num_vertices(); v += 25) worst = std::max(worst, nearest(*back, v, m));
  std::printf("worst vertex displacement %.4f mm\n", worst);
  EXPECT_LT(worst, 0.2);
}

}  // namespace
}  // namespace tryon::mesh
