#include "core/body/makehuman_template.h"

#include <cmath>
#include <fstream>
#include <sstream>
#include <utility>

#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"
#include "core/mesh/obj_io.h"
#include "core/mesh/validate.h"
#include "core/status_macros.h"

namespace tryon::body {

namespace {

using Json = nlohmann::ordered_json;

constexpr double kDecimetresToMm = 100.0;

absl::StatusOr<Json> ReadJsonFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open '", path, "'"));
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) return absl::DataLossError(absl::StrCat("error reading '", path, "'"));
  try {
    return Json::parse(buffer.str());
  } catch (const Json::exception& e) {
    return absl::InvalidArgumentError(absl::StrCat("'", path, "': malformed JSON: ", e.what()));
  }
}

absl::Status Invalid(const std::string& path, const std::string& why) {
  return absl::InvalidArgumentError(absl::StrCat("'", path, "': ", why));
}

// Reads [x, y, z] (three finite numbers).
bool ReadVector(const Json& value, Eigen::Vector3d& out) {
  if (!value.is_array() || value.size() != 3) return false;
  for (int k = 0; k < 3; ++k) {
    if (!value[k].is_number()) return false;
    out[k] = value[k].get<double>();
  }
  return out.allFinite();
}

struct BodySubset {
  mesh::TriMesh mesh;
  std::vector<int> original_vertex_index;
  std::vector<int> body_index;         // base.obj vertex -> body vertex or -1
  mesh::Positions original_positions;  // base.obj, decimetres
};

absl::StatusOr<BodySubset> LoadBody(const std::string& path) {
  ASSIGN_OR_RETURN(mesh::TriMesh full, mesh::ReadObj(path));
  int label = -1;
  for (int i = 0; i < static_cast<int>(full.label_names.size()); ++i) {
    if (full.label_names[i] == "body") label = i;
  }
  if (label < 0) return Invalid(path, "has no group 'body'");
  BodySubset out;
  const int num_vertices = full.num_vertices();
  out.body_index.assign(num_vertices, -1);
  std::vector<int> faces;
  for (int f = 0; f < full.num_faces(); ++f) {
    if (full.face_labels[f] != label) continue;
    faces.push_back(f);
    for (int k = 0; k < 3; ++k) out.body_index[full.faces(f, k)] = 0;
  }
  for (int v = 0; v < num_vertices; ++v) {
    if (out.body_index[v] < 0) continue;
    out.body_index[v] = static_cast<int>(out.original_vertex_index.size());
    out.original_vertex_index.push_back(v);
  }
  const int num_body = static_cast<int>(out.original_vertex_index.size());
  mesh::TriMesh& body = out.mesh;
  body.name = "makehuman";
  body.positions.resize(num_body, 3);
  for (int v = 0; v < num_body; ++v) {
    body.positions.row(v) = kDecimetresToMm * full.positions.row(out.original_vertex_index[v]);
  }
  if (full.has_normals()) {
    body.normals.resize(num_body, 3);
    for (int v = 0; v < num_body; ++v) {
      body.normals.row(v) = full.normals.row(out.original_vertex_index[v]);
    }
  }
  const int num_faces = static_cast<int>(faces.size());
  body.faces.resize(num_faces, 3);
  for (int i = 0; i < num_faces; ++i) {
    for (int k = 0; k < 3; ++k) body.faces(i, k) = out.body_index[full.faces(faces[i], k)];
  }
  if (full.has_uvs()) {
    // Keep the uv rows the body faces use, in file order.
    std::vector<int> uv_index(full.uvs.rows(), -1);
    for (int f : faces) {
      for (int k = 0; k < 3; ++k) uv_index[full.uv_faces(f, k)] = 0;
    }
    int num_uvs = 0;
    for (int& slot : uv_index) {
      if (slot >= 0) slot = num_uvs++;
    }
    body.uvs.resize(num_uvs, 2);
    for (int i = 0; i < static_cast<int>(uv_index.size()); ++i) {
      if (uv_index[i] >= 0) body.uvs.row(uv_index[i]) = full.uvs.row(i);
    }
    body.uv_faces.resize(num_faces, 3);
    for (int i = 0; i < num_faces; ++i) {
      for (int k = 0; k < 3; ++k) body.uv_faces(i, k) = uv_index[full.uv_faces(faces[i], k)];
    }
  }
  body.metadata["units"] = "mm";
  out.original_positions = std::move(full.positions);
  return out;
}

