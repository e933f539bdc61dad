// Sequential Draco files from EncodeDraco, read by Draco's own decoder (as three.js' DRACOLoader
// or any other viewer reads them, without tryon's vertex_id attribute): point i is vertex i for
// every vertex, and the extra points that UV seams and label borders need come after them.
// Edgebreaker reorders points; there the vertex_id attribute names each point's vertex.

#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <set>
#include <string>
#include <tuple>

#include <gtest/gtest.h>

#include "core/body/makehuman_template.h"
#include "core/mesh/draco_codec.h"
#include "draco/compression/decode.h"
#include "draco/core/decoder_buffer.h"
#include "draco/mesh/mesh.h"
#include "tests/shared_data_fixtures.h"
#include "tests/test_data.h"

namespace tryon::mesh {
namespace {

std::unique_ptr<draco::Mesh> DecodeWithDraco(const std::string& bytes) {
  draco::DecoderBuffer buffer;
  buffer.Init(bytes.data(), bytes.size());
  draco::Decoder decoder;
  auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
  EXPECT_TRUE(decoded.ok()) << decoded.status().error_msg_string();
  return decoded.ok() ? std::move(decoded).value() : nullptr;
}

std::string EncodeOrFail(const TriMesh& mesh, const DracoEncodeOptions& options = {}) {
  auto bytes = EncodeDraco(mesh, options);
  EXPECT_TRUE(bytes.ok()) << bytes.status();
  return bytes.ok() ? *std::move(bytes) : std::string();
}

std::array<float, 3> PointPosition(const draco::Mesh& dm, uint32_t p) {
  const draco::PointAttribute* att = dm.GetNamedAttribute(draco::GeometryAttribute::POSITION);
  std::array<float, 3> xyz{};
  att->ConvertValue<float>(att->mapped_index(draco::PointIndex(p)), 3, xyz.data());
  return xyz;
}

std::array<float, 2> PointUv(const draco::Mesh& dm, uint32_t p) {
  const draco::PointAttribute* att = dm.GetNamedAttribute(draco::GeometryAttribute::TEX_COORD);
  std::array<float, 2> uv{};
  att->ConvertValue<float>(att->mapped_index(draco::PointIndex(p)), 2, uv.data());
  return uv;
}

int32_t PointVertexId(const draco::Mesh& dm, uint32_t p) {
  const int id = dm.GetAttributeIdByMetadataEntry("tryon.role", "vertex_id");
  EXPECT_GE(id, 0);
  if (id < 0) return -1;
  const draco::PointAttribute* att = dm.attribute(id);
  int32_t v = -1;
  att->ConvertValue<int32_t>(att->mapped_index(draco::PointIndex(p)), 1, &v);
  return v;
}

std::array<float, 3> VertexPosition(const TriMesh& m, int v) {
  return {static_cast<float>(m.positions(v, 0)), static_cast<float>(m.positions(v, 1)),
          static_cast<float>(m.positions(v, 2))};
}

// The points a mesh needs: one per distinct (vertex, uv row, label) corner, one per vertex no
// face uses.
size_t PointsNeeded(const TriMesh& m) {
  std::set<std::tuple<int, int, int>> corners;
  std::set<int> used;
  for (int f = 0; f < m.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) {
      corners.emplace(m.faces(f, k), m.has_uvs() ? m.uv_faces(f, k) : -1,
                      m.has_face_labels() ? m.face_labels[f] : -1);
      used.insert(m.faces(f, k));
    }
  }
  return corners.size() + (m.num_vertices() - used.size());
}

// Sequential lossless bytes of `m` read by Draco alone: the first num_vertices points are the
// vertices in order, every point holds its vertex's position, every face corner its vertex and
// uv, and no point is wasted.
void ExpectPointIIsVertexI(const TriMesh& m, const std::string& bytes) {
  const std::unique_ptr<draco::Mesh> dm = DecodeWithDraco(bytes);
  ASSERT_NE(dm, nullptr);
  const int nv = m.num_vertices();
  ASSERT_GE(static_cast<int>(dm->num_points()), nv);
  EXPECT_EQ(dm->num_points(), PointsNeeded(m));
  int in_place = 0, first_misplaced = -1;
  for (int v = 0; v < nv; ++v) {
    if (PointPosition(*dm, v) == VertexPosition(m, v) && PointVertexId(*dm, v) == v) {
      ++in_place;
    } else if (first_misplaced < 0) {
      first_misplaced = v;
    }
  }
  EXPECT_EQ(in_place, nv) << "first vertex not at its own point: " << first_misplaced;
  int wrong_extra = 0;
  for (uint32_t p = nv; p < dm->num_points(); ++p) {
    const int32_t v = PointVertexId(*dm, p);
    wrong_extra += v < 0 || v >= nv || PointPosition(*dm, p) != VertexPosition(m, v);
  }
  EXPECT_EQ(wrong_extra, 0) << "extra points not holding their vertex";
  ASSERT_EQ(static_cast<int>(dm->num_faces()), m.num_faces());
  int wrong_corners = 0;
  for (int f = 0; f < m.num_faces(); ++f) {
    const draco::Mesh::Face& face = dm->face(draco::FaceIndex(f));
    for (int k = 0; k < 3; ++k) {
      const uint32_t p = face[k].value();
      const int v = m.faces(f, k);
      bool ok = PointVertexId(*dm, p) == v && PointPosition(*dm, p) == VertexPosition(m, v);
      if (m.has_uvs()) {
        const int t = m.uv_faces(f, k);
        ok = ok && PointUv(*dm, p) == std::array<float, 2>{static_cast<float>(m.uvs(t, 0)),
                                                           static_cast<float>(m.uvs(t, 1))};
      }
      wrong_corners += !ok;
    }
  }
  EXPECT_EQ(wrong_corners, 0) << "face corners on a point of another vertex or uv";
}

// A 4 x 3 grid (12 vertices, 12 triangles) listed from the last face to the first, so the faces
// meet the vertices in another order than theirs. With `uvs`: a seam along the column x = 1
// (vertices 1, 5, 9 have one uv left of it and another right of it, rows 12..14).
TriMesh Grid(bool uvs, bool unused_vertex) {
  TriMesh m;
  m.name = uvs ? "grid_seam" : "grid";
  const int nv = unused_vertex ? 13 : 12;
  m.positions.resize(nv, 3);
  for (int v = 0; v < 12; ++v) m.positions.row(v) << 0.25 * (v % 4), 0.5 * (v / 4), 0.01 * v;
  if (unused_vertex) m.positions.row(12) << 9.0, -9.0, 1.0 / 3.0;
  m.faces.resize(12, 3);
  int f = 11;
  for (int row = 0; row < 2; ++row) {
    for (int col = 0; col < 3; ++col) {
      const int a = 4 * row + col, b = a + 1, c = a + 4, d = c + 1;
      m.faces.row(f--) << a, b, d;
      m.faces.row(f--) << a, d, c;
    }
  }
  if (uvs) {
    m.uvs.resize(15, 2);
    for (int t = 0; t < 12; ++t) m.uvs.row(t) << (t % 4) / 3.0, (t / 4) / 2.0;
    for (int t = 12; t < 15; ++t) m.uvs.row(t) << 0.4, ((t - 12) / 2.0) + 0.125;
    m.uv_faces = m.faces;
    for (int r = 0; r < m.num_faces(); ++r) {
      // Faces right of the seam: those whose corners include column 2.
      bool right = false;
      for (int k = 0; k < 3; ++k) right = right || m.faces(r, k) % 4 == 2;
      for (int k = 0; k < 3; ++k) {
        if (right && m.faces(r, k) % 4 == 1) m.uv_faces(r, k) = 12 + m.faces(r, k) / 4;
      }
    }
  }
  return m;
}

TEST(DracoVertexOrder, SequentialPointIIsVertexIWithoutUvs) {
  const TriMesh m = Grid(/*uvs=*/false, /*unused_vertex=*/false);
  ExpectPointIIsVertexI(m, EncodeOrFail(m));
}

TEST(DracoVertexOrder, SequentialSeamPointsComeAfterTheVertices) {
  for (bool unused : {false, true}) {
    SCOPED_TRACE(unused ? "with a vertex no face uses" : "every vertex used");
    const TriMesh m = Grid(/*uvs=*/true, unused);
    ASSERT_EQ(PointsNeeded(m), static_cast<size_t>(m.num_vertices() + 3));  // the seam's 3
    ExpectPointIIsVertexI(m, EncodeOrFail(m));
  }
}

TEST(DracoVertexOrder, SequentialLabelBordersAndRawAttributes) {
  TriMesh m = Grid(/*uvs=*/true, /*unused_vertex=*/true);
  m.label_names = {"bottom", "top"};
  m.face_labels.resize(m.num_faces());
  for (int f = 0; f < m.num_faces(); ++f) m.face_labels[f] = m.faces(f, 0) < 4 ? 0 : 1;
  m.normals = m.positions.rowwise().normalized();
  m.vertex_attributes["weight"] = m.positions.leftCols(1);
  for (bool compressed : {true, false}) {
    SCOPED_TRACE(compressed ? "compressed" : "raw attributes");
    DracoEncodeOptions options;
    options.compress_attributes = compressed;
    ExpectPointIIsVertexI(m, EncodeOrFail(m, options));
  }
}

TEST(DracoVertexOrder, ResultEncoderKeepsTheOrderToo) {
  const TriMesh topology = Grid(/*uvs=*/true, /*unused_vertex=*/false);
  TriMesh result = topology;
  result.positions *= 2.0;
  auto encoder = DracoResultEncoder::Create(topology);
  ASSERT_TRUE(encoder.ok()) << encoder.status();
  auto bytes = (*encoder)->Encode(result);
  ASSERT_TRUE(bytes.ok()) << bytes.status();
  ExpectPointIIsVertexI(result, *bytes);
}

TEST(DracoVertexOrder, QuantizedSequentialKeepsTheOrder) {
  const TriMesh m = Grid(/*uvs=*/true, /*unused_vertex=*/false);
  DracoEncodeOptions options;
  options.position_quantization_bits = 12;
  const std::unique_ptr<draco::Mesh> dm = DecodeWithDraco(EncodeOrFail(m, options));
  ASSERT_NE(dm, nullptr);
  // Half a step of 12 bits over the unit-sized grid is 1.2e-4.
  int misplaced = 0;
  for (int v = 0; v < m.num_vertices(); ++v) {
    const std::array<float, 3> got = PointPosition(*dm, v);
    bool near = PointVertexId(*dm, v) == v;
    for (int k = 0; k < 3; ++k) near = near && std::abs(got[k] - m.positions(v, k)) < 2e-4;
    misplaced += !near;
  }
  EXPECT_EQ(misplaced, 0);
}

// Edgebreaker numbers points in its traversal order; vertex_id says which vertex each one is.
TEST(DracoVertexOrder, EdgebreakerPointsNameTheirVertex) {
  const TriMesh m = Grid(/*uvs=*/true, /*unused_vertex=*/false);
  DracoEncodeOptions options;
  options.sequential = false;
  const std::unique_ptr<draco::Mesh> dm = DecodeWithDraco(EncodeOrFail(m, options));
  ASSERT_NE(dm, nullptr);
  std::set<int32_t> seen;
  for (uint32_t p = 0; p < dm->num_points(); ++p) {
    const int32_t v = PointVertexId(*dm, p);
    ASSERT_TRUE(v >= 0 && v < m.num_vertices()) << "point " << p;
    EXPECT_EQ(PointPosition(*dm, p), VertexPosition(m, v)) << "point " << p;
    seen.insert(v);
  }
  EXPECT_EQ(seen.size(), static_cast<size_t>(m.num_vertices()));
}

// The MakeHuman body (13,380 vertices, UVs with seams), as it is and without its UVs (the case
// issue 17 reported: only 22 points of base.obj's 19,158 were at their vertex's index).
TEST(DracoVertexOrderRealData, MakeHumanBodyPointIIsVertexI) {
  TRYON_REQUIRE_DATA("makehuman/base.obj");
  const body::BodyTemplate* mh = testing::SharedMakeHumanTemplate();
  ASSERT_NE(mh, nullptr);
  ASSERT_EQ(mh->mesh.num_vertices(), 13380);
  ASSERT_TRUE(mh->mesh.has_uvs());
  TriMesh without_uvs = mh->mesh;
  without_uvs.uvs.resize(0, 2);
  without_uvs.uv_faces.resize(0, 3);
  for (const TriMesh* m : std::array<const TriMesh*, 2>{&mh->mesh, &without_uvs}) {
    // Compressed attributes (EncodeDraco's default) and raw ones (the server's lossless results).
    for (bool compressed : {true, false}) {
      const char* what = m->has_uvs() ? "with uvs" : "without uvs";
      SCOPED_TRACE(::testing::Message() << what << (compressed ? ", compressed" : ", raw"));
      DracoEncodeOptions options;
      options.compress_attributes = compressed;
      const std::string bytes = EncodeOrFail(*m, options);
      std::printf("MakeHuman body %s, sequential lossless %s: %zu bytes\n", what,
                  compressed ? "compressed" : "raw attributes", bytes.size());
      ExpectPointIIsVertexI(*m, bytes);
    }
  }
}

}  // namespace
}  // namespace tryon::mesh
