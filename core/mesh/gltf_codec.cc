#include "core/mesh/gltf_codec.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <memory>
#include <tuple>
#include <vector>

#include <draco/compression/draco_compression_options.h>
#include <draco/core/decoder_buffer.h>
#include <draco/core/encoder_buffer.h>
#include <draco/io/gltf_decoder.h>
#include <draco/io/gltf_encoder.h>
#include <draco/mesh/mesh.h>
#include <draco/scene/scene.h>
#include <draco/scene/scene_utils.h>
#include <nlohmann/json.hpp>

#include "absl/strings/str_cat.h"

namespace tryon::mesh {
namespace {

constexpr double kMetresPerMm = 1e-3;
constexpr char kVertexIdAttribute[] = "_VERTEX_ID";
constexpr uint32_t kGlbMagic = 0x46546C67;   // "glTF"
constexpr uint32_t kJsonChunk = 0x4E4F534A;  // "JSON"
constexpr uint32_t kBinChunk = 0x004E4942;   // "BIN\0"

// Distinct, light panel colours (sRGB-ish linear factors), cycled for more labels.
constexpr std::array<std::array<float, 3>, 10> kPalette = {{{0.85f, 0.33f, 0.31f},
                                                            {0.30f, 0.55f, 0.85f},
                                                            {0.40f, 0.75f, 0.40f},
                                                            {0.95f, 0.70f, 0.25f},
                                                            {0.60f, 0.45f, 0.80f},
                                                            {0.35f, 0.75f, 0.75f},
                                                            {0.90f, 0.50f, 0.70f},
                                                            {0.60f, 0.60f, 0.35f},
                                                            {0.50f, 0.50f, 0.50f},
                                                            {0.80f, 0.60f, 0.45f}}};

uint32_t ReadU32(std::string_view bytes, size_t at) {
  uint32_t value = 0;
  std::memcpy(&value, bytes.data() + at, sizeof(value));
  return value;
}

void AppendU32(std::string& out, uint32_t value) {
  char buffer[sizeof(value)];
  std::memcpy(buffer, &value, sizeof(value));
  out.append(buffer, sizeof(value));
}

absl::Status CheckWritable(const TriMesh& mesh) {
  const int nv = mesh.num_vertices(), nf = mesh.num_faces();
  if (nf == 0) return absl::InvalidArgumentError(absl::StrCat(mesh.name, ": no faces to write"));
  if (!mesh.positions.allFinite()) {
    return absl::InvalidArgumentError(absl::StrCat(mesh.name, ": non-finite positions"));
  }
  if (mesh.faces.minCoeff() < 0 || mesh.faces.maxCoeff() >= nv) {
    return absl::InvalidArgumentError(absl::StrCat(mesh.name, ": a face index is out of range"));
  }
  if (mesh.has_normals() && mesh.normals.rows() != nv) {
    return absl::InvalidArgumentError(absl::StrCat(mesh.name, ": normals do not fit the vertices"));
  }
  if (mesh.has_uvs() && (mesh.uv_faces.rows() != nf || mesh.uv_faces.minCoeff() < 0 ||
                         mesh.uv_faces.maxCoeff() >= mesh.uvs.rows())) {
    return absl::InvalidArgumentError(absl::StrCat(mesh.name, ": UV faces do not fit"));
  }
  if (mesh.has_face_labels()) {
    if (static_cast<int>(mesh.face_labels.size()) != nf) {
      return absl::InvalidArgumentError(absl::StrCat(mesh.name, ": labels do not fit the faces"));
    }
    for (int32_t label : mesh.face_labels) {
      if (label < 0 || label >= static_cast<int32_t>(mesh.label_names.size())) {
        return absl::InvalidArgumentError(absl::StrCat(mesh.name, ": a face label has no name"));
      }
    }
  }
  return absl::OkStatus();
}

// Adds an identity-mapped attribute of `num_points` values to `dm` and returns it.
draco::PointAttribute* AddPointAttribute(draco::Mesh& dm, draco::GeometryAttribute::Type type,
                                         draco::DataType data_type, int components, int byte_size) {
  draco::GeometryAttribute ga;
  ga.Init(type, nullptr, static_cast<int8_t>(components), data_type, false, byte_size * components,
          0);
  const int id = dm.AddAttribute(ga, /*identity_mapping=*/true, dm.num_points());
  return dm.attribute(id);
}

absl::Status CheckSkin(const TriMesh& mesh, const GlbSkin& skin) {
  const size_t n = skin.joint_names.size();
  if (n == 0 || skin.parents.size() != n || skin.heads.size() != n) {
    return absl::InvalidArgumentError("glb skin: joint names, parents and heads must match");
  }
  int roots = 0;
  for (size_t j = 0; j < n; ++j) {
    // Parents before children (a skeleton in bone order), so the joint tree has no cycle.
    if (skin.parents[j] >= static_cast<int>(j) || skin.parents[j] < -1) {
      return absl::InvalidArgumentError("glb skin: a joint's parent must come before it");
    }
    roots += skin.parents[j] < 0;
  }
  if (roots != 1) return absl::InvalidArgumentError("glb skin: the joints need one root");
  if (skin.joints.rows() != mesh.num_vertices() || skin.weights.rows() != mesh.num_vertices()) {
    return absl::InvalidArgumentError("glb skin: one row of joints and weights per vertex");
  }
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    double sum = 0;
    for (int k = 0; k < 4; ++k) {
      const int j = skin.joints(v, k);
      if (j < -1 || j >= static_cast<int>(n)) {
        return absl::InvalidArgumentError("glb skin: a joint index is out of range");
      }
      if (j >= 0) sum += std::max(0.0, skin.weights(v, k));
    }
    if (!(sum > 0.0)) {
      return absl::InvalidArgumentError(absl::StrCat("glb skin: vertex ", v, " has no weight"));
    }
  }
  return absl::OkStatus();
}

// Adds the glTF skin: joint nodes under the scene's root list, the inverse bind matrices of the
// rest pose, and the skin on every node that carries a mesh.
void AddSkin(const GlbSkin& skin, draco::Scene& scene) {
  std::vector<draco::SceneNodeIndex> mesh_nodes;
  for (int i = 0; i < scene.NumNodes(); ++i) {
    const draco::SceneNodeIndex index(i);
    if (scene.GetNode(index)->GetMeshGroupIndex() != draco::kInvalidMeshGroupIndex) {
      mesh_nodes.push_back(index);
    }
  }
  const draco::SkinIndex skin_index = scene.AddSkin();
  draco::Skin* out = scene.GetSkin(skin_index);
  std::vector<draco::SceneNodeIndex> nodes;
  for (size_t j = 0; j < skin.joint_names.size(); ++j) {
    const draco::SceneNodeIndex node = scene.AddNode();
    nodes.push_back(node);
    draco::SceneNode* joint = scene.GetNode(node);
    joint->SetName(skin.joint_names[j]);
    const int parent = skin.parents[j];
    const Eigen::Vector3d local =
        (parent < 0 ? skin.heads[j] : Eigen::Vector3d(skin.heads[j] - skin.heads[parent])) *
        kMetresPerMm;
    draco::TrsMatrix trs;
    trs.SetTranslation(local);
    joint->SetTrsMatrix(trs);
    if (parent < 0) {
      scene.AddRootNodeIndex(node);
      out->SetJointRoot(node);
    } else {
      scene.GetNode(nodes[parent])->AddChildIndex(node);
      joint->AddParentIndex(nodes[parent]);
    }
    out->AddJoint(node);
  }
  // Column-major 4x4 per joint: the translation that takes the joint's rest place to the origin.
  draco::NodeAnimationData& inverse_bind = out->GetInverseBindMatrices();
  inverse_bind.SetType(draco::NodeAnimationData::Type::MAT4);
  inverse_bind.SetCount(static_cast<int>(skin.joint_names.size()));
  std::vector<float>& data = *inverse_bind.GetMutableData();
  for (const Eigen::Vector3d& head : skin.heads) {
    const Eigen::Vector3d t = -head * kMetresPerMm;
    const float m[16] = {1,
                         0,
                         0,
                         0,
                         0,
                         1,
                         0,
                         0,
                         0,
                         0,
                         1,
                         0,
                         static_cast<float>(t.x()),
                         static_cast<float>(t.y()),
                         static_cast<float>(t.z()),
                         1};
    data.insert(data.end(), m, m + 16);
  }
  for (const draco::SceneNodeIndex& node : mesh_nodes)
    scene.GetNode(node)->SetSkinIndex(skin_index);
}

}  // namespace

