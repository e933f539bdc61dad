#include "core/body/template_file.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <utility>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "core/mesh/draco_codec.h"
#include "core/status_macros.h"

namespace tryon::body {

namespace {

using Json = nlohmann::json;

constexpr char kBonesAttribute[] = "skin_bones";
constexpr char kWeightsAttribute[] = "skin_weights";
constexpr char kOriginalIndexAttribute[] = "original_vertex_index";
constexpr char kUnitsKey[] = "units";
constexpr char kFormatKey[] = "tryon.body.format";
constexpr char kFormatValue[] = "tryon-body-template";
constexpr char kVersionKey[] = "tryon.body.version";
constexpr char kSkeletonKey[] = "tryon.body.skeleton";
constexpr char kMetaPrefix[] = "tryon.body.meta.";

Json VectorJson(const Eigen::Vector3d& v) { return Json::array({v.x(), v.y(), v.z()}); }

bool ReadVector(const Json& value, Eigen::Vector3d& out) {
  if (!value.is_array() || value.size() != 3) return false;
  for (int k = 0; k < 3; ++k) {
    if (!value[k].is_number()) return false;
    out[k] = value[k].get<double>();
  }
  return out.allFinite();
}

bool ReadInt(const Json& object, const char* key, int& out) {
  if (!object.contains(key) || !object[key].is_number_integer()) return false;
  const int64_t value = object[key].get<int64_t>();
  if (value < INT32_MIN || value > INT32_MAX) return false;
  out = static_cast<int>(value);
  return true;
}

std::string SkeletonJson(const Skeleton& skeleton) {
  Json bones = Json::array();
  for (const Bone& bone : skeleton.bones()) {
    Json b = {{"name", bone.name},
              {"parent", bone.parent},
              {"head", VectorJson(bone.head)},
              {"tail", VectorJson(bone.tail)},
              {"head_joint", bone.head_joint},
              {"tail_joint", bone.tail_joint},
              {"roll", bone.roll}};
    if (bone.has_plane()) {
      b["plane"] = {bone.plane_joints[0], bone.plane_joints[1], bone.plane_joints[2]};
    }
    bones.push_back(std::move(b));
  }
  Json joints = Json::array();
  for (const Joint& joint : skeleton.joints()) {
    joints.push_back({{"name", joint.name},
                      {"vertices", joint.vertices},
                      {"offset", VectorJson(joint.offset)},
                      {"position", VectorJson(joint.position)}});
  }
  return Json{{"bones", std::move(bones)}, {"joints", std::move(joints)}}.dump();
}

absl::StatusOr<Skeleton> ParseSkeletonJson(const std::string& text, const std::string& what) {
  auto fail = [&](const std::string& why) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": skeleton: ", why));
  };
  Json json;
  try {
    json = Json::parse(text);
  } catch (const Json::exception& e) {
    return fail(absl::StrCat("malformed JSON: ", e.what()));
  }
  if (!json.is_object() || !json.contains("bones") || !json["bones"].is_array() ||
      !json.contains("joints") || !json["joints"].is_array()) {
    return fail("expected {\"bones\": [...], \"joints\": [...]}");
  }
  std::vector<Joint> joints;
  for (const Json& j : json["joints"]) {
    Joint joint;
    if (!j.is_object() || !j.contains("name") || !j["name"].is_string() ||
        !j.contains("vertices") || !j["vertices"].is_array() || !j.contains("offset") ||
        !ReadVector(j["offset"], joint.offset) || !j.contains("position") ||
        !ReadVector(j["position"], joint.position)) {
      return fail(absl::StrCat("joint ", joints.size(), " is malformed"));
    }
    joint.name = j["name"].get<std::string>();
    for (const Json& v : j["vertices"]) {
      if (!v.is_number_integer() || v.get<int64_t>() < 0 || v.get<int64_t>() > INT32_MAX) {
        return fail(absl::StrCat("joint '", joint.name, "': bad vertex ", v.dump()));
      }
      joint.vertices.push_back(v.get<int>());
    }
    joints.push_back(std::move(joint));
  }
  std::vector<Bone> bones;
  for (const Json& b : json["bones"]) {
    Bone bone;
    if (!b.is_object() || !b.contains("name") || !b["name"].is_string() ||
        !ReadInt(b, "parent", bone.parent) || !b.contains("head") ||
        !ReadVector(b["head"], bone.head) || !b.contains("tail") ||
        !ReadVector(b["tail"], bone.tail) || !ReadInt(b, "head_joint", bone.head_joint) ||
        !ReadInt(b, "tail_joint", bone.tail_joint)) {
      return fail(absl::StrCat("bone ", bones.size(), " is malformed"));
    }
    bone.name = b["name"].get<std::string>();
    if (b.contains("roll")) {
      if (!b["roll"].is_number()) return fail(absl::StrCat("bone '", bone.name, "': bad roll"));
      bone.roll = b["roll"].get<double>();
    }
    if (b.contains("plane")) {
      const Json& plane = b["plane"];
      if (!plane.is_array() || plane.size() != 3) {
        return fail(absl::StrCat("bone '", bone.name, "': bad plane"));
      }
      for (int k = 0; k < 3; ++k) {
        if (!plane[k].is_number_integer()) {
          return fail(absl::StrCat("bone '", bone.name, "': bad plane"));
        }
        bone.plane_joints[k] = plane[k].get<int>();
      }
    }
    bones.push_back(std::move(bone));
  }
  // Bones are stored in bone order (parents first), which Create keeps.
  const std::vector<Bone> stored = bones;
  auto skeleton = Skeleton::Create(std::move(bones), std::move(joints));
  if (!skeleton.ok()) return fail(std::string(skeleton.status().message()));
  for (int b = 0; b < skeleton->num_bones(); ++b) {
    if (skeleton->bone(b).name != stored[b].name) {
      return fail(absl::StrCat("bone '", stored[b].name, "' is listed before its parent"));
    }
  }
  return skeleton;
}

