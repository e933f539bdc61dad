#include "core/mesh/draco_codec.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/mesh/obj_io.h"
#include "draco/compression/decode.h"
#include "draco/compression/encode.h"
#include "draco/compression/expert_encode.h"
#include "draco/mesh/mesh.h"
#include "draco/point_cloud/point_cloud.h"
#include "tests/test_data.h"

namespace tryon::mesh {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;

double F32(double x) { return static_cast<double>(static_cast<float>(x)); }

// A 3 x 3 grid of vertices (8 triangles) with everything TriMesh can carry:
// - a UV seam: the centre vertex 4 has uv 4 in the left column of faces and uv 9 in the right;
//   uv 10 is used by no face;
// - labels "back" (bottom row of faces) and "front" (top row), plus a label no face uses;
// - per-vertex normals, a 3-column and a 70-column attribute (stored in two Draco attributes);
// - string metadata, one value empty;
// - optionally vertex 9, used by no face.
TriMesh FullMesh(bool unused_vertex) {
  TriMesh m;
  m.name = "full";
  const int nv = unused_vertex ? 10 : 9;
  m.positions.resize(nv, 3);
  for (int v = 0; v < 9; ++v) {
    const double x = v % 3, y = v / 3;
    m.positions.row(v) << 0.1 * x + 1.0 / 3.0, 0.7 * y - 0.05, 0.01 * x * y + 1e-9 * v;
  }
  if (unused_vertex) m.positions.row(9) << 5.5, -6.25, 7.125;
  m.faces.resize(8, 3);
  m.uv_faces.resize(8, 3);
  m.face_labels.resize(8);
  int f = 0;
  for (int i = 0; i < 2; ++i) {
    for (int j = 0; j < 2; ++j) {
      const int a = 3 * i + j, b = a + 1, c = a + 3, d = c + 1;
      m.faces.row(f) << a, b, d;
      m.faces.row(f + 1) << a, d, c;
      m.face_labels[f] = m.face_labels[f + 1] = i == 0 ? 0 : 1;
      f += 2;
    }
  }
  m.uv_faces = m.faces;
  for (int r = 0; r < 8; ++r) {
    const bool right_column = r == 2 || r == 3 || r == 6 || r == 7;
    for (int k = 0; k < 3; ++k) {
      if (right_column && m.uv_faces(r, k) == 4) m.uv_faces(r, k) = 9;
    }
  }
  m.uvs.resize(11, 2);
  for (int t = 0; t < 9; ++t) m.uvs.row(t) << (t % 3) / 2.0 + 0.01, (t / 3) / 2.0 + 1.0 / 7.0;
  m.uvs.row(9) << 0.9, 0.3;
  m.uvs.row(10) << 0.123456789, 0.987654321;
  m.normals.resize(nv, 3);
  for (int v = 0; v < nv; ++v)
    m.normals.row(v) = Eigen::RowVector3d(0.1 * v, -0.2, 1.0).normalized();
  m.label_names = {"back", "front", "unused"};
  Eigen::MatrixXd weights(nv, 3), wide(nv, 70);
  for (int v = 0; v < nv; ++v) {
    weights.row(v) << 0.2 * v, 1.0 - 0.2 * v, 1.0 / (v + 3.0);
    for (int c = 0; c < 70; ++c) wide(v, c) = v * 100 + c + 0.1;
  }
  m.vertex_attributes["weights"] = weights;
  m.vertex_attributes["wide"] = wide;
  m.metadata = {{"units", "mm"}, {"joint_names", "root,spine,neck"}, {"empty", ""}};
  return m;
}

TriMesh Decode(const std::string& bytes, const std::string& name = "decoded") {
  auto mesh = DecodeDraco(bytes, name);
  EXPECT_TRUE(mesh.ok()) << mesh.status();
  return mesh.ok() ? *std::move(mesh) : TriMesh{};
}

std::string Encode(const TriMesh& m, const DracoEncodeOptions& options = {}) {
  auto bytes = EncodeDraco(m, options);
  EXPECT_TRUE(bytes.ok()) << bytes.status();
  return bytes.ok() ? *std::move(bytes) : std::string();
}

// Positions, normals, uvs and attributes equal the originals rounded to float32, bit for bit.
void ExpectVerticesExactToFloat32(const TriMesh& original, const TriMesh& decoded) {
  ASSERT_EQ(decoded.num_vertices(), original.num_vertices());
  for (int v = 0; v < original.num_vertices(); ++v) {
    for (int k = 0; k < 3; ++k) {
      ASSERT_EQ(decoded.positions(v, k), F32(original.positions(v, k))) << "vertex " << v;
    }
  }
  ASSERT_EQ(decoded.normals.rows(), original.normals.rows());
  for (int v = 0; v < original.normals.rows(); ++v) {
    for (int k = 0; k < 3; ++k) EXPECT_EQ(decoded.normals(v, k), F32(original.normals(v, k)));
  }
  ASSERT_EQ(decoded.vertex_attributes.size(), original.vertex_attributes.size());
  for (const auto& [name, values] : original.vertex_attributes) {
    ASSERT_EQ(decoded.vertex_attributes.count(name), 1u) << name;
    const Eigen::MatrixXd& got = decoded.vertex_attributes.at(name);
    ASSERT_EQ(got.rows(), values.rows());
    ASSERT_EQ(got.cols(), values.cols());
    for (int v = 0; v < values.rows(); ++v) {
      for (int c = 0; c < values.cols(); ++c) EXPECT_EQ(got(v, c), F32(values(v, c))) << name;
    }
  }
}

TEST(DracoCodec, SequentialRoundTripKeepsEverything) {
  const TriMesh m = FullMesh(/*unused_vertex=*/true);
  const TriMesh d = Decode(Encode(m), "source_reference");
  EXPECT_EQ(d.name, "source_reference");
  ExpectVerticesExactToFloat32(m, d);
  EXPECT_EQ(d.faces, m.faces);  // same faces, same order, same corner order
  ASSERT_EQ(d.uvs.rows(), 11);
  EXPECT_EQ(d.uv_faces, m.uv_faces);  // the seam: vertex 4 keeps uvs 4 and 9
  for (int t = 0; t < 11; ++t) {
    EXPECT_EQ(d.uvs(t, 0), F32(m.uvs(t, 0))) << "uv " << t;
    EXPECT_EQ(d.uvs(t, 1), F32(m.uvs(t, 1))) << "uv " << t;
  }
  EXPECT_EQ(d.face_labels, m.face_labels);
  EXPECT_EQ(d.label_names, m.label_names);
  EXPECT_EQ(d.metadata, m.metadata);
  EXPECT_EQ(d.positions.row(9), Eigen::RowVector3d(5.5, -6.25, 7.125));  // the unused vertex
}

TEST(DracoCodec, MinimalMeshRoundTrip) {
  TriMesh m;
  m.name = "tri";
  m.positions.resize(3, 3);
  m.positions << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  m.faces.resize(1, 3);
  m.faces << 0, 1, 2;
  for (bool sequential : {true, false}) {
    DracoEncodeOptions options;
    options.sequential = sequential;
    const TriMesh d = Decode(Encode(m, options));
    EXPECT_EQ(d.positions, m.positions);
    EXPECT_EQ(d.num_faces(), 1);
    EXPECT_FALSE(d.has_uvs());
    EXPECT_FALSE(d.has_normals());
    EXPECT_FALSE(d.has_face_labels());
    EXPECT_TRUE(d.vertex_attributes.empty());
    EXPECT_TRUE(d.metadata.empty());
  }
}

// Faces as a sorted list of rotation-normalised (vertex, uv values, label) tuples: what
// Edgebreaker keeps (it reorders faces and rotates their corners, keeping orientation).
using CanonicalFace = std::tuple<std::array<int, 3>, std::array<float, 6>, int>;
std::vector<CanonicalFace> CanonicalFaces(const TriMesh& m) {
  std::vector<CanonicalFace> out;
  for (int f = 0; f < m.num_faces(); ++f) {
    int r = 0;
    for (int k = 1; k < 3; ++k) {
      if (m.faces(f, k) < m.faces(f, r)) r = k;
    }
    std::array<int, 3> v;
    std::array<float, 6> uv{};
    for (int k = 0; k < 3; ++k) {
      v[k] = m.faces(f, (r + k) % 3);
      if (m.has_uvs()) {
        uv[2 * k] = static_cast<float>(m.uvs(m.uv_faces(f, (r + k) % 3), 0));
        uv[2 * k + 1] = static_cast<float>(m.uvs(m.uv_faces(f, (r + k) % 3), 1));
      }
    }
    out.emplace_back(v, uv, m.has_face_labels() ? m.face_labels[f] : -1);
  }
  std::sort(out.begin(), out.end());
  return out;
}

TEST(DracoCodec, EdgebreakerKeepsVerticesAndTheSetOfFaces) {
  const TriMesh m = FullMesh(/*unused_vertex=*/false);
  DracoEncodeOptions options;
  options.sequential = false;
  options.speed = 0;
  const TriMesh d = Decode(Encode(m, options));
  ExpectVerticesExactToFloat32(m, d);  // vertex order survives thanks to the vertex ids
  ASSERT_EQ(d.num_faces(), m.num_faces());
  EXPECT_EQ(CanonicalFaces(d), CanonicalFaces(m));
  EXPECT_EQ(d.label_names, m.label_names);
  EXPECT_EQ(d.metadata, m.metadata);
  ASSERT_EQ(d.uvs.rows(), 11);
  EXPECT_EQ(d.uvs(10, 0), F32(m.uvs(10, 0)));  // unused uv kept
  // Every corner keeps its uv row, not just its uv value.
  for (int f = 0; f < d.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int v = d.faces(f, k), t = d.uv_faces(f, k);
      if (v == 4) {
        EXPECT_TRUE(t == 4 || t == 9);
      } else {
        EXPECT_EQ(t, v);
      }
    }
  }
}