bool LooksLikeGlb(std::string_view bytes) {
  return bytes.size() >= 12 && ReadU32(bytes, 0) == kGlbMagic;
}

namespace {

// The Draco mesh the glTF encoder writes: points, attributes, materials (one per label) and
// compression settings. `mesh` and `skin` are checked.
std::unique_ptr<draco::Mesh> BuildDracoMesh(const TriMesh& mesh, const GlbOptions& options,
                                            const GlbSkin* skin) {
  const int nv = mesh.num_vertices(), nf = mesh.num_faces();
  const bool uvs = mesh.has_uvs(), labels = mesh.has_face_labels();
  // Points: one per (vertex, UV, label) in use; point v is vertex v's first corner, so the plain
  // file keeps the vertex order, and the split copies follow.
  using Key = std::tuple<int, int, int>;
  std::vector<Key> first(nv, Key{-1, -1, -1});
  std::vector<Key> points;
  points.reserve(nv);
  for (int v = 0; v < nv; ++v) points.emplace_back(v, -1, -1);
  std::map<Key, int> extra;
  std::vector<std::array<int, 3>> corners(nf);
  for (int f = 0; f < nf; ++f) {
    for (int k = 0; k < 3; ++k) {
      const int v = mesh.faces(f, k);
      const Key key{v, uvs ? mesh.uv_faces(f, k) : -1, labels ? mesh.face_labels[f] : -1};
      if (std::get<0>(first[v]) < 0) {
        first[v] = key;
        points[v] = key;
        corners[f][k] = v;
      } else if (first[v] == key) {
        corners[f][k] = v;
      } else {
        auto [it, added] = extra.emplace(key, static_cast<int>(points.size()));
        if (added) points.push_back(key);
        corners[f][k] = it->second;
      }
    }
  }
  auto owned = std::make_unique<draco::Mesh>();
  draco::Mesh& dm = *owned;
  dm.set_num_points(static_cast<uint32_t>(points.size()));
  for (int f = 0; f < nf; ++f) {
    draco::Mesh::Face face;
    for (int k = 0; k < 3; ++k) face[k] = draco::PointIndex(static_cast<uint32_t>(corners[f][k]));
    dm.AddFace(face);
  }
  draco::PointAttribute* position =
      AddPointAttribute(dm, draco::GeometryAttribute::POSITION, draco::DT_FLOAT32, 3, 4);
  draco::PointAttribute* normal =
      mesh.has_normals()
          ? AddPointAttribute(dm, draco::GeometryAttribute::NORMAL, draco::DT_FLOAT32, 3, 4)
          : nullptr;
  draco::PointAttribute* uv =
      uvs ? AddPointAttribute(dm, draco::GeometryAttribute::TEX_COORD, draco::DT_FLOAT32, 2, 4)
          : nullptr;
  // _VERTEX_ID (a glTF application-specific attribute): each point's vertex of the mesh, as a
  // float (exact below 2^24 vertices; quantized by Draco, see below: round it). Draco's glTF
  // encoder renumbers the points in the order the triangles first use them, and its compression
  // reorders them again; this names them.
  draco::PointAttribute* vertex_id =
      AddPointAttribute(dm, draco::GeometryAttribute::GENERIC, draco::DT_FLOAT32, 1, 4);
  {
    auto md = std::make_unique<draco::AttributeMetadata>();
    md->AddEntryString(draco::GltfEncoder::kDracoMetadataGltfAttributeName, kVertexIdAttribute);
    dm.AddAttributeMetadata(dm.GetAttributeIdByUniqueId(vertex_id->unique_id()), std::move(md));
  }
  draco::PointAttribute* joints =
      skin ? AddPointAttribute(dm, draco::GeometryAttribute::JOINTS, draco::DT_UINT16, 4, 2)
           : nullptr;
  draco::PointAttribute* weights =
      skin ? AddPointAttribute(dm, draco::GeometryAttribute::WEIGHTS, draco::DT_FLOAT32, 4, 4)
           : nullptr;
  // The material attribute has one value per material and maps each point to its face's:
  // Draco's glTF encoder splits the mesh into one primitive per value.
  draco::PointAttribute* material = nullptr;
  if (labels) {
    draco::GeometryAttribute ga;
    ga.Init(draco::GeometryAttribute::MATERIAL, nullptr, 1, draco::DT_UINT32, false, 4, 0);
    const int id = dm.AddAttribute(ga, /*identity_mapping=*/false,
                                   static_cast<uint32_t>(mesh.label_names.size()));
    material = dm.attribute(id);
    for (uint32_t m = 0; m < mesh.label_names.size(); ++m) {
      material->SetAttributeValue(draco::AttributeValueIndex(m), &m);
    }
  }
  for (size_t p = 0; p < points.size(); ++p) {
    const auto [v, t, label] = points[p];
    const draco::AttributeValueIndex index(static_cast<uint32_t>(p));
    const std::array<float, 3> xyz = {static_cast<float>(mesh.positions(v, 0) * kMetresPerMm),
                                      static_cast<float>(mesh.positions(v, 1) * kMetresPerMm),
                                      static_cast<float>(mesh.positions(v, 2) * kMetresPerMm)};
    position->SetAttributeValue(index, xyz.data());
    if (normal != nullptr) {
      Eigen::Vector3d n = mesh.normals.row(v).transpose();
      n = n.norm() > 0.0 ? Eigen::Vector3d(n.normalized()) : Eigen::Vector3d::UnitY();
      const std::array<float, 3> nxyz = {static_cast<float>(n.x()), static_cast<float>(n.y()),
                                         static_cast<float>(n.z())};
      normal->SetAttributeValue(index, nxyz.data());
    }
    if (uv != nullptr) {
      // OBJ's convention (origin bottom left); Draco's glTF encoder flips v to glTF's.
      const std::array<float, 2> st = {t >= 0 ? static_cast<float>(mesh.uvs(t, 0)) : 0.0f,
                                       t >= 0 ? static_cast<float>(mesh.uvs(t, 1)) : 0.0f};
      uv->SetAttributeValue(index, st.data());
    }
    const float id = static_cast<float>(v);
    vertex_id->SetAttributeValue(index, &id);
    if (skin != nullptr) {
      // glTF: four joints, unused ones joint 0 with weight 0, weights summing to 1.
      std::array<uint16_t, 4> j{};
      std::array<float, 4> w{};
      double sum = 0;
      for (int k = 0; k < 4; ++k) {
        if (skin->joints(v, k) >= 0) sum += std::max(0.0, skin->weights(v, k));
      }
      for (int k = 0; k < 4; ++k) {
        if (skin->joints(v, k) < 0) continue;
        j[k] = static_cast<uint16_t>(skin->joints(v, k));
        w[k] = static_cast<float>(std::max(0.0, skin->weights(v, k)) / sum);
      }
      joints->SetAttributeValue(index, j.data());
      weights->SetAttributeValue(index, w.data());
    }
    if (material != nullptr) {
      material->SetPointMapEntry(
          draco::PointIndex(static_cast<uint32_t>(p)),
          draco::AttributeValueIndex(static_cast<uint32_t>(std::max(label, 0))));
    }
  }
  const int num_materials = labels ? static_cast<int>(mesh.label_names.size()) : 1;
  for (int m = 0; m < num_materials; ++m) {
    draco::Material* mat = dm.GetMaterialLibrary().MutableMaterial(m);
    mat->SetName(labels ? mesh.label_names[m] : (mesh.name.empty() ? "mesh" : mesh.name));
    const std::array<float, 3>& c = labels ? kPalette[m % kPalette.size()] : kPalette[8];
    mat->SetColorFactor(draco::Vector4f(c[0], c[1], c[2], 1.0f));
    mat->SetMetallicFactor(0.0f);
    mat->SetRoughnessFactor(0.9f);
    mat->SetDoubleSided(true);  // a garment is one sheet of cloth, seen from both sides
  }
  if (options.draco) {
    draco::DracoCompressionOptions compression;
    compression.quantization_position.SetQuantizationBits(options.position_quantization_bits);
    compression.quantization_bits_normal = 10;
    compression.quantization_bits_tex_coord = 12;
    // _VERTEX_ID quantized to two bits more than the vertex count needs: a reader that rounds
    // gets every id exactly (the step is a quarter of 1), at a fraction of a float's size.
    compression.quantization_bits_generic =
        std::min(30, static_cast<int>(std::bit_width(static_cast<uint32_t>(nv))) + 2);
    dm.SetCompressionEnabled(true);
    dm.SetCompressionOptions(compression);
  }
  return owned;
}

// `beside` as a node of its own in `scene`: one primitive, a grey material of its own.
void AddMeshBeside(const TriMesh& beside, const GlbOptions& options, draco::Scene& scene) {
  TriMesh plain = beside;  // one material: its labels are not the garment's panels
  plain.face_labels.clear();
  plain.label_names.clear();
  std::unique_ptr<draco::Mesh> dm = BuildDracoMesh(plain, options, nullptr);
  dm->GetMaterialLibrary().Clear();
  draco::MaterialLibrary& library = scene.GetMaterialLibrary();
  const int material = static_cast<int>(library.NumMaterials());
  draco::Material* m = library.MutableMaterial(material);
  m->SetName(beside.name.empty() ? "body" : beside.name);
  m->SetColorFactor(draco::Vector4f(0.80f, 0.74f, 0.68f, 1.0f));
  m->SetMetallicFactor(0.0f);
  m->SetRoughnessFactor(0.8f);
  const draco::MeshIndex mesh_index = scene.AddMesh(std::move(dm));
  const draco::MeshGroupIndex group = scene.AddMeshGroup();
  scene.GetMeshGroup(group)->SetName(beside.name);
  scene.GetMeshGroup(group)->AddMeshInstance(draco::MeshGroup::MeshInstance(mesh_index, material));
  const draco::SceneNodeIndex node = scene.AddNode();
  scene.GetNode(node)->SetName(beside.name);
  scene.GetNode(node)->SetMeshGroupIndex(group);
  scene.AddRootNodeIndex(node);
}

}  // namespace