absl::Status ErrnoStatus(int err, const std::string& what) {
  const std::string message = absl::StrCat(what, ": ", std::strerror(err));
  if (err == ENOENT || err == ENOTDIR) return absl::NotFoundError(message);
  if (err == EACCES || err == EPERM) return absl::PermissionDeniedError(message);
  return absl::InternalError(message);
}

// An integer stored in a float attribute, exactly.
bool AsIndex(double value, int& out) {
  if (!(std::abs(value) < 16777216.0) || value != std::round(value)) return false;
  out = static_cast<int>(value);
  return true;
}

}  // namespace

absl::StatusOr<std::string> EncodeTemplate(const BodyTemplate& body) {
  RETURN_IF_ERROR(ValidateBodyTemplate(body));
  auto fail = [&](const std::string& why) {
    return absl::InvalidArgumentError(absl::StrCat("template '", body.mesh.name, "': ", why));
  };
  mesh::TriMesh mesh = body.mesh;
  for (const char* name : {kBonesAttribute, kWeightsAttribute, kOriginalIndexAttribute}) {
    if (mesh.vertex_attributes.count(name) > 0) {
      return fail(absl::StrCat("the mesh already has a vertex attribute '", name, "'"));
    }
  }
  for (const auto& [key, value] : mesh.metadata) {
    if (key.rfind("tryon.body.", 0) == 0) {
      return fail(absl::StrCat("the mesh metadata key '", key, "' is reserved"));
    }
  }
  if (mesh.metadata.count(kUnitsKey) > 0 && mesh.metadata.at(kUnitsKey) != "mm") {
    return fail(absl::StrCat("the mesh's units are '", mesh.metadata.at(kUnitsKey),
                             "', templates are in mm"));
  }
  const int num_vertices = mesh.num_vertices();
  const int k_max = body.weights.max_influences();
  Eigen::MatrixXd bones(num_vertices, k_max), weights(num_vertices, k_max);
  for (int v = 0; v < num_vertices; ++v) {
    for (int k = 0; k < k_max; ++k) {
      bones(v, k) = body.weights.bones(v, k);
      weights(v, k) = body.weights.weights(v, k);
    }
  }
  mesh.vertex_attributes[kBonesAttribute] = std::move(bones);
  mesh.vertex_attributes[kWeightsAttribute] = std::move(weights);
  if (!body.original_vertex_index.empty()) {
    Eigen::MatrixXd original(num_vertices, 1);
    for (int v = 0; v < num_vertices; ++v) {
      if (body.original_vertex_index[v] >= (1 << 24)) {
        return fail("original_vertex_index beyond 2^24 cannot be stored exactly");
      }
      original(v, 0) = body.original_vertex_index[v];
    }
    mesh.vertex_attributes[kOriginalIndexAttribute] = std::move(original);
  }
  if (num_vertices >= (1 << 24)) return fail("too many vertices for a template file");
  // (insert_or_assign with std::string: GCC 12 warns falsely (-Wrestrict) on map[key] = "literal")
  mesh.metadata.insert_or_assign(kUnitsKey, std::string("mm"));
  mesh.metadata.insert_or_assign(kFormatKey, std::string(kFormatValue));
  mesh.metadata.insert_or_assign(kVersionKey, std::string("1"));
  mesh.metadata.insert_or_assign(kSkeletonKey, SkeletonJson(body.skeleton));
  for (const auto& [key, value] : body.metadata) {
    mesh.metadata[absl::StrCat(kMetaPrefix, key)] = value;
  }
  return mesh::EncodeDraco(mesh);
}