absl::StatusOr<Skeleton> LoadSkeleton(const std::string& path, const BodySubset& body,
                                      int& num_fixed) {
  ASSIGN_OR_RETURN(Json json, ReadJsonFile(path));
  if (!json.is_object() || !json.contains("bones") || !json["bones"].is_object() ||
      !json.contains("joints") || !json["joints"].is_object()) {
    return Invalid(path, "expected an object with \"bones\" and \"joints\" objects");
  }
  const int num_original = static_cast<int>(body.body_index.size());
  std::vector<Joint> joints;
  std::map<std::string, int> joint_index;
  num_fixed = 0;
  for (const auto& [name, list] : json["joints"].items()) {
    if (!list.is_array() || list.empty()) {
      return Invalid(path, absl::StrCat("joint '", name, "': expected a non-empty vertex list"));
    }
    Joint joint;
    joint.name = name;
    Eigen::Vector3d original_sum = Eigen::Vector3d::Zero();
    Eigen::Vector3d body_sum = Eigen::Vector3d::Zero();
    for (const Json& item : list) {
      if (!item.is_number_integer() || item.get<int64_t>() < 0 ||
          item.get<int64_t>() >= num_original) {
        return Invalid(path,
                       absl::StrCat("joint '", name, "': vertex ", item.dump(),
                                    " out of range for base.obj's ", num_original, " vertices"));
      }
      const int v = item.get<int>();
      const Eigen::Vector3d p = kDecimetresToMm * body.original_positions.row(v).transpose();
      original_sum += p;
      if (body.body_index[v] >= 0) {
        joint.vertices.push_back(body.body_index[v]);
        body_sum += p;
      }
    }
    const Eigen::Vector3d mean = original_sum / static_cast<double>(list.size());
    if (joint.vertices.empty()) {
      joint.offset = mean;  // fixed: the helper geometry it sits on is not part of the template
      ++num_fixed;
    } else if (joint.vertices.size() != list.size()) {
      joint.offset = mean - body_sum / static_cast<double>(joint.vertices.size());
    }
    joint.position = mean;
    joint_index.emplace(name, static_cast<int>(joints.size()));
    joints.push_back(std::move(joint));
  }

  const Json empty_object = Json::object();
  const Json& planes =
      json.contains("planes") && json["planes"].is_object() ? json["planes"] : empty_object;
  std::vector<Bone> bones;
  std::map<std::string, int> bone_index;
  std::vector<std::string> parent_names;
  for (const auto& [name, spec] : json["bones"].items()) {
    if (!spec.is_object()) return Invalid(path, absl::StrCat("bone '", name, "': not an object"));
    Bone bone;
    bone.name = name;
    auto end_point = [&](const char* key, Eigen::Vector3d& position, int& joint) -> absl::Status {
      if (!spec.contains(key)) return Invalid(path, absl::StrCat("bone '", name, "': no ", key));
      const Json& value = spec[key];
      if (value.is_string()) {
        const auto it = joint_index.find(value.get<std::string>());
        if (it == joint_index.end()) {
          return Invalid(path, absl::StrCat("bone '", name, "': ", key, " names unknown joint ",
                                            value.dump()));
        }
        joint = it->second;
        position = joints[joint].position;
        return absl::OkStatus();
      }
      if (!ReadVector(value, position)) {
        return Invalid(path, absl::StrCat("bone '", name, "': ", key,
                                          " is neither a joint name nor [x, y, z]"));
      }
      position *= kDecimetresToMm;
      return absl::OkStatus();
    };
    RETURN_IF_ERROR(end_point("head", bone.head, bone.head_joint));
    RETURN_IF_ERROR(end_point("tail", bone.tail, bone.tail_joint));
    if (spec.contains("roll") && !spec["roll"].is_null()) {
      if (!spec["roll"].is_number()) {
        return Invalid(path, absl::StrCat("bone '", name, "': roll is not a number"));
      }
      bone.roll = spec["roll"].get<double>();
    }
    if (spec.contains("rotation_plane") && spec["rotation_plane"].is_string()) {
      const std::string plane = spec["rotation_plane"].get<std::string>();
      if (!planes.contains(plane) || !planes[plane].is_array() || planes[plane].size() != 3) {
        return Invalid(path,
                       absl::StrCat("bone '", name, "': unknown rotation plane '", plane, "'"));
      }
      for (int k = 0; k < 3; ++k) {
        const Json& joint_name = planes[plane][k];
        const auto it = joint_name.is_string() ? joint_index.find(joint_name.get<std::string>())
                                               : joint_index.end();
        if (it == joint_index.end()) {
          return Invalid(
              path, absl::StrCat("plane '", plane, "' names unknown joint ", joint_name.dump()));
        }
        bone.plane_joints[k] = it->second;
      }
    }
    std::string parent;
    if (spec.contains("parent") && !spec["parent"].is_null()) {
      if (!spec["parent"].is_string()) {
        return Invalid(path, absl::StrCat("bone '", name, "': parent is not a name"));
      }
      parent = spec["parent"].get<std::string>();
    }
    bone_index.emplace(name, static_cast<int>(bones.size()));
    parent_names.push_back(parent);
    bones.push_back(std::move(bone));
  }
  for (int b = 0; b < static_cast<int>(bones.size()); ++b) {
    if (parent_names[b].empty()) continue;
    const auto it = bone_index.find(parent_names[b]);
    if (it == bone_index.end()) {
      return Invalid(
          path, absl::StrCat("bone '", bones[b].name, "': unknown parent '", parent_names[b], "'"));
    }
    bones[b].parent = it->second;
  }
  auto skeleton = Skeleton::Create(std::move(bones), std::move(joints));
  if (!skeleton.ok()) return Invalid(path, std::string(skeleton.status().message()));
  return skeleton;
}