absl::StatusOr<std::string> EncodeGlb(const TriMesh& mesh, const GlbOptions& options,
                                      const GlbSkin* skin, const TriMesh* beside) {
  if (absl::Status s = CheckWritable(mesh); !s.ok()) return s;
  if (skin != nullptr) {
    if (absl::Status s = CheckSkin(mesh, *skin); !s.ok()) return s;
  }
  if (beside != nullptr) {
    if (absl::Status s = CheckWritable(*beside); !s.ok()) return s;
  }
  if (options.position_quantization_bits < 1 || options.position_quantization_bits > 30) {
    return absl::InvalidArgumentError("glb: position quantization must be 1..30 bits");
  }
  std::unique_ptr<draco::Mesh> dm = BuildDracoMesh(mesh, options, skin);
  draco::GltfEncoder encoder;
  draco::EncoderBuffer buffer;
  draco::Status status;
  if (skin == nullptr && beside == nullptr) {
    status = encoder.EncodeToBuffer(*dm, &buffer);
  } else {
    auto scene = draco::SceneUtils::MeshToScene(std::move(dm));
    if (!scene.ok()) {
      return absl::InternalError(absl::StrCat(mesh.name, ": ", scene.status().error_msg_string()));
    }
    // The skin first: it binds the nodes that carry the result's mesh, not the one beside it.
    if (skin != nullptr) AddSkin(*skin, *scene.value());
    if (beside != nullptr) AddMeshBeside(*beside, options, *scene.value());
    status = encoder.EncodeToBuffer(*scene.value(), &buffer);
  }
  if (!status.ok()) {
    return absl::InternalError(
        absl::StrCat(mesh.name, ": Draco's glTF encoder failed: ", status.error_msg_string()));
  }
  return std::string(buffer.data(), buffer.size());
}