absl::StatusOr<BodyTemplate> DecodeTemplate(std::string_view bytes, std::string name) {
  const std::string what = absl::StrCat("template '", name, "'");
  auto fail = [&](const std::string& why) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": ", why));
  };
  ASSIGN_OR_RETURN(mesh::TriMesh mesh, mesh::DecodeDraco(bytes, name));
  const int num_vertices = mesh.num_vertices();

  auto meta = [&](const char* key) -> const std::string* {
    const auto it = mesh.metadata.find(key);
    return it == mesh.metadata.end() ? nullptr : &it->second;
  };
  const std::string* format = meta(kFormatKey);
  if (format != nullptr && *format != kFormatValue) {
    return fail(absl::StrCat("format is '", *format, "', expected '", kFormatValue, "'"));
  }
  const std::string* version = meta(kVersionKey);
  if (version != nullptr && *version != "1") {
    return fail(absl::StrCat("unsupported template version '", *version, "'"));
  }
  const std::string* skeleton_text = meta(kSkeletonKey);
  if (skeleton_text == nullptr) return fail("has no skeleton");
  BodyTemplate body;
  ASSIGN_OR_RETURN(body.skeleton, ParseSkeletonJson(*skeleton_text, what));
  if (body.skeleton.num_bones() == 0) return fail("has no skeleton (no bones)");

  const auto bones_it = mesh.vertex_attributes.find(kBonesAttribute);
  const auto weights_it = mesh.vertex_attributes.find(kWeightsAttribute);
  if (bones_it == mesh.vertex_attributes.end() || weights_it == mesh.vertex_attributes.end()) {
    return fail("has no skin weights");
  }
  const Eigen::MatrixXd& bones = bones_it->second;
  const Eigen::MatrixXd& weights = weights_it->second;
  if (bones.rows() != num_vertices || weights.rows() != num_vertices ||
      bones.cols() != weights.cols()) {
    return fail(absl::StrCat("skin_bones is ", bones.rows(), " x ", bones.cols(),
                             " and skin_weights ", weights.rows(), " x ", weights.cols(), " for ",
                             num_vertices, " vertices"));
  }
  const int num_bones = body.skeleton.num_bones();
  const int k_max = static_cast<int>(bones.cols());
  body.weights.bones.resize(num_vertices, k_max);
  body.weights.weights.resize(num_vertices, k_max);
  for (int v = 0; v < num_vertices; ++v) {
    double sum = 0.0;
    for (int k = 0; k < k_max; ++k) {
      int bone = 0;
      const double w = weights(v, k);
      if (!AsIndex(bones(v, k), bone) || bone < -1 || bone >= num_bones) {
        return fail(absl::StrCat("vertex ", v, ": skin bone ", bones(v, k),
                                 " is not a bone index in [0, ", num_bones, ")"));
      }
      if (!std::isfinite(w) || w < 0.0 || (bone == -1 && w != 0.0)) {
        return fail(absl::StrCat("vertex ", v, ": bad skin weight ", w));
      }
      body.weights.bones(v, k) = bone;
      body.weights.weights(v, k) = w;
      sum += w;
    }
    if (!(sum > 0.0)) return fail(absl::StrCat("vertex ", v, " has no skin weight"));
    if (std::abs(sum - 1.0) > 1e-4) {
      return fail(absl::StrCat("vertex ", v, ": skin weights sum to ", sum, ", not 1"));
    }
    body.weights.weights.row(v) /= sum;
  }
  mesh.vertex_attributes.erase(bones_it);
  mesh.vertex_attributes.erase(weights_it);
  const std::string* units = meta(kUnitsKey);
  if (units == nullptr) return fail("has no units (expected 'mm')");
  if (*units != "mm") return fail(absl::StrCat("units are '", *units, "', expected 'mm'"));

  const auto original_it = mesh.vertex_attributes.find(kOriginalIndexAttribute);
  if (original_it != mesh.vertex_attributes.end()) {
    const Eigen::MatrixXd& original = original_it->second;
    if (original.rows() != num_vertices || original.cols() != 1) {
      return fail("original_vertex_index is not one column per vertex");
    }
    body.original_vertex_index.resize(num_vertices);
    for (int v = 0; v < num_vertices; ++v) {
      if (!AsIndex(original(v, 0), body.original_vertex_index[v]) ||
          body.original_vertex_index[v] < 0) {
        return fail(absl::StrCat("vertex ", v, ": bad original_vertex_index ", original(v, 0)));
      }
    }
    mesh.vertex_attributes.erase(original_it);
  }

  const std::string prefix = kMetaPrefix;
  for (auto it = mesh.metadata.begin(); it != mesh.metadata.end();) {
    if (it->first.rfind(prefix, 0) == 0) {
      body.metadata[it->first.substr(prefix.size())] = it->second;
      it = mesh.metadata.erase(it);
    } else if (it->first.rfind("tryon.body.", 0) == 0) {
      it = mesh.metadata.erase(it);
    } else {
      ++it;
    }
  }
  body.mesh = std::move(mesh);
  absl::Status status = ValidateBodyTemplate(body, 1e-9);
  if (!status.ok()) return status;
  return body;
}

