#include "core/mesh/obj_io.h"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <set>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tests/test_data.h"

namespace tryon::mesh {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

TriMesh ParseOk(const std::string& text) {
  auto mesh = ParseObj(text, "test");
  EXPECT_TRUE(mesh.ok()) << mesh.status();
  return mesh.ok() ? *std::move(mesh) : TriMesh{};
}

std::string ParseError(const std::string& text) {
  auto mesh = ParseObj(text, "bad.obj");
  EXPECT_FALSE(mesh.ok());
  if (mesh.ok()) return "";
  EXPECT_EQ(mesh.status().code(), absl::StatusCode::kInvalidArgument);
  return std::string(mesh.status().message());
}

TEST(ObjParse, SingleTriangleExactly) {
  TriMesh m = ParseOk("v 0 0 0\nv 1.5 0 -2\nv 0 1e-3 0.1\nf 1 2 3\n");
  EXPECT_EQ(m.name, "test");
  ASSERT_EQ(m.num_vertices(), 3);
  ASSERT_EQ(m.num_faces(), 1);
  EXPECT_EQ(m.positions(1, 0), 1.5);
  EXPECT_EQ(m.positions(1, 2), -2.0);
  EXPECT_EQ(m.positions(2, 1), 1e-3);
  EXPECT_EQ(m.positions(2, 2), 0.1);
  EXPECT_EQ(m.faces.row(0), Eigen::RowVector3i(0, 1, 2));
  EXPECT_FALSE(m.has_uvs());
  EXPECT_FALSE(m.has_normals());
  EXPECT_FALSE(m.has_face_labels());
  EXPECT_TRUE(m.label_names.empty());
}

TEST(ObjParse, QuadBecomesTwoTriangles) {
  TriMesh m = ParseOk("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n");
  ASSERT_EQ(m.num_faces(), 2);
  EXPECT_EQ(m.faces.row(0), Eigen::RowVector3i(0, 1, 2));
  EXPECT_EQ(m.faces.row(1), Eigen::RowVector3i(0, 2, 3));
}

TEST(ObjParse, PentagonBecomesThreeTriangleFan) {
  TriMesh m = ParseOk("v 0 0 0\nv 1 0 0\nv 2 1 0\nv 1 2 0\nv 0 1 0\nf 1 2 3 4 5\n");
  ASSERT_EQ(m.num_faces(), 3);
  EXPECT_EQ(m.faces.row(0), Eigen::RowVector3i(0, 1, 2));
  EXPECT_EQ(m.faces.row(1), Eigen::RowVector3i(0, 2, 3));
  EXPECT_EQ(m.faces.row(2), Eigen::RowVector3i(0, 3, 4));
}

TEST(ObjParse, NegativeIndicesAreRelativeToTheLineTheyAreOn) {
  TriMesh m = ParseOk(
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\n"
      "f -3/-3 -2/-2 -1/-1\n"
      "v 0 1 0\nvt 0 1\n"
      "f -4/-4 -2/-2 -1/-1\n");
  ASSERT_EQ(m.num_faces(), 2);
  EXPECT_EQ(m.faces.row(0), Eigen::RowVector3i(0, 1, 2));
  EXPECT_EQ(m.faces.row(1), Eigen::RowVector3i(0, 2, 3));
  EXPECT_EQ(m.uv_faces.row(1), Eigen::RowVector3i(0, 2, 3));
}

TEST(ObjParse, CornerFormatsVtAndVn) {
  // v/vt: uvs per wedge, one vertex (1) with two uvs.
  TriMesh a = ParseOk(
      "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n"
      "vt 0 0\nvt 0.25 0\nvt 0 0.5\nvt 0.75 0.5\nvt 1 1\n"
      "f 1/1 2/2 3/3\nf 2/5 4/4 3/3\n");
  ASSERT_TRUE(a.has_uvs());
  EXPECT_EQ(a.uvs.rows(), 5);
  EXPECT_EQ(a.uv_faces.row(0), Eigen::RowVector3i(0, 1, 2));
  EXPECT_EQ(a.uv_faces.row(1), Eigen::RowVector3i(4, 3, 2));
  EXPECT_EQ(a.uvs(3, 0), 0.75);
  EXPECT_EQ(a.uvs(3, 1), 0.5);
  EXPECT_FALSE(a.has_normals());

  // v//vn: per-vertex normals, the first one each vertex meets.
  TriMesh b = ParseOk(
      "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nvn 0 0 -1\nvn 1 0 0\n"
      "f 1//1 2//3 3//1\nf 3//2 2//2 1//2\n");
  ASSERT_TRUE(b.has_normals());
  EXPECT_FALSE(b.has_uvs());
  EXPECT_EQ(b.normals.row(0), Eigen::RowVector3d(0, 0, 1));
  EXPECT_EQ(b.normals.row(1), Eigen::RowVector3d(1, 0, 0));
  EXPECT_EQ(b.normals.row(2), Eigen::RowVector3d(0, 0, 1));

  // v/vt/vn, and `vt u` alone (v defaults to 0), `v x y z w` (w ignored).
  TriMesh c = ParseOk(
      "v 0 0 0 1\nv 1 0 0 1\nv 0 1 0 1\nvt 0.5\nvt 1 0\nvt 0 1 0\nvn 0 0 1\n"
      "f 1/1/1 2/2/1 3/3/1\n");
  ASSERT_TRUE(c.has_uvs());
  ASSERT_TRUE(c.has_normals());
  EXPECT_EQ(c.uvs.row(0), Eigen::RowVector2d(0.5, 0.0));
  EXPECT_EQ(c.normals.row(2), Eigen::RowVector3d(0, 0, 1));
}

TEST(ObjParse, NormalsOnlyWhenEveryUsedVertexHasOne) {
  // Vertex 4 is used without a normal: no normals at all.
  TriMesh a = ParseOk("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\nf 2 4 3\n");
  EXPECT_FALSE(a.has_normals());
  // Vertex 2 gets its normal from its second corner; unused vertex 5 gets zero.
  TriMesh b = ParseOk(
      "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nv 9 9 9\nvn 0 0 1\n"
      "f 1//1 2 3//1\nf 2//1 4//1 3//1\n");
  ASSERT_TRUE(b.has_normals());
  EXPECT_EQ(b.normals.rows(), 5);
  EXPECT_EQ(b.normals.row(1), Eigen::RowVector3d(0, 0, 1));
  EXPECT_EQ(b.normals.row(4), Eigen::RowVector3d(0, 0, 0));
}

TEST(ObjParse, GroupsBecomeFaceLabels) {
  TriMesh m = ParseOk(
      "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n"
      "f 1 2 3\n"  // before any group: "default"
      "g front\n"
      "f 2 4 3 1\n"     // a quad: both halves are "front"
      "o back panel\n"  // `o` counts too; the name is the rest of the line
      "f 1 3 2\n"
      "g front\n"  // a repeated name reuses its label
      "f 3 2 1\n");
  ASSERT_EQ(m.num_faces(), 5);
  EXPECT_THAT(m.label_names, ElementsAre("default", "front", "back panel"));
  EXPECT_THAT(m.face_labels, ElementsAre(0, 1, 1, 2, 1));

  TriMesh no_default = ParseOk("v 0 0 0\nv 1 0 0\nv 0 1 0\ng only\nf 1 2 3\n");
  EXPECT_THAT(no_default.label_names, ElementsAre("only"));
  EXPECT_THAT(no_default.face_labels, ElementsAre(0));

  TriMesh unnamed = ParseOk("v 0 0 0\nv 1 0 0\nv 0 1 0\ng\nf 1 2 3\ng a b\nf 1 3 2\n");
  EXPECT_THAT(unnamed.label_names, ElementsAre("default", "a b"));
  EXPECT_THAT(unnamed.face_labels, ElementsAre(0, 1));

  TriMesh none = ParseOk("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 3 2\n");
  EXPECT_TRUE(none.face_labels.empty());
  EXPECT_TRUE(none.label_names.empty());
}

TEST(ObjParse, IgnoresMaterialsSmoothingLinesCommentsAndCrLf) {
  TriMesh m = ParseOk(
      "# a comment\r\n"
      "mtllib scene.mtl\r\n"
      "o thing\r\n"
      "v 0 0 0   # inline comment\r\n"
      "v 1 0 0\r\n"
      "\tv   0 1 0\r\n"
      "usemtl skin\r\n"
      "s 1\r\n"
      "l 1 2\r\n"
      "\r\n"
      "f 1 2 3\r\n"
      "vp 0.5 0.5\r\n"
      "somefutureext 1 2 3\r\n"
      "s off");
  ASSERT_EQ(m.num_vertices(), 3);
  ASSERT_EQ(m.num_faces(), 1);
  EXPECT_EQ(m.positions(2, 1), 1.0);
  EXPECT_THAT(m.label_names, ElementsAre("thing"));
}

TEST(ObjParse, ErrorsNameTheMeshAndTheLine) {
  EXPECT_EQ(ParseError("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n"),
            "mesh 'bad.obj': line 4: face has vertex index 4 out of range (3 vertices defined so "
            "far)");
  EXPECT_THAT(ParseError("v 0 0 0\nv 1 0\n"), HasSubstr("line 2: vertex has 2 coordinates"));
  EXPECT_THAT(ParseError("v 0 0 0\nv 1 0 x\n"),
              HasSubstr("line 2: vertex has a malformed number 'x'"));
  EXPECT_THAT(ParseError("v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 0 1 2\n"),
              HasSubstr("line 5: face has vertex index 0 (OBJ indices start at 1)"));
  EXPECT_THAT(ParseError("v 0 0 0\nv 1 0 0\nf -3 1 2\n"),
              HasSubstr("line 3: face has vertex index -3 out of range"));
  EXPECT_THAT(ParseError("v 0 0 0\nv 1 0 0\nf 1 2\n"),
              HasSubstr("line 3: face has 2 corners, at least 3 are needed"));
  EXPECT_THAT(ParseError("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3\n"),
              HasSubstr("line 5: face gives texture coordinates for some corners"));
  EXPECT_THAT(ParseError("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1\nf 1 2 3\n"),
              HasSubstr("line 6: face has no texture coordinates but earlier faces have them"));
  EXPECT_THAT(ParseError("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/2 2 3\n"),
              HasSubstr("line 4: face has texture coordinate index 2 out of range"));
  EXPECT_THAT(ParseError("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/a 2 3\n"),
              HasSubstr("line 4: face has a malformed texture coordinate index in 'a'"));
  EXPECT_THAT(ParseError("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1x 2 3\n"),
              HasSubstr("line 4: face has a malformed corner '1x'"));
  EXPECT_THAT(ParseError("v 0 0 0\nvn 0 1\n"), HasSubstr("line 2: normal has 2 components"));
  EXPECT_THAT(ParseError("v 0 0 0\nv 1e999 0 0\n"),
              HasSubstr("line 2: vertex has a number out of range"));
  EXPECT_THAT(ParseError(std::string("v 0 0 0\n\x01\x02garbage\n")),
              HasSubstr("line 2: not OBJ text (byte 0x01)"));
}

TEST(ObjParse, ByteOrderMarkAndUnderflow) {
  TriMesh m = ParseOk("\xEF\xBB\xBFv 1e-400 -1e-400 2.5e-320\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  ASSERT_EQ(m.num_vertices(), 3);
  EXPECT_EQ(m.positions(0, 0), 0.0);
  EXPECT_EQ(m.positions(0, 1), 0.0);
  EXPECT_TRUE(std::signbit(m.positions(0, 1)));
  EXPECT_EQ(m.positions(0, 2), 2.5e-320);
}

TEST(ObjParse, ForwardReferencesAreRejected) {
  EXPECT_THAT(ParseError("v 0 0 0\nv 1 0 0\nf 1 2 3\nv 0 1 0\n"),
              HasSubstr("line 3: face has vertex index 3 out of range (2 vertices defined"));
}

TEST(ObjRead, MissingFileIsNotFound) {
  auto mesh = ReadObj("/nonexistent/dir/mesh.obj");
  ASSERT_FALSE(mesh.ok());
  EXPECT_EQ(mesh.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(std::string(mesh.status().message()), HasSubstr("/nonexistent/dir/mesh.obj"));
}

// A mesh with awkward doubles, a UV seam, normals, and labels whose indices are not in the order
// the faces first use them (one label unused).
TriMesh AwkwardMesh() {
  TriMesh m;
  m.name = "awkward";
  m.positions.resize(5, 3);
  m.positions << 0.1, 1.0 / 3.0, -0.0,       //
      1e-300, 123456789.123456789, -2.5e-7,  //
      M_PI, -M_E, 5e-324,                    //
      1.0, 0.0, std::nextafter(1.0, 2.0),    //
      -17.25, 0.3, 1e22;
  m.faces.resize(4, 3);
  m.faces << 0, 1, 2, 0, 2, 3, 2, 4, 3, 1, 4, 2;
  m.uvs.resize(6, 2);
  m.uvs << 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.0 / 7.0, 2.0 / 7.0;
  m.uv_faces.resize(4, 3);
  m.uv_faces << 0, 1, 2, 0, 2, 3, 5, 4, 3, 1, 4, 2;  // vertex 2 has uvs 2 and 5
  m.normals.resize(5, 3);
  m.normals << 0, 0, 1, 0, 1, 0, 1, 0, 0, 0.6, 0.8, 0, 0, -0.6, 0.8;
  m.label_names = {"sleeve", "front", "unused", "back"};
  m.face_labels = {1, 3, 1, 0};
  return m;
}

void ExpectSameMesh(const TriMesh& a, const TriMesh& b) {
  ASSERT_EQ(a.num_vertices(), b.num_vertices());
  ASSERT_EQ(a.num_faces(), b.num_faces());
  for (int v = 0; v < a.num_vertices(); ++v) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_EQ(std::signbit(a.positions(v, k)), std::signbit(b.positions(v, k)));
      EXPECT_EQ(a.positions(v, k), b.positions(v, k)) << "vertex " << v;
    }
  }
  EXPECT_EQ(a.faces, b.faces);
  EXPECT_EQ(a.uvs, b.uvs);
  EXPECT_EQ(a.uv_faces, b.uv_faces);
  EXPECT_EQ(a.normals, b.normals);
  EXPECT_EQ(a.face_labels, b.face_labels);
  EXPECT_EQ(a.label_names, b.label_names);
}

TEST(ObjFormat, RoundTripIsExact) {
  const TriMesh m = AwkwardMesh();
  const std::string text = FormatObj(m);
  EXPECT_THAT(text, HasSubstr("v 0.1 0.3333333333333333 -0\n"));
  EXPECT_THAT(text, HasSubstr("f 3/6/3 5/5/5 4/4/4\n"));
  auto back = ParseObj(text, "awkward");
  ASSERT_TRUE(back.ok()) << back.status();
  ExpectSameMesh(m, *back);

  // Without uvs and normals, with labels in first-use order (no declarations needed).
  TriMesh plain = m;
  plain.uvs.resize(0, 2);
  plain.uv_faces.resize(0, 3);
  plain.normals.resize(0, 3);
  plain.label_names = {"a", "b"};
  plain.face_labels = {0, 0, 1, 0};
  const std::string plain_text = FormatObj(plain);
  EXPECT_THAT(plain_text, HasSubstr("g a\nf 1 2 3\nf 1 3 4\ng b\nf 3 5 4\ng a\nf 2 5 3\n"));
  auto plain_back = ParseObj(plain_text, "plain");
  ASSERT_TRUE(plain_back.ok()) << plain_back.status();
  ExpectSameMesh(plain, *plain_back);
}

// Found by tests/fuzz/fuzz_obj: a file with a group but no faces parsed to label names without
// face labels, and FormatObj dropped the names, so the round trip lost them.
TEST(ObjFormat, RoundTripKeepsGroupsOfAMeshWithoutFaces) {
  auto parsed = ParseObj("o thing\nv 0 0 0\ng other\n", "no faces");
  ASSERT_TRUE(parsed.ok()) << parsed.status();
  ASSERT_EQ(parsed->num_faces(), 0);
  EXPECT_THAT(parsed->label_names, ElementsAre("thing", "other"));
  auto back = ParseObj(FormatObj(*parsed), "again");
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->label_names, parsed->label_names);
  EXPECT_TRUE(back->face_labels.empty());
  EXPECT_EQ(back->positions, parsed->positions);
}

