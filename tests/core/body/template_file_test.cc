#include "core/body/template_file.h"

#include <unistd.h>

#include <filesystem>
#include <iostream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/body/makehuman_template.h"
#include "core/mesh/draco_codec.h"
#include "tests/test_data.h"

namespace tryon::body {
namespace {

using ::testing::HasSubstr;

// Two triangles, a two-bone skeleton (one fixed joint), weights summing to 1 that are not
// float32 numbers.
BodyTemplate SmallTemplate() {
  BodyTemplate body;
  body.mesh.name = "small";
  body.mesh.positions.resize(4, 3);
  body.mesh.positions << 0, 0, 0, 1.1, 0, 0, 1.1, 1.3, 0, 0, 1.3, 0.7;
  body.mesh.faces.resize(2, 3);
  body.mesh.faces << 0, 1, 2, 0, 2, 3;
  body.mesh.metadata["owner"] = "tests";
  std::vector<Joint> joints(3);
  joints[0].name = "a";
  joints[0].vertices = {0, 3};
  joints[1].name = "b";
  joints[1].vertices = {1, 2};
  joints[1].offset = {0.1, 0.2, 0.3};
  joints[2].name = "fixed";
  joints[2].offset = joints[2].position = {5, 6, 7};
  std::vector<Bone> bones(2);
  bones[0].name = "root";
  bones[0].head_joint = 0;
  bones[0].tail_joint = 1;
  bones[0].plane_joints = {0, 1, 2};
  bones[1].name = "tip";
  bones[1].parent = 0;
  bones[1].head_joint = 1;
  bones[1].tail_joint = 2;
  bones[1].roll = 0.3;
  auto skeleton = Skeleton::Create(bones, joints);
  EXPECT_TRUE(skeleton.ok()) << skeleton.status();
  body.skeleton = *skeleton;
  EXPECT_TRUE(body.skeleton.UpdateJoints(body.mesh.positions).ok());
  std::vector<VertexInfluences> influences = {
      {{0, 1.0}}, {{0, 1.0 / 3.0}, {1, 2.0 / 3.0}}, {{1, 0.1}, {0, 0.9}}, {{1, 1.0}}};
  body.weights = *MakeSkinWeights(influences, 2);
  body.original_vertex_index = {10, 11, 12, 20};
  body.metadata = {{"source", "test"}, {"empty", ""}};
  return body;
}

void ExpectSkeletonsEqual(const Skeleton& a, const Skeleton& b) {
  ASSERT_EQ(a.num_bones(), b.num_bones());
  ASSERT_EQ(a.num_joints(), b.num_joints());
  for (int i = 0; i < a.num_bones(); ++i) {
    const Bone& x = a.bone(i);
    const Bone& y = b.bone(i);
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.parent, y.parent) << x.name;
    EXPECT_EQ(x.head, y.head) << x.name;
    EXPECT_EQ(x.tail, y.tail) << x.name;
    EXPECT_EQ(x.head_joint, y.head_joint) << x.name;
    EXPECT_EQ(x.tail_joint, y.tail_joint) << x.name;
    EXPECT_EQ(x.roll, y.roll) << x.name;
    EXPECT_EQ(x.plane_joints, y.plane_joints) << x.name;
  }
  for (int j = 0; j < a.num_joints(); ++j) {
    EXPECT_EQ(a.joint(j).name, b.joint(j).name);
    EXPECT_EQ(a.joint(j).vertices, b.joint(j).vertices) << a.joint(j).name;
    EXPECT_EQ(a.joint(j).offset, b.joint(j).offset) << a.joint(j).name;
    EXPECT_EQ(a.joint(j).position, b.joint(j).position) << a.joint(j).name;
  }
}

void ExpectRoundTrip(const BodyTemplate& body, const BodyTemplate& back) {
  ASSERT_EQ(back.mesh.num_vertices(), body.mesh.num_vertices());
  // Positions come back as float32.
  EXPECT_EQ(back.mesh.positions, body.mesh.positions.cast<float>().cast<double>());
  EXPECT_EQ(back.mesh.faces, body.mesh.faces);
  EXPECT_EQ(back.mesh.uv_faces, body.mesh.uv_faces);
  EXPECT_EQ(back.mesh.uvs, body.mesh.uvs.cast<float>().cast<double>());
  EXPECT_TRUE(back.mesh.vertex_attributes.empty());
  ExpectSkeletonsEqual(body.skeleton, back.skeleton);
  EXPECT_EQ(back.weights.bones, body.weights.bones);
  // float32 weights, renormalised: within float32 rounding, summing to 1 again.
  EXPECT_LT((back.weights.weights - body.weights.weights).cwiseAbs().maxCoeff(), 2e-7);
  for (int v = 0; v < back.weights.num_vertices(); ++v) {
    EXPECT_NEAR(back.weights.weights.row(v).sum(), 1.0, 1e-12) << v;
  }
  EXPECT_EQ(back.original_vertex_index, body.original_vertex_index);
  EXPECT_EQ(back.metadata, body.metadata);
}

TEST(TemplateFileTest, RoundTripsASmallTemplate) {
  const BodyTemplate body = SmallTemplate();
  auto bytes = EncodeTemplate(body);
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  auto back = DecodeTemplate(*bytes, "small.drc");
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->mesh.name, "small.drc");
  ExpectRoundTrip(body, *back);
  EXPECT_EQ(back->mesh.metadata.at("owner"), "tests");
  EXPECT_EQ(back->mesh.metadata.at("units"), "mm");
  EXPECT_EQ(back->mesh.metadata.count("tryon.body.skeleton"), 0u);
}