absl::StatusOr<std::string> WithGlbExtras(std::string_view glb, std::string_view extras_json) {
  if (!LooksLikeGlb(glb) || ReadU32(glb, 4) != 2 || ReadU32(glb, 8) != glb.size() ||
      glb.size() < 20 || ReadU32(glb, 16) != kJsonChunk) {
    return absl::InvalidArgumentError("not a glTF 2.0 binary file with a JSON chunk first");
  }
  const size_t json_size = ReadU32(glb, 12);
  if (20 + json_size > glb.size()) return absl::InvalidArgumentError("glb: JSON chunk overruns");
  nlohmann::json asset = nlohmann::json::parse(glb.substr(20, json_size), nullptr, false);
  nlohmann::json extras = nlohmann::json::parse(extras_json, nullptr, false);
  if (asset.is_discarded() || !asset.is_object()) {
    return absl::InvalidArgumentError("glb: its JSON chunk is not a JSON object");
  }
  if (extras.is_discarded() || !extras.is_object()) {
    return absl::InvalidArgumentError("glb extras must be a JSON object");
  }
  asset["extras"] = std::move(extras);
  std::string json = asset.dump();
  json.append((4 - json.size() % 4) % 4, ' ');  // chunks are 4-byte aligned, JSON padded by spaces
  const std::string_view rest = glb.substr(20 + json_size);  // the BIN chunk (if any), as it was
  if (!rest.empty() && (rest.size() < 8 || ReadU32(rest, 4) != kBinChunk)) {
    return absl::InvalidArgumentError("glb: the chunk after JSON is not BIN");
  }
  std::string out;
  out.reserve(20 + json.size() + rest.size());
  AppendU32(out, kGlbMagic);
  AppendU32(out, 2);
  AppendU32(out, static_cast<uint32_t>(20 + json.size() + rest.size()));
  AppendU32(out, static_cast<uint32_t>(json.size()));
  AppendU32(out, kJsonChunk);
  out += json;
  out.append(rest.data(), rest.size());
  return out;
}