TEST(ObjFormat, WriteThenReadFile) {
  const TriMesh m = AwkwardMesh();
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("tryon_obj_io_test_" + std::to_string(getpid()) + ".obj"))
                               .string();
  ASSERT_TRUE(WriteObj(m, path).ok());
  auto back = ReadObj(path);
  std::remove(path.c_str());
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->name, path);
  ExpectSameMesh(m, *back);

  EXPECT_EQ(WriteObj(m, "/nonexistent/dir/x.obj").code(), absl::StatusCode::kNotFound);
  TriMesh broken = m;
  broken.faces(0, 0) = 99;
  EXPECT_EQ(WriteObj(broken, path).code(), absl::StatusCode::kInvalidArgument);
}

TEST(ObjRealData, MakeHumanBaseMesh) {
  TRYON_REQUIRE_DATA("makehuman/base.obj");
  const std::string path = tryon::testing::DataPath("makehuman/base.obj");
  auto mesh = ReadObj(path);
  ASSERT_TRUE(mesh.ok()) << mesh.status();
  const TriMesh& m = *mesh;
  EXPECT_EQ(m.num_vertices(), 19158);
  EXPECT_EQ(m.num_faces(), 2 * 18486);  // 18,486 quads
  EXPECT_EQ(m.num_faces(), 36972);
  EXPECT_EQ(m.uvs.rows(), 21334);
  EXPECT_EQ(m.uv_faces.rows(), 36972);
  EXPECT_FALSE(m.has_normals());
  ASSERT_EQ(m.face_labels.size(), 36972u);
  // 172 `g` lines: 1 body, 46 helper-* and 125 joint-*. Lines that repeat a name (the eyelash
  // helpers 9 times each, helper-tights twice) continue that group, leaving 13 distinct helper
  // names: 139 labels, none of them "default" (no face precedes the first group).
  ASSERT_EQ(m.label_names.size(), 139u);
  EXPECT_EQ(m.label_names[0], "body");
  int helpers = 0, joints = 0;
  for (const std::string& n : m.label_names) {
    helpers += n.rfind("helper-", 0) == 0;
    joints += n.rfind("joint-", 0) == 0;
  }
  EXPECT_EQ(helpers, 13);
  EXPECT_EQ(joints, 125);
  std::set<int> body_vertices;
  int body_faces = 0;
  double y_min = std::numeric_limits<double>::max(), y_max = -y_min;
  for (int f = 0; f < m.num_faces(); ++f) {
    if (m.face_labels[f] != 0) continue;
    ++body_faces;
    for (int k = 0; k < 3; ++k) {
      const int v = m.faces(f, k);
      body_vertices.insert(v);
      y_min = std::min(y_min, m.positions(v, 1));
      y_max = std::max(y_max, m.positions(v, 1));
    }
  }
  EXPECT_EQ(body_vertices.size(), 13380u);
  EXPECT_EQ(body_faces, 2 * 13378);
  EXPECT_NEAR(y_max - y_min, 16.66, 0.005);  // decimetres, README
  // The first vertex, exactly as written in the file.
  EXPECT_EQ(m.positions(0, 0), -0.3492);
  EXPECT_EQ(m.positions(0, 1), 7.3299);
  EXPECT_EQ(m.positions(0, 2), 1.4076);
  // "f 4849/1 1/2 2/3 4848/4" is the first face.
  EXPECT_EQ(m.faces.row(0), Eigen::RowVector3i(4848, 0, 1));
  EXPECT_EQ(m.faces.row(1), Eigen::RowVector3i(4848, 1, 4847));
  EXPECT_EQ(m.uv_faces.row(1), Eigen::RowVector3i(0, 2, 3));

  // Round trip through text.
  auto back = ParseObj(FormatObj(m), "again");
  ASSERT_TRUE(back.ok()) << back.status();
  ExpectSameMesh(m, *back);
}