TEST(DracoCodec, EdgebreakerOrderDependsOnlyOnTheFaces) {
  // A posed copy (other positions, same faces) comes back with the same face order, so
  // ValidateSameTopology still holds between meshes encoded alike.
  const TriMesh a = FullMesh(false);
  TriMesh b = a;
  b.name = "posed";
  b.positions.col(2) = b.positions.col(0).cwiseProduct(b.positions.col(1)) * 3.0;
  b.positions.col(0) *= -2.0;
  DracoEncodeOptions options;
  options.sequential = false;
  const TriMesh da = Decode(Encode(a, options));
  const TriMesh db = Decode(Encode(b, options));
  EXPECT_EQ(da.faces, db.faces);
  EXPECT_EQ(da.face_labels, db.face_labels);
}

TEST(DracoCodec, QuantizationErrorWithinHalfAStep) {
  const TriMesh m = FullMesh(/*unused_vertex=*/false);
  for (bool sequential : {true, false}) {
    SCOPED_TRACE(sequential ? "sequential" : "edgebreaker");
    DracoEncodeOptions options;
    options.sequential = sequential;
    options.position_quantization_bits = 11;
    options.uv_quantization_bits = 10;
    options.normal_quantization_bits = 8;
    const TriMesh d = Decode(Encode(m, options));
    ASSERT_EQ(d.num_vertices(), m.num_vertices());
    ASSERT_EQ(d.num_faces(), m.num_faces());
    // Draco quantizes over the largest side of the bounding box: step = range / (2^bits - 1).
    const double pos_range =
        (m.positions.colwise().maxCoeff() - m.positions.colwise().minCoeff()).maxCoeff();
    const double pos_tol = 0.5 * pos_range / ((1 << 11) - 1) * 1.0001 + 1e-7;
    EXPECT_LE((d.positions - m.positions).cwiseAbs().maxCoeff(), pos_tol);
    const double uv_range = (m.uvs.colwise().maxCoeff() - m.uvs.colwise().minCoeff()).maxCoeff();
    const double uv_tol = 0.5 * uv_range / ((1 << 10) - 1) * 1.0001 + 1e-7;
    for (int f = 0; f < d.num_faces(); ++f) {
      for (int k = 0; k < 3; ++k) {
        // Faces may be reordered by Edgebreaker: compare uvs per (vertex, uv row) corner.
        const int t = d.uv_faces(f, k);
        EXPECT_LE((d.uvs.row(t) - m.uvs.row(t)).cwiseAbs().maxCoeff(), uv_tol);
      }
    }
    // Octahedral normals: the angular error of 8 bits stays below ~1 degree.
    for (int v = 0; v < m.num_vertices(); ++v) {
      const double cosine = d.normals.row(v).normalized().dot(m.normals.row(v));
      EXPECT_GT(cosine, std::cos(1.0 * M_PI / 180.0)) << "vertex " << v;
    }
    // Attributes stay lossless (float32).
    EXPECT_EQ(d.vertex_attributes.at("wide")(8, 69), F32(869.1));
    if (sequential) {
      EXPECT_EQ(d.faces, m.faces);
    }
  }
}

