#include "core/body/makehuman_template.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <set>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/body/morph_target.h"
#include "core/mesh/obj_io.h"
#include "tests/test_data.h"

namespace tryon::body {
namespace {

using ::testing::HasSubstr;

// A tiny MakeHuman-like directory: a `body` quad and a helper triangle, a two-bone skeleton with
// a joint on the body, one on the helper only (fixed) and one on both, and weights that include
// helper vertices and do not sum to 1.
constexpr char kBaseObj[] = R"(# base
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 2 0 0
v 5 5 5
v 6 5 5
v 5 6 5
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vt 0.5 0.5
g helper-cube
f 6/5 7/5 8/5
g body
f 2/1 5/2 3/3 4/4
)";

constexpr char kSkeleton[] = R"({
  "name": "test",
  "bones": {
    "root": {"head": "root____head", "tail": "root____tail", "parent": null,
             "rotation_plane": "root____plane", "reference": null},
    "child": {"head": "root____tail", "tail": "child____tail", "parent": "root", "roll": 0.25}
  },
  "joints": {"root____head": [1, 2], "root____tail": [5, 6, 7], "child____tail": [0, 4]},
  "planes": {"root____plane": ["root____head", "root____tail", "child____tail"]}
})";

constexpr char kWeights[] = R"({"weights": {
  "root": [[1, 0.5], [2, 1.0], [0, 1.0]],
  "child": [[1, 0.5], [3, 0.9], [4, 2.0], [5, 1.0]]
}})";