absl::Status WriteTemplateFile(const BodyTemplate& body, const std::string& path) {
  ASSIGN_OR_RETURN(const std::string bytes, EncodeTemplate(body));
  std::FILE* file = std::fopen(path.c_str(), "wb");
  if (file == nullptr) {
    return ErrnoStatus(errno, absl::StrCat("cannot open '", path, "' for writing"));
  }
  const bool wrote = std::fwrite(bytes.data(), 1, bytes.size(), file) == bytes.size();
  int err = errno;
  const bool closed = std::fclose(file) == 0;
  if (wrote && !closed) err = errno;
  if (!wrote || !closed) return ErrnoStatus(err, absl::StrCat("cannot write '", path, "'"));
  return absl::OkStatus();
}

absl::StatusOr<BodyTemplate> ReadTemplateFile(const std::string& path) {
  std::FILE* file = std::fopen(path.c_str(), "rb");
  if (file == nullptr) return ErrnoStatus(errno, absl::StrCat("cannot open '", path, "'"));
  std::string bytes;
  char buf[1 << 16];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof(buf), file)) > 0) bytes.append(buf, n);
  const bool failed = std::ferror(file) != 0;
  const int err = errno;
  std::fclose(file);
  if (failed) return ErrnoStatus(err, absl::StrCat("cannot read '", path, "'"));
  return DecodeTemplate(bytes, path);
}

}  // namespace tryon::body