TEST(TemplateFileTest, WritesAndReadsFiles) {
  const BodyTemplate body = SmallTemplate();
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("tryon_template_" + std::to_string(::getpid()) + ".drc"))
                               .string();
  ASSERT_TRUE(WriteTemplateFile(body, path).ok());
  auto back = ReadTemplateFile(path);
  std::filesystem::remove(path);
  ASSERT_TRUE(back.ok()) << back.status();
  ExpectRoundTrip(body, *back);
  EXPECT_EQ(ReadTemplateFile("/nonexistent/t.drc").status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(WriteTemplateFile(body, "/nonexistent/dir/t.drc").code(), absl::StatusCode::kNotFound);
}

TEST(TemplateFileTest, NamesWhatIsMissing) {
  const BodyTemplate body = SmallTemplate();
  auto encoded = mesh::EncodeDraco(body.mesh);
  ASSERT_TRUE(encoded.ok());
  // A plain mesh: no skeleton.
  auto decoded = DecodeTemplate(*encoded, "x");
  EXPECT_EQ(decoded.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(decoded.status().message(), "template 'x': has no skeleton");

  // A template whose weights were stripped.
  auto bytes = EncodeTemplate(body);
  ASSERT_TRUE(bytes.ok());
  auto full = mesh::DecodeDraco(*bytes, "x");
  ASSERT_TRUE(full.ok());
  mesh::TriMesh stripped = *full;
  stripped.vertex_attributes.erase("skin_weights");
  decoded = DecodeTemplate(*mesh::EncodeDraco(stripped), "x");
  EXPECT_EQ(decoded.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(decoded.status().message(), "template 'x': has no skin weights");

  mesh::TriMesh cm = *full;
  cm.metadata["units"] = "cm";
  decoded = DecodeTemplate(*mesh::EncodeDraco(cm), "x");
  EXPECT_THAT(decoded.status().message(), HasSubstr("units are 'cm', expected 'mm'"));

  mesh::TriMesh bad_bone = *full;
  bad_bone.vertex_attributes["skin_bones"](1, 0) = 7;
  decoded = DecodeTemplate(*mesh::EncodeDraco(bad_bone), "x");
  EXPECT_THAT(decoded.status().message(), HasSubstr("vertex 1: skin bone 7 is not a bone index"));

  mesh::TriMesh bad_skeleton = *full;
  bad_skeleton.metadata["tryon.body.skeleton"] = "{\"bones\": 3}";
  decoded = DecodeTemplate(*mesh::EncodeDraco(bad_skeleton), "x");
  EXPECT_EQ(decoded.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(decoded.status().message(), HasSubstr("template 'x': skeleton: expected"));

  decoded = DecodeTemplate(bytes->substr(0, bytes->size() / 2), "x");
  EXPECT_EQ(decoded.status().code(), absl::StatusCode::kInvalidArgument);

  // Encoding checks the template too.
  BodyTemplate no_weights = body;
  no_weights.weights = SkinWeights();
  EXPECT_THAT(EncodeTemplate(no_weights).status().message(),
              HasSubstr("template 'small': has no skin weights"));
  BodyTemplate bad_joint = body;
  bad_joint.mesh.positions.conservativeResize(3, 3);
  bad_joint.mesh.faces.conservativeResize(1, 3);
  EXPECT_EQ(EncodeTemplate(bad_joint).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(TemplateFileTest, RoundTripsTheMakeHumanTemplate) {
  TRYON_REQUIRE_DATA("makehuman/base.obj");
  auto body = LoadMakeHumanTemplate(testing::DataPath("makehuman"));
  ASSERT_TRUE(body.ok()) << body.status();
  auto bytes = EncodeTemplate(*body);
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  std::cout << "MakeHuman template file: " << bytes->size() << " bytes\n";
  auto back = DecodeTemplate(*bytes, "makehuman.drc");
  ASSERT_TRUE(back.ok()) << back.status();
  ExpectRoundTrip(*body, *back);
}

}  // namespace
}  // namespace tryon::body