class TempDir {
 public:
  explicit TempDir(const std::string& tag)
      : path_(std::filesystem::temp_directory_path() /
              ("tryon_mh_" + tag + "_" + std::to_string(::getpid()))) {
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  std::string path() const { return path_.string(); }
  void Write(const std::string& name, const std::string& text) const {
    std::ofstream(path_ / name, std::ios::binary) << text;
  }

 private:
  std::filesystem::path path_;
};

void WriteAll(const TempDir& dir, const std::string& obj = kBaseObj,
              const std::string& skeleton = kSkeleton, const std::string& weights = kWeights) {
  dir.Write("base.obj", obj);
  dir.Write("default.mhskel", skeleton);
  dir.Write("default_weights.mhw", weights);
}

TEST(MakeHumanTemplateTest, KeepsTheBodyGroupAndRemapsJointsAndWeights) {
  TempDir dir("synthetic");
  WriteAll(dir);
  auto body = LoadMakeHumanTemplate(dir.path());
  ASSERT_TRUE(body.ok()) << body.status();
  // Vertices 1..4 of base.obj, in order, in millimetres.
  EXPECT_EQ(body->original_vertex_index, (std::vector<int>{1, 2, 3, 4}));
  ASSERT_EQ(body->mesh.num_vertices(), 4);
  EXPECT_EQ(body->mesh.positions.row(3), Eigen::RowVector3d(200, 0, 0));
  ASSERT_EQ(body->mesh.num_faces(), 2);
  EXPECT_EQ(body->mesh.faces.row(0), Eigen::RowVector3i(0, 3, 1));
  EXPECT_EQ(body->mesh.faces.row(1), Eigen::RowVector3i(0, 1, 2));
  EXPECT_EQ(body->mesh.uvs.rows(), 4);  // the helper's uv is not used by the body
  EXPECT_EQ(body->mesh.uv_faces.row(0), Eigen::RowVector3i(0, 1, 2));
  EXPECT_FALSE(body->mesh.has_face_labels());
  EXPECT_EQ(body->mesh.metadata.at("units"), "mm");
  EXPECT_EQ(body->metadata.at("fixed_joints"), "1");

  const Skeleton& skeleton = body->skeleton;
  ASSERT_EQ(skeleton.num_bones(), 2);
  EXPECT_EQ(skeleton.bone(0).name, "root");
  EXPECT_EQ(skeleton.bone(1).parent, 0);
  EXPECT_DOUBLE_EQ(skeleton.bone(1).roll, 0.25);
  EXPECT_TRUE(skeleton.bone(0).has_plane());
  const Joint& head = skeleton.joint(skeleton.FindJoint("root____head"));
  EXPECT_EQ(head.vertices, (std::vector<int>{0, 1}));
  EXPECT_TRUE(head.position.isApprox(Eigen::Vector3d(100, 50, 0)));
  const Joint& fixed = skeleton.joint(skeleton.FindJoint("root____tail"));
  EXPECT_TRUE(fixed.fixed());
  EXPECT_TRUE(fixed.position.isApprox(Eigen::Vector3d(1600.0 / 3, 1600.0 / 3, 500)));
  EXPECT_EQ(skeleton.bone(0).tail, fixed.position);
  // Half on the helper: the body vertex plus an offset giving MakeHuman's mean (1, 0, 0) dm.
  const Joint& partial = skeleton.joint(skeleton.FindJoint("child____tail"));
  EXPECT_EQ(partial.vertices, std::vector<int>{3});
  EXPECT_TRUE(partial.offset.isApprox(Eigen::Vector3d(-100, 0, 0)));
  EXPECT_TRUE(partial.position.isApprox(Eigen::Vector3d(100, 0, 0)));

  // Weights: helper vertices dropped, each vertex normalised.
  const SkinWeights& w = body->weights;
  ASSERT_EQ(w.num_vertices(), 4);
  ASSERT_EQ(w.max_influences(), 2);
  const int root = skeleton.FindBone("root"), child = skeleton.FindBone("child");
  EXPECT_DOUBLE_EQ(w.weights(0, 0), 0.5);
  EXPECT_DOUBLE_EQ(w.weights(0, 1), 0.5);
  EXPECT_EQ(w.bones(1, 0), root);
  EXPECT_DOUBLE_EQ(w.weights(1, 0), 1.0);
  EXPECT_EQ(w.bones(1, 1), -1);
  EXPECT_EQ(w.bones(2, 0), child);
  EXPECT_DOUBLE_EQ(w.weights(2, 0), 1.0);
  EXPECT_DOUBLE_EQ(w.weights(3, 0), 1.0);
}

TEST(MakeHumanTemplateTest, MissingFilesAreNotFound) {
  EXPECT_EQ(LoadMakeHumanTemplate("/nonexistent/makehuman").status().code(),
            absl::StatusCode::kNotFound);
  TempDir dir("missing");
  dir.Write("base.obj", kBaseObj);
  auto body = LoadMakeHumanTemplate(dir.path());
  EXPECT_EQ(body.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(body.status().message(), HasSubstr("default.mhskel"));
  dir.Write("default.mhskel", kSkeleton);
  body = LoadMakeHumanTemplate(dir.path());
  EXPECT_EQ(body.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(body.status().message(), HasSubstr("default_weights.mhw"));
}

TEST(MakeHumanTemplateTest, BadFilesAreInvalidArgument) {
  struct Case {
    std::string obj, skeleton, weights;
    const char* message;
  };
  std::string no_weight = kWeights;
  no_weight.replace(no_weight.find("[3, 0.9], "), 10, "");
  std::string bad_joint = kSkeleton;
  const std::string tail = "\"tail\": \"child____tail\"";
  bad_joint.replace(bad_joint.find(tail), tail.size(), "\"tail\": \"nope\"");
  std::string bad_index = kSkeleton;
  bad_index.replace(bad_index.find("[1, 2]"), 6, "[1, 99]");
  std::string no_body = kBaseObj;
  no_body.replace(no_body.find("g body"), 6, "g skin");
  for (const Case& c : {
           Case{kBaseObj, kSkeleton, no_weight, "vertex 2 has no weight (1 of 4 vertices"},
           Case{kBaseObj, kSkeleton, R"({"weights": {"elbow": [[1, 1]]}})",
                "weights for unknown bone 'elbow'"},
           Case{kBaseObj, kSkeleton, R"({"weights": {"root": [[1]]}})",
                "expected [vertex, weight]"},
           Case{kBaseObj, kSkeleton, "{\"weights\": ", "malformed JSON"},
           Case{kBaseObj, bad_joint, kWeights, "names unknown joint \"nope\""},
           Case{kBaseObj, bad_index, kWeights, "vertex 99 out of range for base.obj's 8 vertices"},
           Case{no_body, kSkeleton, kWeights, "has no group 'body'"},
       }) {
    TempDir dir("bad");
    WriteAll(dir, c.obj, c.skeleton, c.weights);
    const auto body = LoadMakeHumanTemplate(dir.path());
    ASSERT_FALSE(body.ok()) << c.message;
    EXPECT_EQ(body.status().code(), absl::StatusCode::kInvalidArgument) << body.status();
    EXPECT_THAT(body.status().message(), HasSubstr(c.message));
  }
}

TEST(MakeHumanTemplateTest, LoadsTheMakeHumanBody) {
  TRYON_REQUIRE_DATA("makehuman/base.obj");
  auto body = LoadMakeHumanTemplate(testing::DataPath("makehuman"));
  ASSERT_TRUE(body.ok()) << body.status();
  EXPECT_EQ(body->mesh.num_vertices(), 13380);
  EXPECT_EQ(body->mesh.num_faces(), 26756);  // 13,378 quads
  EXPECT_TRUE(body->mesh.has_uvs());
  EXPECT_EQ(body->skeleton.num_bones(), 163);
  EXPECT_EQ(body->metadata.at("fixed_joints"), "236");
  // Height of the body group: 16.66 dm as shipped.
  const double height =
      body->mesh.positions.col(1).maxCoeff() - body->mesh.positions.col(1).minCoeff();
  EXPECT_NEAR(height, 1666.0, 1.0);

  // Weights on every vertex, each summing to 1; up to 9 influences, 3 on average.
  const SkinWeights& w = body->weights;
  ASSERT_EQ(w.num_vertices(), 13380);
  EXPECT_EQ(w.max_influences(), 9);
  int influences = 0;
  for (int v = 0; v < w.num_vertices(); ++v) {
    EXPECT_GE(w.bones(v, 0), 0) << v;
    EXPECT_NEAR(w.weights.row(v).sum(), 1.0, 1e-9) << v;
    for (int k = 0; k < w.max_influences(); ++k) influences += w.bones(v, k) >= 0 ? 1 : 0;
  }
  EXPECT_NEAR(static_cast<double>(influences) / w.num_vertices(), 3.0, 0.05);

  // original_vertex_index points into base.obj at the same point, decimetres -> mm.
  auto base = mesh::ReadObj(testing::DataPath("makehuman/base.obj"));
  ASSERT_TRUE(base.ok());
  ASSERT_EQ(body->original_vertex_index.size(), 13380u);
  for (int v = 0; v < body->mesh.num_vertices(); v += 97) {
    const int o = body->original_vertex_index[v];
    ASSERT_LT(o, base->num_vertices());
    EXPECT_LT((body->mesh.positions.row(v) - 100.0 * base->positions.row(o)).norm(), 1e-9);
  }
  // Morph targets in base.obj indices apply through it (targets also move helper vertices).
  auto target =
      ReadMorphTarget(testing::DataPath("makehuman/targets/measure/measure-waist-circ-incr.target"),
                      base->num_vertices());
  if (target.ok()) {
    std::vector<int> body_of(base->num_vertices(), -1);
    for (int v = 0; v < body->mesh.num_vertices(); ++v) body_of[body->original_vertex_index[v]] = v;
    int on_body = 0;
    for (const MorphOffset& entry : target->offsets) on_body += body_of[entry.vertex] >= 0 ? 1 : 0;
    EXPECT_GT(on_body, 0);
  }
}

}  // namespace
}  // namespace tryon::body