TEST(ObjRealData, MakeHumanBaseMeshParsesFast) {
  TRYON_REQUIRE_DATA("makehuman/base.obj");
  std::FILE* f = std::fopen(tryon::testing::DataPath("makehuman/base.obj").c_str(), "rb");
  ASSERT_NE(f, nullptr);
  std::string text(1 << 22, '\0');
  text.resize(std::fread(text.data(), 1, text.size(), f));
  std::fclose(f);
  ASSERT_GT(text.size(), 1'000'000u);
  double best_ms = 1e9;
  for (int i = 0; i < 5; ++i) {
    const auto start = std::chrono::steady_clock::now();
    auto mesh = ParseObj(text, "base");
    const auto stop = std::chrono::steady_clock::now();
    ASSERT_TRUE(mesh.ok());
    ASSERT_EQ(mesh->num_vertices(), 19158);
    best_ms = std::min(best_ms, std::chrono::duration<double, std::milli>(stop - start).count());
  }
  RecordProperty("parse_ms", std::to_string(best_ms));
  std::printf("ParseObj(base.obj, %zu bytes): %.2f ms (best of 5)\n", text.size(), best_ms);
#if defined(NDEBUG) && !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
  EXPECT_LT(best_ms, 50.0);
#endif
}

TEST(ObjRealData, KorostelevaTeeWithNormalsAndUvs) {
  const std::string rel = "garments/korosteleva2021_tees/tee_0ADQ2LDQJA/tee_0ADQ2LDQJA_sim.obj";
  TRYON_REQUIRE_DATA(rel);
  auto mesh = ReadObj(tryon::testing::DataPath(rel));
  ASSERT_TRUE(mesh.ok()) << mesh.status();
  EXPECT_EQ(mesh->num_vertices(), 11442);
  EXPECT_EQ(mesh->num_faces(), 22572);
  EXPECT_EQ(mesh->normals.rows(), 11442);
  EXPECT_EQ(mesh->uvs.rows(), 11780);
  EXPECT_EQ(mesh->uv_faces.rows(), 22572);
  EXPECT_FALSE(mesh->has_face_labels());
}

}  // namespace
}  // namespace tryon::mesh