TEST(DracoCodec, QuantizationDoesNotMergeCloseVertices) {
  // Vertices 1 and 3 sit 1e-9 apart: one 8-bit cell. Both survive, still distinct.
  TriMesh m;
  m.name = "close";
  m.positions.resize(4, 3);
  m.positions << 0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1e-9, 0;
  m.faces.resize(2, 3);
  m.faces << 0, 1, 2, 3, 2, 1;  // non-manifold-ish duplicate position on purpose
  for (bool sequential : {true, false}) {
    DracoEncodeOptions options;
    options.sequential = sequential;
    options.position_quantization_bits = 8;
    const TriMesh d = Decode(Encode(m, options));
    ASSERT_EQ(d.num_vertices(), 4);
    ASSERT_EQ(d.num_faces(), 2);
    EXPECT_EQ(CanonicalFaces(d), CanonicalFaces(m));
  }
}

TEST(DracoCodec, EdgebreakerRefusesWhatItWouldDrop) {
  DracoEncodeOptions options;
  options.sequential = false;
  auto unused = EncodeDraco(FullMesh(/*unused_vertex=*/true), options);
  ASSERT_FALSE(unused.ok());
  EXPECT_EQ(unused.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(unused.status().message()),
            "mesh 'full': vertex 9 is used by no face, which Edgebreaker drops; encode it "
            "sequentially");
  TriMesh repeated = FullMesh(false);
  repeated.faces.row(5) << 2, 2, 5;
  auto degenerate = EncodeDraco(repeated, options);
  ASSERT_FALSE(degenerate.ok());
  EXPECT_THAT(std::string(degenerate.status().message()), HasSubstr("face 5 repeats a vertex"));
  // Sequential keeps both.
  const TriMesh d = Decode(Encode(repeated));
  EXPECT_EQ(d.faces, repeated.faces);
}

