#include "tests/shared_data_fixtures.h"

#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/body/bvh.h"
#include "core/mesh/obj_io.h"
#include "core/pattern/vertex_labels.h"
#include "tests/test_data.h"

namespace tryon::testing {

const body::BodyTemplate* SharedMakeHumanTemplate() {
  static const std::unique_ptr<const body::BodyTemplate> body = []() {
    std::unique_ptr<const body::BodyTemplate> loaded;
    if (!DataExists("makehuman/base.obj")) return loaded;
    auto result = body::LoadMakeHumanTemplate(DataPath("makehuman"));
    EXPECT_TRUE(result.ok()) << result.status();
    if (result.ok()) loaded = std::make_unique<const body::BodyTemplate>(*std::move(result));
    return loaded;
  }();
  return body.get();
}

const body::AnthropometricSurvey* SharedAnsurSurvey() {
  static const std::unique_ptr<const body::AnthropometricSurvey> survey = []() {
    std::unique_ptr<const body::AnthropometricSurvey> loaded;
    if (!DataExists("ansur2/ANSUR_II_FEMALE_train.csv")) return loaded;
    auto result = body::LoadAnsur(DataPath("ansur2"));
    EXPECT_TRUE(result.ok()) << result.status();
    if (result.ok()) {
      loaded = std::make_unique<const body::AnthropometricSurvey>(*std::move(result));
    }
    return loaded;
  }();
  return survey.get();
}

const mesh::TriMesh* SharedTee(const std::string& id) {
  static std::mutex mu;
  static std::map<std::string, std::unique_ptr<const mesh::TriMesh>> tees;
  std::lock_guard<std::mutex> lock(mu);
  if (auto it = tees.find(id); it != tees.end()) return it->second.get();
  const std::string stem = std::string(kTeesDir) + "/" + id + "/" + id;
  std::unique_ptr<const mesh::TriMesh> loaded;
  if (DataExists(stem + "_sim.obj")) {
    auto m = mesh::ReadObj(DataPath(stem + "_sim.obj"));
    auto labels = pattern::ReadVertexLabels(DataPath(stem + "_sim_segmentation.txt"));
    EXPECT_TRUE(m.ok()) << m.status();
    EXPECT_TRUE(labels.ok()) << labels.status();
    if (m.ok() && labels.ok()) {
      m->name = id;
      const absl::Status s = pattern::ApplyVertexLabels(*labels, &*m);
      EXPECT_TRUE(s.ok()) << s;
      if (s.ok()) loaded = std::make_unique<const mesh::TriMesh>(*std::move(m));
    }
  }
  return tees.emplace(id, std::move(loaded)).first->second.get();
}

const FullBase* SharedFullBase() {
  static const FullBase* base = [] {
    const body::BodyTemplate* mh = SharedMakeHumanTemplate();
    auto obj = mesh::ReadObj(DataPath("makehuman/base.obj"));
    if (mh == nullptr || !obj.ok()) return static_cast<FullBase*>(nullptr);
    auto* out = new FullBase;
    out->mm = 100.0 * obj->positions;  // base.obj is in decimetres
    std::ifstream in(DataPath("makehuman/default_weights.mhw"));
    std::stringstream text;
    text << in.rdbuf();
    const nlohmann::json json = nlohmann::json::parse(text.str());
    std::vector<body::VertexInfluences> influences(out->mm.rows());
    for (const auto& [bone_name, list] : json["weights"].items()) {
      const int bone = mh->skeleton.FindBone(bone_name);
      if (bone < 0) continue;
      for (const auto& pair : list) influences[pair[0].get<int>()].push_back({bone, pair[1]});
    }
    auto weights = body::MakeSkinWeights(influences, mh->skeleton.num_bones());
    if (!weights.ok()) return static_cast<FullBase*>(nullptr);
    out->weights = *std::move(weights);
    return out;
  }();
  return base;
}

const mesh::Positions* SharedWalkPose() {
  static const mesh::Positions* walk = []() -> const mesh::Positions* {
    const body::BodyTemplate* mh = SharedMakeHumanTemplate();
    const FullBase* base = SharedFullBase();
    if (mh == nullptr || base == nullptr) return nullptr;
    auto bvh = body::ReadBvh(DataPath("makehuman/poses/walk1.bvh"));
    EXPECT_TRUE(bvh.ok()) << bvh.status();
    if (!bvh.ok()) return nullptr;
    auto pose = body::PoseFromBvhFrame(*bvh, bvh->num_frames() / 3, mh->skeleton);
    EXPECT_TRUE(pose.ok()) << pose.status();
    if (!pose.ok()) return nullptr;
    auto transforms = body::ComputeBoneTransforms(mh->skeleton, pose->pose);
    if (!transforms.ok()) return nullptr;
    auto posed = body::SkinPositions(base->mm, base->weights, *transforms);
    EXPECT_TRUE(posed.ok()) << posed.status();
    if (!posed.ok()) return nullptr;
    return new mesh::Positions(*std::move(posed));
  }();
  return walk;
}

}  // namespace tryon::testing
