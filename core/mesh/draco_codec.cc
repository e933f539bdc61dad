#include "core/mesh/draco_codec.h"

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "core/mesh/validate.h"
#include "core/status_macros.h"
#include "draco/compression/config/compression_shared.h"
#include "draco/compression/decode.h"
#include "draco/compression/expert_encode.h"
#include "draco/core/decoder_buffer.h"
#include "draco/core/encoder_buffer.h"
#include "draco/mesh/mesh.h"
#include "draco/metadata/geometry_metadata.h"

namespace tryon::mesh {
namespace {

// The layout tryon writes (see the header). Geometry metadata:
constexpr char kFormatVersion[] = "tryon.version";     // int, kVersion
constexpr char kNumVertices[] = "tryon.num_vertices";  // int
constexpr char kNumFaces[] = "tryon.num_faces";        // int
constexpr char kNumUvs[] = "tryon.num_uvs";            // int, when the mesh has UVs
constexpr char kUnusedUvs[] = "tryon.unused_uvs";      // double array u0 v0 u1 v1 ... (if any)
constexpr char kLabelNames[] = "tryon.label_names";    // binary: each name + '\0'
// Draco cannot store an empty entry value: the keys of TriMesh::metadata whose value is empty.
constexpr char kEmptyKeys[] = "tryon.empty_metadata_keys";  // binary: each key + '\0'
const absl::string_view kMetaPrefix = "meta.";              // + a key of TriMesh::metadata
// Attribute metadata: kRole says what a tryon attribute holds.
constexpr char kRole[] = "tryon.role";
constexpr char kRoleVertexId[] = "vertex_id";    // GENERIC int32: the tryon vertex of the point
constexpr char kRoleUvId[] = "uv_id";            // GENERIC int32: row of uvs, -1 if none
constexpr char kRoleFaceLabel[] = "face_label";  // GENERIC int32: label of the point's faces
constexpr char kRoleAttribute[] = "attribute";   // GENERIC float32: columns of a vertex attribute
constexpr char kName[] = "name";                 // attribute name (Draco's own convention)
constexpr char kColumn[] = "tryon.column";       // first column held by this Draco attribute
constexpr char kColumns[] = "tryon.columns";     // columns of the whole vertex attribute
constexpr int kVersion = 1;
// Wide vertex attributes (dense skin weights) are split into Draco attributes of this many
// components at most (Draco stores the component count in one byte).
constexpr int kMaxComponents = 64;

template <typename... Args>
absl::Status Invalid(const std::string& name, const Args&... args) {
  return absl::InvalidArgumentError(absl::StrCat("mesh '", name, "': ", args...));
}

// ---------------------------------------------------------------------------------------------
// Encoding.

// Adds an attribute with one value per `num_values` and an explicit point -> value map.
template <typename T>
draco::PointAttribute* AddAttribute(draco::Mesh& dm, draco::GeometryAttribute::Type type,
                                    draco::DataType data_type, int components, int64_t num_values,
                                    int* att_id) {
  draco::GeometryAttribute ga;
  ga.Init(type, nullptr, static_cast<int8_t>(components), data_type, false,
          static_cast<int64_t>(sizeof(T)) * components, 0);
  *att_id = dm.AddAttribute(ga, /*identity_mapping=*/false,
                            static_cast<draco::AttributeValueIndex::ValueType>(num_values));
  return dm.attribute(*att_id);
}

void MapPoints(draco::PointAttribute* att, const std::vector<int32_t>& point_to_value) {
  for (size_t p = 0; p < point_to_value.size(); ++p) {
    att->SetPointMapEntry(draco::PointIndex(static_cast<uint32_t>(p)),
                          draco::AttributeValueIndex(static_cast<uint32_t>(point_to_value[p])));
  }
}

void SetRole(draco::Mesh& dm, int att_id, const char* role) {
  auto md = std::make_unique<draco::AttributeMetadata>();
  md->AddEntryString(kRole, role);
  dm.AddAttributeMetadata(att_id, std::move(md));
}

absl::Status CheckEncodable(const TriMesh& mesh, const DracoEncodeOptions& options) {
  auto bits_ok = [](int bits) { return bits >= 0 && bits <= 30; };
  if (!bits_ok(options.position_quantization_bits) || !bits_ok(options.uv_quantization_bits) ||
      !bits_ok(options.normal_quantization_bits)) {
    return Invalid(mesh.name, "Draco quantization bits must be 0 (lossless) or in [1, 30], got ",
                   options.position_quantization_bits, "/", options.uv_quantization_bits, "/",
                   options.normal_quantization_bits, " (position/uv/normal)");
  }
  if (options.speed < 0 || options.speed > 10) {
    return Invalid(mesh.name, "Draco speed must be in [0, 10], got ", options.speed);
  }
  RETURN_IF_ERROR(ValidateStructure(mesh));
  if (mesh.num_faces() == 0) return Invalid(mesh.name, "has no faces; Draco meshes need one");
  for (size_t i = 0; i < mesh.label_names.size(); ++i) {
    if (mesh.label_names[i].find('\0') != std::string::npos) {
      return Invalid(mesh.name, "label ", i, " has a NUL character in its name");
    }
  }
  for (const auto& [name, values] : mesh.vertex_attributes) {
    if (name.empty()) return Invalid(mesh.name, "a vertex attribute has an empty name");
  }
  for (const auto& [key, value] : mesh.metadata) {
    if (key.find('\0') != std::string::npos) {
      return Invalid(mesh.name, "metadata key '", key, "' has a NUL character");
    }
    if (key.size() + kMetaPrefix.size() > 255) {
      return Invalid(mesh.name, "metadata key '", key.substr(0, 32), "...' is longer than ",
                     255 - kMetaPrefix.size(), " bytes (Draco's limit)");
    }
  }
  if (!options.sequential) {
    // Edgebreaker silently drops degenerate faces and vertices no face uses: refuse them.
    std::vector<char> used(mesh.num_vertices(), 0);
    for (int f = 0; f < mesh.num_faces(); ++f) {
      const auto t = mesh.faces.row(f);
      if (t(0) == t(1) || t(0) == t(2) || t(1) == t(2)) {
        return Invalid(mesh.name, "face ", f, " repeats a vertex, which Edgebreaker drops; ",
                       "encode it sequentially");
      }
      used[t(0)] = used[t(1)] = used[t(2)] = 1;
    }
    for (int v = 0; v < mesh.num_vertices(); ++v) {
      if (!used[v]) {
        return Invalid(mesh.name, "vertex ", v, " is used by no face, which Edgebreaker drops; ",
                       "encode it sequentially");
      }
    }
  }
  return absl::OkStatus();
}

// A tryon mesh laid out as a Draco mesh, ready for Draco's coder.
struct DracoLayout {
  std::unique_ptr<draco::Mesh> dm = std::make_unique<draco::Mesh>();
  int position_id = -1;
  int uv_id = -1;
  int normal_id = -1;
};

void WritePositions(const Positions& positions, DracoLayout& layout) {
  draco::PointAttribute* att = layout.dm->attribute(layout.position_id);
  for (int v = 0; v < static_cast<int>(positions.rows()); ++v) {
    const float xyz[3] = {static_cast<float>(positions(v, 0)), static_cast<float>(positions(v, 1)),
                          static_cast<float>(positions(v, 2))};
    att->SetAttributeValue(draco::AttributeValueIndex(v), xyz);
  }
}

absl::Status BuildLayout(const TriMesh& mesh, const DracoEncodeOptions& options,
                         DracoLayout* layout) {
  RETURN_IF_ERROR(CheckEncodable(mesh, options));
  const int nv = mesh.num_vertices();
  const int nf = mesh.num_faces();
  const bool has_uvs = mesh.has_uvs();
  const bool has_labels = mesh.has_face_labels();
  const int num_uvs = static_cast<int>(mesh.uvs.rows());

  // Points: point v is vertex v, with the uv and label of the first face corner that meets it (none
  // for a vertex no face uses), so that a decoder ignoring our vertex_id attribute (three.js, any
  // viewer) reads the vertices in order from a sequential file; the other (vertex, uv, label)
  // combinations that seams and label borders need follow, in the order the faces meet them.
  // Points of one vertex form a linked list headed by the vertex's own point.
  std::vector<int32_t> point_vertex(nv), point_uv(nv, -1), point_label(nv, 0), next_point(nv, -1);
  for (int32_t v = 0; v < nv; ++v) point_vertex[v] = v;
  std::vector<char> vertex_met(nv, 0);
  const size_t expected_points = static_cast<size_t>(nv) + nv / 8;
  point_vertex.reserve(expected_points);
  point_uv.reserve(expected_points);
  point_label.reserve(expected_points);
  next_point.reserve(expected_points);
  std::vector<draco::PointIndex::ValueType> corner_point(static_cast<size_t>(nf) * 3);
  for (int f = 0; f < nf; ++f) {
    const int32_t label = has_labels ? mesh.face_labels[f] : 0;
    for (int k = 0; k < 3; ++k) {
      const int32_t v = mesh.faces(f, k);
      const int32_t uv = has_uvs ? mesh.uv_faces(f, k) : -1;
      int32_t p = v;
      if (!vertex_met[v]) {
        vertex_met[v] = 1;
        point_uv[v] = uv;
        point_label[v] = label;
      } else {
        while (p >= 0 && (point_uv[p] != uv || point_label[p] != label)) p = next_point[p];
        if (p < 0) {
          p = static_cast<int32_t>(point_vertex.size());
          point_vertex.push_back(v);
          point_uv.push_back(uv);
          point_label.push_back(label);
          const int32_t after_head = next_point[v];
          next_point.push_back(after_head);
          next_point[v] = p;
        }
      }
      corner_point[3 * f + k] = static_cast<draco::PointIndex::ValueType>(p);
    }
  }
  const size_t num_points = point_vertex.size();

  draco::Mesh& dm = *layout->dm;
  dm.set_num_points(static_cast<draco::PointIndex::ValueType>(num_points));
  dm.SetNumFaces(nf);
  for (int f = 0; f < nf; ++f) {
    draco::Mesh::Face face;
    for (int k = 0; k < 3; ++k) face[k] = draco::PointIndex(corner_point[3 * f + k]);
    dm.SetFace(draco::FaceIndex(f), face);
  }

  // Geometry metadata first: AddMetadata replaces what AddAttributeMetadata would create.
  auto md = std::make_unique<draco::GeometryMetadata>();
  md->AddEntryInt(kFormatVersion, kVersion);
  md->AddEntryInt(kNumVertices, nv);
  md->AddEntryInt(kNumFaces, nf);
  if (has_uvs) md->AddEntryInt(kNumUvs, num_uvs);
  if (has_labels) {
    std::vector<uint8_t> names;
    for (const std::string& n : mesh.label_names) {
      names.insert(names.end(), n.begin(), n.end());
      names.push_back(0);
    }
    md->AddEntryBinary(kLabelNames, names);
  }
  std::vector<uint8_t> empty_keys;
  for (const auto& [key, value] : mesh.metadata) {
    if (value.empty()) {
      empty_keys.insert(empty_keys.end(), key.begin(), key.end());
      empty_keys.push_back(0);
    } else {
      md->AddEntryString(absl::StrCat(kMetaPrefix, key), value);
    }
  }
  if (!empty_keys.empty()) md->AddEntryBinary(kEmptyKeys, empty_keys);
  std::vector<char> uv_used;
  if (has_uvs) {
    uv_used.assign(num_uvs, 0);
    for (int f = 0; f < nf; ++f) {
      for (int k = 0; k < 3; ++k) uv_used[mesh.uv_faces(f, k)] = 1;
    }
    std::vector<double> unused;
    for (int t = 0; t < num_uvs; ++t) {
      if (!uv_used[t]) {
        unused.push_back(static_cast<float>(mesh.uvs(t, 0)));  // float32 like all uvs
        unused.push_back(static_cast<float>(mesh.uvs(t, 1)));
      }
    }
    if (!unused.empty()) md->AddEntryDoubleArray(kUnusedUvs, unused);
  }
  dm.AddMetadata(std::move(md));

  // POSITION: one value per vertex.
  int position_id;
  draco::PointAttribute* att = AddAttribute<float>(dm, draco::GeometryAttribute::POSITION,
                                                   draco::DT_FLOAT32, 3, nv, &position_id);
  layout->position_id = position_id;
  WritePositions(mesh.positions, *layout);
  MapPoints(att, point_vertex);

  // The tryon vertex of every point.
  int vertex_id_id;
  att = AddAttribute<int32_t>(dm, draco::GeometryAttribute::GENERIC, draco::DT_INT32, 1, nv,
                              &vertex_id_id);
  for (int32_t v = 0; v < nv; ++v) att->SetAttributeValue(draco::AttributeValueIndex(v), &v);
  MapPoints(att, point_vertex);
  SetRole(dm, vertex_id_id, kRoleVertexId);

  int uv_id = -1;
  if (has_uvs) {
    // TEX_COORD: one value per row of uvs; points of unused vertices borrow row 0.
    std::vector<int32_t> point_value(point_uv);
    for (int32_t& t : point_value) t = std::max(t, 0);
    att = AddAttribute<float>(dm, draco::GeometryAttribute::TEX_COORD, draco::DT_FLOAT32, 2,
                              num_uvs, &uv_id);
    for (int t = 0; t < num_uvs; ++t) {
      const float uv[2] = {static_cast<float>(mesh.uvs(t, 0)), static_cast<float>(mesh.uvs(t, 1))};
      att->SetAttributeValue(draco::AttributeValueIndex(t), uv);
    }
    MapPoints(att, point_value);
    // The row of uvs of every point; value num_uvs holds -1 for the points of unused vertices.
    int uv_row_id;
    att = AddAttribute<int32_t>(dm, draco::GeometryAttribute::GENERIC, draco::DT_INT32, 1,
                                num_uvs + 1, &uv_row_id);
    for (int32_t t = 0; t <= num_uvs; ++t) {
      const int32_t value = t < num_uvs ? t : -1;
      att->SetAttributeValue(draco::AttributeValueIndex(t), &value);
    }
    for (size_t p = 0; p < num_points; ++p) {
      point_value[p] = point_uv[p] >= 0 ? point_uv[p] : num_uvs;
    }
    MapPoints(att, point_value);
    SetRole(dm, uv_row_id, kRoleUvId);
  }

  int normal_id = -1;
  if (mesh.has_normals()) {
    att = AddAttribute<float>(dm, draco::GeometryAttribute::NORMAL, draco::DT_FLOAT32, 3, nv,
                              &normal_id);
    for (int v = 0; v < nv; ++v) {
      const float n[3] = {static_cast<float>(mesh.normals(v, 0)),
                          static_cast<float>(mesh.normals(v, 1)),
                          static_cast<float>(mesh.normals(v, 2))};
      att->SetAttributeValue(draco::AttributeValueIndex(v), n);
    }
    MapPoints(att, point_vertex);
  }

  if (has_labels) {
    const int num_labels = static_cast<int>(mesh.label_names.size());
    int label_id;
    att = AddAttribute<int32_t>(dm, draco::GeometryAttribute::GENERIC, draco::DT_INT32, 1,
                                num_labels, &label_id);
    for (int32_t l = 0; l < num_labels; ++l) {
      att->SetAttributeValue(draco::AttributeValueIndex(l), &l);
    }
    MapPoints(att, point_label);
    SetRole(dm, label_id, kRoleFaceLabel);
  }

  for (const auto& [name, values] : mesh.vertex_attributes) {
    const int columns = static_cast<int>(values.cols());
    for (int c0 = 0; c0 < columns; c0 += kMaxComponents) {
      const int n = std::min(kMaxComponents, columns - c0);
      int id;
      att =
          AddAttribute<float>(dm, draco::GeometryAttribute::GENERIC, draco::DT_FLOAT32, n, nv, &id);
      std::vector<float> row(n);
      for (int v = 0; v < nv; ++v) {
        for (int c = 0; c < n; ++c) row[c] = static_cast<float>(values(v, c0 + c));
        att->SetAttributeValue(draco::AttributeValueIndex(v), row.data());
      }
      MapPoints(att, point_vertex);
      auto amd = std::make_unique<draco::AttributeMetadata>();
      amd->AddEntryString(kRole, kRoleAttribute);
      amd->AddEntryString(kName, name);
      amd->AddEntryInt(kColumn, c0);
      amd->AddEntryInt(kColumns, columns);
      dm.AddAttributeMetadata(id, std::move(amd));
    }
  }

  layout->uv_id = uv_id;
  layout->normal_id = normal_id;
  return absl::OkStatus();
}

// Runs Draco's coder on a layout.
absl::StatusOr<std::string> Code(const DracoLayout& layout, const DracoEncodeOptions& options,
                                 const std::string& name) {
  const int position_id = layout.position_id, uv_id = layout.uv_id, normal_id = layout.normal_id;
  draco::ExpertEncoder encoder(*layout.dm);
  encoder.SetSpeedOptions(options.speed, options.speed);
  encoder.SetEncodingMethod(options.sequential ? draco::MESH_SEQUENTIAL_ENCODING
                                               : draco::MESH_EDGEBREAKER_ENCODING);
  if (options.position_quantization_bits > 0) {
    encoder.SetAttributeQuantization(position_id, options.position_quantization_bits);
  }
  if (uv_id >= 0 && options.uv_quantization_bits > 0) {
    encoder.SetAttributeQuantization(uv_id, options.uv_quantization_bits);
  }
  if (normal_id >= 0 && options.normal_quantization_bits > 0) {
    encoder.SetAttributeQuantization(normal_id, options.normal_quantization_bits);
  }
  if (!options.compress_attributes) {
    encoder.options().SetGlobalBool("use_built_in_attribute_compression", false);
  }
  draco::EncoderBuffer buffer;
  const draco::Status status = encoder.EncodeToBuffer(&buffer);
  if (!status.ok()) {
    return Invalid(name, "Draco encoding failed: ", status.error_msg_string());
  }
  return std::string(buffer.data(), buffer.size());
}

}  // namespace

absl::StatusOr<std::string> EncodeDraco(const TriMesh& mesh, const DracoEncodeOptions& options) {
  DracoLayout layout;
  RETURN_IF_ERROR(BuildLayout(mesh, options, &layout));
  return Code(layout, options, mesh.name);
}

struct DracoResultEncoder::Impl {
  TriMesh topology;
  DracoEncodeOptions options;
  DracoLayout layout;
  bool used = false;
};

absl::StatusOr<std::unique_ptr<DracoResultEncoder>> DracoResultEncoder::Create(
    const TriMesh& topology, const DracoEncodeOptions& options) {
  auto impl = std::make_unique<Impl>();
  impl->topology = topology;
  impl->options = options;
  RETURN_IF_ERROR(BuildLayout(topology, options, &impl->layout));
  return std::unique_ptr<DracoResultEncoder>(new DracoResultEncoder(std::move(impl)));
}

DracoResultEncoder::DracoResultEncoder(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
DracoResultEncoder::~DracoResultEncoder() = default;

bool DracoResultEncoder::Matches(const TriMesh& mesh) const {
  const TriMesh& t = impl_->topology;
  return !impl_->used && mesh.num_vertices() == t.num_vertices() && mesh.faces == t.faces &&
         mesh.uvs.rows() == t.uvs.rows() && mesh.uvs == t.uvs && mesh.uv_faces == t.uv_faces &&
         mesh.face_labels == t.face_labels && mesh.label_names == t.label_names &&
         mesh.normals.rows() == t.normals.rows() && mesh.normals == t.normals &&
         mesh.vertex_attributes == t.vertex_attributes && mesh.metadata == t.metadata;
}

absl::StatusOr<std::string> DracoResultEncoder::Encode(const TriMesh& mesh) {
  if (!Matches(mesh)) {
    return Invalid(mesh.name, impl_->used ? "a DracoResultEncoder encodes once"
                                          : "differs from the DracoResultEncoder's topology");
  }
  impl_->used = true;
  WritePositions(mesh.positions, impl_->layout);
  return Code(impl_->layout, impl_->options, mesh.name);
}

// -----------------------------------------------------------------------------------------------
// Decoding.

namespace {

// Reads point `p` of `att` as `n` values of T; false where the attribute does not cover `p`.
template <typename T>
bool ReadPoint(const draco::PointAttribute& att, uint32_t p, int n, T* out) {
  if (!att.is_mapping_identity() && p >= att.indices_map_size()) return false;
  const draco::AttributeValueIndex avi = att.mapped_index(draco::PointIndex(p));
  if (avi.value() >= att.size()) return false;
  // Fast paths for the two layouts tryon writes (float32 values, int32 ids): a plain load.
  // ConvertValue's generic per-component dispatch was 15% of decoding a 100k-triangle mesh.
  if (n <= att.num_components()) {
    const uint8_t* address = att.GetAddress(avi);
    if constexpr (std::is_floating_point_v<T>) {
      if (att.data_type() == draco::DT_FLOAT32) {
        for (int c = 0; c < n; ++c) {
          float value;
          std::memcpy(&value, address + sizeof(float) * c, sizeof(float));
          out[c] = static_cast<T>(value);
        }
        return true;
      }
    } else if constexpr (std::is_same_v<T, int32_t>) {
      if (att.data_type() == draco::DT_INT32 && !att.normalized()) {
        std::memcpy(out, address, sizeof(int32_t) * n);
        return true;
      }
    }
  }
  if (att.data_type() == draco::DT_BOOL) {
    // ConvertValue reads DT_BOOL bytes as C++ bools: undefined for a byte other than 0 or 1, which
    // a file may hold (UBSan; found by tests/fuzz/fuzz_request). Read the bytes: non-zero is 1.
    const uint8_t* address = att.GetAddress(avi);
    const int common = std::min<int>(n, att.num_components());
    for (int c = 0; c < common; ++c) {
      if (!att.IsAddressValid(address + c)) return false;
      out[c] = static_cast<T>(address[c] != 0);
    }
    for (int c = common; c < n; ++c) out[c] = static_cast<T>(0);
    return true;
  }
  return att.ConvertValue<T>(avi, static_cast<int8_t>(n), out);
}

// The one-component int32 value of every point of `att`; kNoValue where the attribute has none
// (or more than one component). Read once per point, then looked up per face corner: a mesh has
// ~6 corners per point, and the lookups were a fifth of decoding a 100k-triangle mesh.
constexpr int32_t kNoValue = std::numeric_limits<int32_t>::min();
std::vector<int32_t> PointInts(const draco::PointAttribute& att, uint32_t num_points) {
  std::vector<int32_t> values(num_points, kNoValue);
  if (att.num_components() != 1) return values;
  for (uint32_t p = 0; p < num_points; ++p) {
    int32_t v;
    if (ReadPoint(att, p, 1, &v)) values[p] = v;
  }
  return values;
}

// Splits a list of '\0'-terminated strings; false when the last one lacks its terminator.
bool SplitTerminated(const std::vector<uint8_t>& bytes, std::vector<std::string>* out) {
  if (bytes.empty() || bytes.back() != 0) return false;
  for (size_t start = 0; start < bytes.size();) {
    const size_t end = std::find(bytes.begin() + start, bytes.end(), 0) - bytes.begin();
    out->emplace_back(bytes.begin() + start, bytes.begin() + end);
    start = end + 1;
  }
  return true;
}

std::string EntryString(const draco::EntryValue& value) {
  const std::vector<uint8_t>& data = value.data();
  return std::string(data.begin(), data.end());
}

bool GetInt(const draco::Metadata& md, const char* key, int64_t* out) {
  int32_t value;
  if (!md.GetEntryInt(key, &value)) return false;
  *out = value;
  return true;
}

std::string Role(const draco::Mesh& dm, int att_id) {
  const draco::AttributeMetadata* md = dm.GetAttributeMetadataByAttributeId(att_id);
  if (md == nullptr) return "";
  const auto it = md->entries().find(kRole);
  return it == md->entries().end() ? "" : EntryString(it->second);
}

std::string AttributeName(const draco::Mesh& dm, int att_id) {
  const draco::AttributeMetadata* md = dm.GetAttributeMetadataByAttributeId(att_id);
  if (md == nullptr) return "";
  const auto it = md->entries().find(kName);
  return it == md->entries().end() ? "" : EntryString(it->second);
}

void CopyStringMetadata(const draco::Mesh& dm, TriMesh& mesh) {
  const draco::GeometryMetadata* md = dm.GetMetadata();
  if (md == nullptr) return;
  for (const auto& [key, value] : md->entries()) {
    if (absl::StartsWith(key, kMetaPrefix)) {
      mesh.metadata[key.substr(kMetaPrefix.size())] = EntryString(value);
    }
  }
  std::vector<uint8_t> bytes;
  std::vector<std::string> empty_keys;
  if (md->GetEntryBinary(kEmptyKeys, &bytes) && SplitTerminated(bytes, &empty_keys)) {
    for (std::string& key : empty_keys) mesh.metadata[std::move(key)] = "";
  }
}

// Reads every point of `att` as n doubles into rows of `out` (points x n).
absl::Status ReadAllPoints(const draco::PointAttribute& att, const std::string& name,
                           const char* what, int n, Eigen::Ref<Eigen::MatrixXd> out) {
  std::vector<double> value(n);
  for (uint32_t p = 0; p < out.rows(); ++p) {
    if (!ReadPoint(att, p, n, value.data())) {
      return Invalid(name, "Draco ", what, " attribute has no value for point ", p);
    }
    for (int c = 0; c < n; ++c) out(p, c) = value[c];
  }
  return absl::OkStatus();
}

// A file from elsewhere: one tryon vertex per Draco point.
absl::StatusOr<TriMesh> DecodeForeign(const draco::Mesh& dm, TriMesh mesh) {
  const uint32_t np = dm.num_points();
  const uint32_t nf = dm.num_faces();
  mesh.faces.resize(nf, 3);
  for (uint32_t f = 0; f < nf; ++f) {
    for (int k = 0; k < 3; ++k)
      mesh.faces(f, k) = static_cast<int32_t>(dm.face(draco::FaceIndex(f))[k].value());
  }
  Eigen::MatrixXd values;
  const draco::PointAttribute* pos = dm.GetNamedAttribute(draco::GeometryAttribute::POSITION);
  values.resize(np, 3);
  RETURN_IF_ERROR(ReadAllPoints(*pos, mesh.name, "POSITION", 3, values));
  mesh.positions = values;
  if (const auto* tex = dm.GetNamedAttribute(draco::GeometryAttribute::TEX_COORD)) {
    values.resize(np, 2);
    RETURN_IF_ERROR(ReadAllPoints(*tex, mesh.name, "TEX_COORD", 2, values));
    mesh.uvs = values;
    mesh.uv_faces = mesh.faces;
  }
  if (const auto* normal = dm.GetNamedAttribute(draco::GeometryAttribute::NORMAL)) {
    values.resize(np, 3);
    RETURN_IF_ERROR(ReadAllPoints(*normal, mesh.name, "NORMAL", 3, values));
    mesh.normals = values;
  }
  // Everything else becomes a named vertex attribute.
  const draco::PointAttribute* first_tex =
      dm.GetNamedAttribute(draco::GeometryAttribute::TEX_COORD);
  const draco::PointAttribute* first_normal =
      dm.GetNamedAttribute(draco::GeometryAttribute::NORMAL);
  for (int i = 0; i < dm.num_attributes(); ++i) {
    const draco::PointAttribute* att = dm.attribute(i);
    if (att == pos || att == first_tex || att == first_normal) continue;
    std::string name = AttributeName(dm, i);
    if (name.empty()) {
      name = draco::GeometryAttribute::TypeToString(att->attribute_type());
      std::transform(name.begin(), name.end(), name.begin(),
                     [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    }
    if (mesh.vertex_attributes.count(name) > 0) name = absl::StrCat(name, "_", i);
    const int n = att->num_components();
    if (n < 1) continue;
    values.resize(np, n);
    RETURN_IF_ERROR(ReadAllPoints(*att, mesh.name, name.c_str(), n, values));
    mesh.vertex_attributes[name] = values;
  }
  CopyStringMetadata(dm, mesh);
  return mesh;
}

// A file tryon wrote: rebuild vertices, uvs, labels and attributes from the id attributes.
absl::StatusOr<TriMesh> DecodeTryon(const draco::Mesh& dm, int vertex_id_att, TriMesh mesh) {
  const std::string& name = mesh.name;
  const uint32_t np = dm.num_points();
  const uint32_t nf = dm.num_faces();
  const draco::GeometryMetadata* md = dm.GetMetadata();
  if (int64_t version;
      md != nullptr && GetInt(*md, kFormatVersion, &version) && version != kVersion) {
    return Invalid(name, "Draco file has tryon layout version ", version, "; this build reads ",
                   kVersion);
  }
  int64_t nv = -1;
  if (md == nullptr || !GetInt(*md, kNumVertices, &nv) || nv < 0 || nv > np) {
    return Invalid(name, "Draco file has a vertex_id attribute but no valid ", kNumVertices, " (",
                   nv, " for ", np, " points)");
  }
  if (int64_t declared; GetInt(*md, kNumFaces, &declared) && declared != nf) {
    return Invalid(name, "decoded ", nf, " faces but the file declares ", declared);
  }

  // The tryon vertex of every point.
  const draco::PointAttribute& ids = *dm.attribute(vertex_id_att);
  std::vector<int32_t> point_vertex(np);
  for (uint32_t p = 0; p < np; ++p) {
    int32_t v;
    if (ids.num_components() != 1 || !ReadPoint(ids, p, 1, &v)) {
      return Invalid(name, "Draco vertex_id attribute has no value for point ", p);
    }
    if (v < 0 || v >= nv) {
      return Invalid(name, "Draco point ", p, " has vertex id ", v, " out of range [0, ", nv, ")");
    }
    point_vertex[p] = v;
  }
  // The first point of every vertex.
  std::vector<int32_t> vertex_point(nv, -1);
  for (uint32_t p = 0; p < np; ++p) {
    if (vertex_point[point_vertex[p]] < 0) vertex_point[point_vertex[p]] = static_cast<int32_t>(p);
  }
  for (int64_t v = 0; v < nv; ++v) {
    if (vertex_point[v] < 0) {
      return Invalid(name, "vertex ", v, " of ", nv, " has no Draco point (vertex ids missing)");
    }
  }
  mesh.faces.resize(nf, 3);
  for (uint32_t f = 0; f < nf; ++f) {
    const draco::Mesh::Face& face = dm.face(draco::FaceIndex(f));
    for (int k = 0; k < 3; ++k) mesh.faces(f, k) = point_vertex[face[k].value()];
  }

  // Per-vertex data, read at each vertex's first point.
  // `out`: rows of nv, written in place (positions and normals straight into the mesh).
  auto read_vertices = [&](const draco::PointAttribute& att, const char* what, int n,
                           auto&& out) -> absl::Status {
    std::vector<double> value(n);
    for (int64_t v = 0; v < nv; ++v) {
      if (!ReadPoint(att, static_cast<uint32_t>(vertex_point[v]), n, value.data())) {
        return Invalid(name, "Draco ", what, " attribute has no value for vertex ", v);
      }
      for (int c = 0; c < n; ++c) out(v, c) = value[c];
    }
    return absl::OkStatus();
  };
  const draco::PointAttribute* pos = dm.GetNamedAttribute(draco::GeometryAttribute::POSITION);
  mesh.positions.resize(nv, 3);
  RETURN_IF_ERROR(read_vertices(*pos, "POSITION", 3, mesh.positions));
  if (const auto* normal = dm.GetNamedAttribute(draco::GeometryAttribute::NORMAL)) {
    mesh.normals.resize(nv, 3);
    RETURN_IF_ERROR(read_vertices(*normal, "NORMAL", 3, mesh.normals));
  }

  // Find the other tryon attributes.
  int uv_row_att = -1, label_att = -1;
  std::vector<int> vertex_atts;
  for (int i = 0; i < dm.num_attributes(); ++i) {
    const std::string role = Role(dm, i);
    if (role == kRoleUvId) uv_row_att = i;
    if (role == kRoleFaceLabel) label_att = i;
    if (role == kRoleAttribute) vertex_atts.push_back(i);
  }

  if (const auto* tex = dm.GetNamedAttribute(draco::GeometryAttribute::TEX_COORD)) {
    int64_t num_uvs = -1;
    std::vector<double> unused;
    md->GetEntryDoubleArray(kUnusedUvs, &unused);
    if (uv_row_att < 0 || !GetInt(*md, kNumUvs, &num_uvs) || num_uvs < 0 ||
        num_uvs > static_cast<int64_t>(np) + static_cast<int64_t>(unused.size() / 2) ||
        unused.size() % 2 != 0) {
      return Invalid(name, "Draco file has TEX_COORD but no valid uv ids or ", kNumUvs);
    }
    const std::vector<int32_t> point_uv = PointInts(*dm.attribute(uv_row_att), np);
    mesh.uvs.resize(num_uvs, 2);
    mesh.uv_faces.resize(nf, 3);
    std::vector<char> filled(num_uvs, 0);
    for (uint32_t f = 0; f < nf; ++f) {
      const draco::Mesh::Face& face = dm.face(draco::FaceIndex(f));
      for (int k = 0; k < 3; ++k) {
        const uint32_t p = face[k].value();
        const int32_t t = point_uv[p];
        if (t < 0 || t >= num_uvs) {  // kNoValue included
          return Invalid(name, "face ", f, " has no valid uv id in the Draco file (", num_uvs,
                         " uvs)");
        }
        mesh.uv_faces(f, k) = t;
        if (!filled[t]) {
          double uv[2];
          if (!ReadPoint(*tex, p, 2, uv)) {
            return Invalid(name, "Draco TEX_COORD attribute has no value for point ", p);
          }
          mesh.uvs(t, 0) = uv[0];
          mesh.uvs(t, 1) = uv[1];
          filled[t] = 1;
        }
      }
    }
    size_t next_unused = 0;
    for (int64_t t = 0; t < num_uvs; ++t) {
      if (filled[t]) continue;
      if (next_unused >= unused.size()) {
        return Invalid(name, "uv ", t, " is used by no face and missing from the Draco file");
      }
      mesh.uvs(t, 0) = unused[next_unused];
      mesh.uvs(t, 1) = unused[next_unused + 1];
      next_unused += 2;
    }
    if (next_unused != unused.size()) {
      return Invalid(name, "Draco file lists ", unused.size() / 2, " unused uvs, found ",
                     next_unused / 2);
    }
  }

  if (label_att >= 0) {
    std::vector<uint8_t> names;
    if (!md->GetEntryBinary(kLabelNames, &names) || !SplitTerminated(names, &mesh.label_names)) {
      return Invalid(name, "Draco file has face labels but no valid ", kLabelNames);
    }
    const int64_t num_labels = static_cast<int64_t>(mesh.label_names.size());
    const std::vector<int32_t> point_label = PointInts(*dm.attribute(label_att), np);
    mesh.face_labels.resize(nf);
    for (uint32_t f = 0; f < nf; ++f) {
      const draco::Mesh::Face& face = dm.face(draco::FaceIndex(f));
      int32_t label[3];
      for (int k = 0; k < 3; ++k) {
        label[k] = point_label[face[k].value()];
        if (label[k] < 0 || label[k] >= num_labels) {  // kNoValue included
          return Invalid(name, "face ", f, " has no valid label in the Draco file (", num_labels,
                         " labels)");
        }
      }
      if (label[1] != label[0] || label[2] != label[0]) {
        return Invalid(name, "face ", f, " has corners with different labels in the Draco file");
      }
      mesh.face_labels[f] = label[0];
    }
  }

  std::map<std::string, std::vector<char>> covered;  // per vertex attribute: columns read
  for (int i : vertex_atts) {
    const draco::PointAttribute& att = *dm.attribute(i);
    const draco::AttributeMetadata& amd = *dm.GetAttributeMetadataByAttributeId(i);
    const std::string att_name = AttributeName(dm, i);
    int64_t column = -1, columns = -1;
    const int n = att.num_components();
    if (!GetInt(amd, kColumn, &column) || !GetInt(amd, kColumns, &columns) || n < 1 || column < 0 ||
        columns > static_cast<int64_t>(kMaxComponents) * dm.num_attributes() ||
        column + n > columns) {
      return Invalid(name, "Draco attribute ", i, " ('", att_name,
                     "') has invalid column metadata");
    }
    std::vector<char>& done = covered[att_name];
    Eigen::MatrixXd& out = mesh.vertex_attributes[att_name];
    if (done.empty()) {
      done.assign(columns, 0);
      out.setZero(nv, columns);
    } else if (static_cast<int64_t>(done.size()) != columns) {
      return Invalid(name, "Draco attributes of '", att_name, "' disagree on the column count");
    }
    for (int64_t c = column; c < column + n; ++c) {
      if (done[c])
        return Invalid(name, "Draco file holds column ", c, " of '", att_name, "' twice");
      done[c] = 1;
    }
    RETURN_IF_ERROR(read_vertices(att, att_name.c_str(), n, out.middleCols(column, n)));
  }
  for (const auto& [att_name, done] : covered) {
    const auto missing = std::find(done.begin(), done.end(), 0);
    if (missing != done.end()) {
      return Invalid(name, "Draco file lacks column ", missing - done.begin(), " of '", att_name,
                     "'");
    }
  }

  CopyStringMetadata(dm, mesh);
  return mesh;
}

}  // namespace

absl::StatusOr<TriMesh> DecodeDraco(std::string_view bytes, std::string name) {
  TriMesh mesh;
  mesh.name = std::move(name);
  {
    draco::DecoderBuffer probe;
    probe.Init(bytes.data(), bytes.size());
    auto type = draco::Decoder::GetEncodedGeometryType(&probe);
    if (!type.ok()) {
      return Invalid(mesh.name, "not a valid Draco bitstream (", type.status().error_msg_string(),
                     ")");
    }
    if (type.value() == draco::POINT_CLOUD) {
      return Invalid(mesh.name, "the Draco file is a point cloud: it has no faces");
    }
    if (type.value() != draco::TRIANGULAR_MESH) {
      return Invalid(mesh.name, "not a valid Draco bitstream (unknown geometry type)");
    }
  }
  draco::DecoderBuffer buffer;
  buffer.Init(bytes.data(), bytes.size());
  draco::Decoder decoder;
  auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
  if (!decoded.ok()) {
    return Invalid(mesh.name, "corrupt Draco data (", decoded.status().error_msg_string(), ")");
  }
  const draco::Mesh& dm = *decoded.value();
  if (dm.num_faces() == 0) return Invalid(mesh.name, "the Draco file has no faces");
  const uint32_t np = dm.num_points();
  for (uint32_t f = 0; f < dm.num_faces(); ++f) {
    const draco::Mesh::Face& face = dm.face(draco::FaceIndex(f));
    for (int k = 0; k < 3; ++k) {
      if (face[k].value() >= np) {
        return Invalid(mesh.name, "Draco face ", f, " has point ", face[k].value(),
                       " out of range [0, ", np, ")");
      }
    }
  }
  if (dm.GetNamedAttribute(draco::GeometryAttribute::POSITION) == nullptr) {
    return Invalid(mesh.name, "the Draco file has no POSITION attribute");
  }
  for (int i = 0; i < dm.num_attributes(); ++i) {
    if (Role(dm, i) == kRoleVertexId) return DecodeTryon(dm, i, std::move(mesh));
  }
  return DecodeForeign(dm, std::move(mesh));
}

}  // namespace tryon::mesh