TEST(DracoCodec, EncodeRejectsBadInput) {
  TriMesh m = FullMesh(false);
  DracoEncodeOptions options;
  options.position_quantization_bits = 31;
  auto bits = EncodeDraco(m, options);
  EXPECT_EQ(bits.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(bits.status().message()), HasSubstr("quantization bits"));
  options = {};
  options.speed = 11;
  EXPECT_EQ(EncodeDraco(m, options).status().code(), absl::StatusCode::kInvalidArgument);

  TriMesh no_faces = m;
  no_faces.faces.resize(0, 3);
  no_faces.uv_faces.resize(0, 3);
  no_faces.uvs.resize(0, 2);
  no_faces.face_labels.clear();
  auto empty = EncodeDraco(no_faces);
  EXPECT_EQ(empty.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(empty.status().message()), HasSubstr("has no faces"));

  TriMesh bad_index = m;
  bad_index.faces(3, 1) = 42;
  EXPECT_EQ(std::string(EncodeDraco(bad_index).status().message()),
            "mesh 'full': face 3 has vertex index 42 out of range [0, 9)");
}

TEST(DracoCodec, CorruptInputIsInvalidArgumentNotACrash) {
  const std::string good = Encode(FullMesh(true));
  ASSERT_GT(good.size(), 100u);
  for (const std::string& bytes :
       {std::string(), std::string("DRACO"), std::string("not draco at all, just text"),
        std::string(64, '\0')}) {
    auto d = DecodeDraco(bytes, "upload");
    ASSERT_FALSE(d.ok());
    EXPECT_EQ(d.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_THAT(std::string(d.status().message()), StartsWith("mesh 'upload': "));
  }
  // Every truncation.
  for (size_t n = 0; n < good.size(); ++n) {
    auto d = DecodeDraco(std::string_view(good).substr(0, n), "truncated");
    ASSERT_FALSE(d.ok()) << "prefix of " << n << " bytes decoded";
    ASSERT_EQ(d.status().code(), absl::StatusCode::kInvalidArgument) << n;
  }
  // Random bytes, with and without a valid header.
  std::mt19937 rng(12345);
  std::uniform_int_distribution<int> byte(0, 255);
  for (int trial = 0; trial < 300; ++trial) {
    std::string bytes(1 + trial * 3, '\0');
    for (char& c : bytes) c = static_cast<char>(byte(rng));
    if (trial % 2 == 0) bytes = good.substr(0, std::min<size_t>(good.size(), 20)) + bytes;
    auto d = DecodeDraco(bytes, "random");
    if (!d.ok()) {
      ASSERT_EQ(d.status().code(), absl::StatusCode::kInvalidArgument);
    }
  }
  // Flipped bytes in a valid file: decodes to something or fails cleanly.
  int failures = 0;
  for (int trial = 0; trial < 300; ++trial) {
    std::string bytes = good;
    for (int k = 0; k < 1 + trial % 4; ++k) {
      bytes[rng() % bytes.size()] ^= static_cast<char>(1 + rng() % 255);
    }
    auto d = DecodeDraco(bytes, "flipped");
    if (!d.ok()) {
      ASSERT_EQ(d.status().code(), absl::StatusCode::kInvalidArgument);
      ++failures;
    }
  }
  EXPECT_GT(failures, 0);
}

// Decodes our bytes with Draco itself, lets `edit` change the Draco mesh, re-encodes it.
template <typename Edit>
std::string Tamper(const std::string& bytes, Edit edit) {
  draco::DecoderBuffer buffer;
  buffer.Init(bytes.data(), bytes.size());
  draco::Decoder decoder;
  auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
  EXPECT_TRUE(decoded.ok());
  std::unique_ptr<draco::Mesh> dm = std::move(decoded).value();
  edit(*dm);
  draco::ExpertEncoder encoder(*dm);
  encoder.SetEncodingMethod(draco::MESH_SEQUENTIAL_ENCODING);
  draco::EncoderBuffer out;
  EXPECT_TRUE(encoder.EncodeToBuffer(&out).ok());
  return std::string(out.data(), out.size());
}

draco::PointAttribute* VertexIdAttribute(draco::Mesh& dm) {
  const int id = dm.GetAttributeIdByMetadataEntry("tryon.role", "vertex_id");
  EXPECT_GE(id, 0);
  return id >= 0 ? dm.attribute(id) : nullptr;
}

TEST(DracoCodec, RejectsVertexIdsOutOfRange) {
  const std::string bytes = Tamper(Encode(FullMesh(true)), [](draco::Mesh& dm) {
    draco::PointAttribute* ids = VertexIdAttribute(dm);
    const int32_t bad = 99;
    ids->SetAttributeValue(ids->mapped_index(draco::PointIndex(3)), &bad);
  });
  auto d = DecodeDraco(bytes, "target");
  ASSERT_FALSE(d.ok());
  EXPECT_EQ(d.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(d.status().message()),
            "mesh 'target': Draco point 3 has vertex id 99 out of range [0, 10)");
}

TEST(DracoCodec, RejectsMissingVertexIds) {
  const std::string bytes = Tamper(Encode(FullMesh(true)), [](draco::Mesh& dm) {
    draco::PointAttribute* ids = VertexIdAttribute(dm);
    for (uint32_t i = 0; i < ids->size(); ++i) {
      int32_t v;
      ids->GetValue(draco::AttributeValueIndex(i), &v);
      if (v == 5) {
        v = 4;
        ids->SetAttributeValue(draco::AttributeValueIndex(i), &v);
      }
    }
  });
  auto d = DecodeDraco(bytes, "target");
  ASSERT_FALSE(d.ok());
  EXPECT_EQ(d.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(d.status().message()),
            "mesh 'target': vertex 5 of 10 has no Draco point (vertex ids missing)");
}

TEST(DracoCodec, RejectsFaceCountDisagreeingWithMetadata) {
  const std::string bytes = Tamper(Encode(FullMesh(true)), [](draco::Mesh& dm) {
    dm.metadata()->AddEntryInt("tryon.num_faces", 7);
  });
  auto d = DecodeDraco(bytes, "pose");
  ASSERT_FALSE(d.ok());
  EXPECT_EQ(std::string(d.status().message()),
            "mesh 'pose': decoded 8 faces but the file declares 7");
}

// Found by tests/fuzz/fuzz_request: Draco's ConvertValue reads DT_BOOL attribute bytes as C++
// bools, undefined for a byte other than 0 or 1 (UBSan). They read as 0 or 1 now.
TEST(DracoCodec, BoolAttributeBytesReadAsZeroOrOne) {
  draco::Mesh dm;
  dm.set_num_points(3);
  draco::Mesh::Face face;
  for (int k = 0; k < 3; ++k) face[k] = draco::PointIndex(k);
  dm.AddFace(face);
  draco::GeometryAttribute position;
  position.Init(draco::GeometryAttribute::POSITION, nullptr, 3, draco::DT_FLOAT32, false, 12, 0);
  draco::PointAttribute* pos = dm.attribute(dm.AddAttribute(position, true, 3));
  draco::GeometryAttribute flag;
  flag.Init(draco::GeometryAttribute::GENERIC, nullptr, 1, draco::DT_BOOL, false, 1, 0);
  draco::PointAttribute* flags = dm.attribute(dm.AddAttribute(flag, true, 3));
  const float xyz[3][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  const uint8_t bytes[3] = {205, 0, 1};
  for (int p = 0; p < 3; ++p) {
    pos->SetAttributeValue(draco::AttributeValueIndex(p), xyz[p]);
    // A raw byte: a bool object may only hold 0 or 1, the file's byte need not.
    std::memcpy(flags->GetAddress(draco::AttributeValueIndex(p)), &bytes[p], 1);
  }
  draco::ExpertEncoder encoder(dm);
  encoder.SetEncodingMethod(draco::MESH_SEQUENTIAL_ENCODING);
  draco::EncoderBuffer out;
  const draco::Status encoded = encoder.EncodeToBuffer(&out);
  ASSERT_TRUE(encoded.ok()) << encoded.error_msg_string();
  auto d = DecodeDraco(std::string(out.data(), out.size()), "bools");
  ASSERT_TRUE(d.ok()) << d.status();
  ASSERT_EQ(d->vertex_attributes.count("generic"), 1u);
  const Eigen::MatrixXd& values = d->vertex_attributes.at("generic");
  ASSERT_EQ(values.rows(), 3);
  EXPECT_EQ(values(0, 0), 1.0);
  EXPECT_EQ(values(1, 0), 0.0);
  EXPECT_EQ(values(2, 0), 1.0);

  // The minimised fuzz input (its bool attribute held 0xcd): decodes (UBSan builds: cleanly).
  const unsigned char fuzz[] = {0x44, 0x52, 0x41, 0x43, 0x4f, 0x02, 0x02, 0x01, 0x00, 0x00, 0x00,
                                0x02, 0x04, 0x01, 0x00, 0x01, 0x02, 0x00, 0x02, 0x03, 0x01, 0x02,
                                0x00, 0x09, 0x03, 0x00, 0x00, 0x04, 0x0b, 0x01, 0xcd, 0x00, 0x03,
                                0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xcd, 0x00, 0x03};
  auto f = DecodeDraco(std::string(reinterpret_cast<const char*>(fuzz), sizeof(fuzz)), "fuzz");
  ASSERT_TRUE(f.ok()) << f.status();
  EXPECT_EQ(f->num_faces(), 2);
}

TEST(DracoCodec, PointCloudHasNoFaces) {
  draco::PointCloud pc;
  pc.set_num_points(3);
  draco::GeometryAttribute ga;
  ga.Init(draco::GeometryAttribute::POSITION, nullptr, 3, draco::DT_FLOAT32, false, 12, 0);
  const int id = pc.AddAttribute(ga, true, 3);
  for (uint32_t i = 0; i < 3; ++i) {
    const float p[3] = {static_cast<float>(i), 0.f, 1.f};
    pc.attribute(id)->SetAttributeValue(draco::AttributeValueIndex(i), p);
  }
  draco::Encoder encoder;
  draco::EncoderBuffer buffer;
  ASSERT_TRUE(encoder.EncodePointCloudToBuffer(pc, &buffer).ok());
  auto d = DecodeDraco(std::string(buffer.data(), buffer.size()), "cloud");
  ASSERT_FALSE(d.ok());
  EXPECT_EQ(d.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(d.status().message()), StartsWith("mesh 'cloud': "));
  EXPECT_THAT(std::string(d.status().message()), HasSubstr("has no faces"));
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Counts below were learned independently with Debian's `draco_decoder -i FILE -o x.ply` (the
// PLY writer emits one vertex per Draco point; its OBJ writer merges equal positions instead).
struct ForeignFile {
  const char* path;
  int points;
  int faces;
  bool uvs;
  bool normals;
  double first[3];  // the first point's position, from the same PLY
};

TEST(DracoCodec, DecodesFilesFromElsewhereOneVertexPerPoint) {
  const ForeignFile files[] = {
      {"draco/bunny_gltf.drc",
       34834,
       69451,
       false,
       true,
       {-0.05367206409573555, 0.03386133909225464, 0.020770113915205002}},
      {"draco/car.drc",
       1856,
       1744,
       true,
       true,
       {1.5424699783325195, 1.645799994468689, -1.2073999643325806}},
      {"draco/cube_att.drc", 24, 12, true, true, {0.0, 1.0, 0.0}},
      {"draco/test_nm.obj.edgebreaker.cl10.2.2.drc",
       99,
       170,
       false,
       true,
       {-0.3535531759262085, -0.9238795638084412, 0.1464473009109497}},
      {"draco/test_nm.obj.sequential.cl3.2.2.drc",
       97,
       170,
       false,
       true,
       {0.7071073055267334, 0.7071073055267334, 9.5367431640625e-07}},
  };
  for (const ForeignFile& file : files) {
    SCOPED_TRACE(file.path);
    if (!tryon::testing::DataExists(file.path))
      GTEST_SKIP() << "shared data missing: " << file.path;
    const TriMesh d = Decode(ReadFile(tryon::testing::DataPath(file.path)), file.path);
    EXPECT_EQ(d.num_vertices(), file.points);
    EXPECT_EQ(d.num_faces(), file.faces);
    EXPECT_EQ(d.has_uvs(), file.uvs);
    if (file.uvs) {
      EXPECT_EQ(d.uvs.rows(), file.points);
      EXPECT_EQ(d.uv_faces, d.faces);
    }
    EXPECT_EQ(d.normals.rows(), file.normals ? file.points : 0);
    EXPECT_FALSE(d.has_face_labels());
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(d.positions(0, k), file.first[k], 1e-7);
    EXPECT_GE(d.faces.minCoeff(), 0);
    EXPECT_LT(d.faces.maxCoeff(), file.points);
  }
}

TEST(DracoCodec, CarBoundingBox) {
  TRYON_REQUIRE_DATA("draco/car.drc");
  const TriMesh d = Decode(ReadFile(tryon::testing::DataPath("draco/car.drc")));
  const Eigen::RowVector3d lo = d.positions.colwise().minCoeff();
  const Eigen::RowVector3d hi = d.positions.colwise().maxCoeff();
  EXPECT_NEAR(lo(0), -2.430910110473633, 1e-6);
  EXPECT_NEAR(lo(1), 0.2667999863624573, 1e-6);
  EXPECT_NEAR(lo(2), -1.3960000276565552, 1e-6);
  EXPECT_NEAR(hi(0), 2.437999963760376, 1e-6);
  EXPECT_NEAR(hi(1), 2.5843698978424072, 1e-6);
  EXPECT_NEAR(hi(2), 1.3960000276565552, 1e-6);
}

TEST(DracoRealData, MakeHumanBaseMeshRoundTrip) {
  TRYON_REQUIRE_DATA("makehuman/base.obj");
  auto parsed = ReadObj(tryon::testing::DataPath("makehuman/base.obj"));
  ASSERT_TRUE(parsed.ok()) << parsed.status();
  TriMesh m = *std::move(parsed);
  m.metadata["units"] = "dm";
  ASSERT_EQ(m.num_vertices(), 19158);

  for (bool sequential : {true, false}) {
    SCOPED_TRACE(sequential ? "sequential" : "edgebreaker");
    DracoEncodeOptions options;
    options.sequential = sequential;
    const auto t0 = std::chrono::steady_clock::now();
    const std::string bytes = Encode(m, options);
    const auto t1 = std::chrono::steady_clock::now();
    const TriMesh d = Decode(bytes, "base");
    const auto t2 = std::chrono::steady_clock::now();
    std::printf("base.obj %s lossless: %zu bytes, encode %.1f ms, decode %.1f ms\n",
                sequential ? "sequential" : "edgebreaker", bytes.size(),
                std::chrono::duration<double, std::milli>(t1 - t0).count(),
                std::chrono::duration<double, std::milli>(t2 - t1).count());
    ASSERT_EQ(d.num_vertices(), 19158);
    ASSERT_EQ(d.num_faces(), 36972);
    int differing = 0;
    for (int v = 0; v < 19158; ++v) {
      for (int k = 0; k < 3; ++k) differing += d.positions(v, k) != F32(m.positions(v, k));
    }
    EXPECT_EQ(differing, 0);  // every vertex in order, bitwise equal to float32
    EXPECT_EQ(d.uvs.rows(), 21334);
    EXPECT_EQ(d.label_names, m.label_names);
    EXPECT_EQ(d.metadata.at("units"), "dm");
    if (sequential) {
      EXPECT_EQ(d.faces, m.faces);
      EXPECT_EQ(d.uv_faces, m.uv_faces);
      EXPECT_EQ(d.face_labels, m.face_labels);
    } else {
      EXPECT_EQ(CanonicalFaces(d), CanonicalFaces(m));
    }
  }

  // Quantized (14-bit positions, 12-bit uvs): still 19,158 vertices in order, within half a step.
  for (bool sequential : {true, false}) {
    SCOPED_TRACE(sequential ? "sequential" : "edgebreaker");
    DracoEncodeOptions options;
    options.sequential = sequential;
    options.position_quantization_bits = 14;
    options.uv_quantization_bits = 12;
    const std::string bytes = Encode(m, options);
    std::printf("base.obj %s 14/12 bits: %zu bytes\n", sequential ? "sequential" : "edgebreaker",
                bytes.size());
    const TriMesh d = Decode(bytes, "base");
    ASSERT_EQ(d.num_vertices(), 19158);
    ASSERT_EQ(d.num_faces(), 36972);
    const double range =
        (m.positions.colwise().maxCoeff() - m.positions.colwise().minCoeff()).maxCoeff();
    EXPECT_LE((d.positions - m.positions).cwiseAbs().maxCoeff(),
              0.5 * range / ((1 << 14) - 1) * 1.0001 + 1e-6);
    if (sequential) {
      EXPECT_EQ(d.faces, m.faces);
    }
  }
}

}  // namespace
}  // namespace tryon::mesh