absl::StatusOr<TriMesh> DecodeGlb(std::string_view bytes, const std::string& name) {
  draco::DecoderBuffer buffer;
  buffer.Init(bytes.data(), bytes.size());
  draco::GltfDecoder decoder;
  auto decoded = decoder.DecodeFromBuffer(&buffer);
  if (!decoded.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat(name, ": not a readable glTF: ", decoded.status().error_msg_string()));
  }
  const draco::Mesh& dm = *decoded.value();
  const draco::PointAttribute* position = dm.GetNamedAttribute(draco::GeometryAttribute::POSITION);
  if (position == nullptr || dm.num_faces() == 0) {
    return absl::InvalidArgumentError(absl::StrCat(name, ": the glTF holds no triangles"));
  }
  const draco::PointAttribute* uv = dm.GetNamedAttribute(draco::GeometryAttribute::TEX_COORD);
  const draco::PointAttribute* material = dm.GetNamedAttribute(draco::GeometryAttribute::MATERIAL);
  TriMesh mesh;
  mesh.name = name;
  // glTF splits vertices at UV seams and material borders; points at the same position are one
  // vertex again, so the surface is connected as it was authored. (Draco's glTF decoder drops
  // application-specific attributes, so tryon's own _VERTEX_ID is not read back here.)
  std::vector<int> vertex_of(dm.num_points());
  std::vector<std::array<float, 3>> vertices;
  {
    std::map<std::array<float, 3>, int> vertex_at;
    for (uint32_t p = 0; p < dm.num_points(); ++p) {
      std::array<float, 3> xyz{};
      position->GetMappedValue(draco::PointIndex(p), xyz.data());
      auto [it, added] = vertex_at.emplace(xyz, static_cast<int>(vertices.size()));
      if (added) vertices.push_back(xyz);
      vertex_of[p] = it->second;
    }
  }
  mesh.positions.resize(static_cast<Eigen::Index>(vertices.size()), 3);
  for (size_t v = 0; v < vertices.size(); ++v) {
    for (int k = 0; k < 3; ++k) mesh.positions(v, k) = vertices[v][k] / kMetresPerMm;
  }
  const int nf = static_cast<int>(dm.num_faces());
  mesh.faces.resize(nf, 3);
  if (uv != nullptr) {
    mesh.uv_faces.resize(nf, 3);
    mesh.uvs.resize(static_cast<Eigen::Index>(dm.num_points()), 2);
    for (uint32_t p = 0; p < dm.num_points(); ++p) {
      std::array<float, 2> st{};
      uv->GetMappedValue(draco::PointIndex(p), st.data());
      mesh.uvs(p, 0) = st[0];
      mesh.uvs(p, 1) = st[1];  // Draco's glTF decoder flips v back to OBJ's convention
    }
  }
  if (material != nullptr) {
    const draco::MaterialLibrary& library = dm.GetMaterialLibrary();
    for (size_t m = 0; m < library.NumMaterials(); ++m) {
      const std::string& label = library.GetMaterial(static_cast<int>(m))->GetName();
      mesh.label_names.push_back(label.empty() ? absl::StrCat("material_", m) : label);
    }
    mesh.face_labels.resize(nf, 0);
  }
  for (int f = 0; f < nf; ++f) {
    const draco::Mesh::Face& face = dm.face(draco::FaceIndex(static_cast<uint32_t>(f)));
    for (int k = 0; k < 3; ++k) {
      mesh.faces(f, k) = vertex_of[face[k].value()];
      if (uv != nullptr) mesh.uv_faces(f, k) = static_cast<int32_t>(face[k].value());
    }
    if (material != nullptr) {
      uint32_t m = 0;
      material->GetMappedValue(face[0], &m);
      if (m >= mesh.label_names.size())
        mesh.label_names.resize(m + 1, absl::StrCat("material_", m));
      mesh.face_labels[f] = static_cast<int32_t>(m);
    }
  }
  return mesh;
}

}  // namespace tryon::mesh