absl::StatusOr<SkinWeights> LoadWeights(const std::string& path, const BodySubset& body,
                                        const Skeleton& skeleton) {
  ASSIGN_OR_RETURN(Json json, ReadJsonFile(path));
  if (!json.is_object() || !json.contains("weights") || !json["weights"].is_object()) {
    return Invalid(path, "expected an object with a \"weights\" object");
  }
  const int num_original = static_cast<int>(body.body_index.size());
  std::vector<VertexInfluences> per_vertex(body.original_vertex_index.size());
  for (const auto& [name, list] : json["weights"].items()) {
    const int bone = skeleton.FindBone(name);
    if (bone < 0) return Invalid(path, absl::StrCat("weights for unknown bone '", name, "'"));
    if (!list.is_array()) return Invalid(path, absl::StrCat("bone '", name, "': not a list"));
    for (const Json& entry : list) {
      if (!entry.is_array() || entry.size() != 2 || !entry[0].is_number_integer() ||
          !entry[1].is_number()) {
        return Invalid(
            path, absl::StrCat("bone '", name, "': expected [vertex, weight], got ", entry.dump()));
      }
      const int64_t v = entry[0].get<int64_t>();
      const double w = entry[1].get<double>();
      if (v < 0 || v >= num_original) {
        return Invalid(
            path, absl::StrCat("bone '", name, "': vertex ", v, " out of range for base.obj's ",
                               num_original, " vertices"));
      }
      if (!std::isfinite(w) || w < 0.0) {
        return Invalid(path, absl::StrCat("bone '", name, "': bad weight ", entry[1].dump()));
      }
      const int b = body.body_index[v];
      if (b >= 0) per_vertex[b].emplace_back(bone, w);
    }
  }
  auto weights = MakeSkinWeights(per_vertex, skeleton.num_bones(), /*normalize=*/true);
  if (!weights.ok()) return Invalid(path, std::string(weights.status().message()));
  return weights;
}

}  // namespace

absl::Status ValidateBodyTemplate(const BodyTemplate& body, double sum_tolerance) {
  auto fail = [&](const std::string& why) {
    return absl::InvalidArgumentError(absl::StrCat("template '", body.mesh.name, "': ", why));
  };
  absl::Status status = mesh::ValidateStructure(body.mesh);
  if (!status.ok()) return fail(std::string(status.message()));
  const int num_vertices = body.mesh.num_vertices();
  if (body.skeleton.num_bones() == 0) return fail("has no skeleton");
  if (body.skeleton.MaxJointVertex() >= num_vertices) {
    return fail(absl::StrCat("a skeleton joint uses vertex ", body.skeleton.MaxJointVertex(),
                             " of a mesh of ", num_vertices, " vertices"));
  }
  if (body.weights.num_vertices() == 0) return fail("has no skin weights");
  status =
      ValidateSkinWeights(body.weights, num_vertices, body.skeleton.num_bones(), sum_tolerance);
  if (!status.ok()) return fail(std::string(status.message()));
  if (!body.original_vertex_index.empty()) {
    if (static_cast<int>(body.original_vertex_index.size()) != num_vertices) {
      return fail(absl::StrCat("original_vertex_index has ", body.original_vertex_index.size(),
                               " entries for ", num_vertices, " vertices"));
    }
    for (int v = 0; v < num_vertices; ++v) {
      if (body.original_vertex_index[v] < 0) {
        return fail(absl::StrCat("original_vertex_index of vertex ", v, " is negative"));
      }
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<BodyTemplate> LoadMakeHumanTemplate(const std::string& makehuman_dir) {
  const std::string dir =
      makehuman_dir.empty() || makehuman_dir.back() == '/' ? makehuman_dir : makehuman_dir + "/";
  ASSIGN_OR_RETURN(BodySubset body, LoadBody(dir + "base.obj"));
  int num_fixed = 0;
  ASSIGN_OR_RETURN(Skeleton skeleton, LoadSkeleton(dir + "default.mhskel", body, num_fixed));
  ASSIGN_OR_RETURN(SkinWeights weights, LoadWeights(dir + "default_weights.mhw", body, skeleton));
  BodyTemplate result;
  result.mesh = std::move(body.mesh);
  result.skeleton = std::move(skeleton);
  result.weights = std::move(weights);
  result.original_vertex_index = std::move(body.original_vertex_index);
  result.metadata = {
      {"source", "makehuman"},
      {"license", "CC0-1.0"},
      {"source_vertices", absl::StrCat(body.body_index.size())},
      {"fixed_joints", absl::StrCat(num_fixed)},
  };
  RETURN_IF_ERROR(ValidateBodyTemplate(result));
  return result;
}

mesh::TriMesh TemplateAtSourcePositions(const BodyTemplate& body, const mesh::Positions& source,
                                        std::string name) {
  mesh::TriMesh out = body.mesh;
  out.name = std::move(name);
  for (int v = 0; v < out.num_vertices(); ++v) {
    out.positions.row(v) = source.row(body.original_vertex_index[v]);
  }
  return out;
}

}  // namespace tryon::body
