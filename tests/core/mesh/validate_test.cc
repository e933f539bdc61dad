#include "core/mesh/validate.h"

#include <cmath>
#include <limits>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/mesh/obj_io.h"
#include "tests/test_data.h"

namespace tryon::mesh {
namespace {

// A unit square of two triangles with uvs, normals, labels and an attribute: valid.
TriMesh Square(const std::string& name = "square") {
  TriMesh m;
  m.name = name;
  m.positions.resize(4, 3);
  m.positions << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
  m.faces.resize(2, 3);
  m.faces << 0, 1, 2, 0, 2, 3;
  m.uvs.resize(4, 2);
  m.uvs << 0, 0, 1, 0, 1, 1, 0, 1;
  m.uv_faces = m.faces;
  m.normals.resize(4, 3);
  m.normals.rowwise() = Eigen::RowVector3d(0, 0, 1);
  m.label_names = {"front", "back"};
  m.face_labels = {0, 1};
  m.vertex_attributes["weights"] = Eigen::MatrixXd::Constant(4, 2, 0.5);
  return m;
}

std::string Message(const absl::Status& status) {
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument) << status;
  return std::string(status.message());
}

TEST(Validate, AcceptsAValidMesh) {
  EXPECT_TRUE(ValidateMesh(Square()).ok());
  EXPECT_TRUE(ValidateStructure(Square()).ok());
  TriMesh bare;  // no uvs, normals, labels or attributes
  bare.name = "bare";
  bare.positions = Square().positions;
  bare.faces = Square().faces;
  EXPECT_TRUE(ValidateMesh(bare).ok());
}

TEST(Validate, TooFewVertices) {
  TriMesh m;
  m.name = "tiny";
  m.positions.resize(2, 3);
  m.positions.setZero();
  EXPECT_EQ(Message(ValidateMesh(m)), "mesh 'tiny': has 2 vertices; at least 3 are needed");
}

TEST(Validate, NoFaces) {
  TriMesh m = Square();
  m.faces.resize(0, 3);
  m.uv_faces.resize(0, 3);
  m.uvs.resize(0, 2);
  m.face_labels.clear();
  EXPECT_EQ(Message(ValidateMesh(m)), "mesh 'square': has no faces");
}

TEST(Validate, NonFiniteCoordinate) {
  TriMesh m = Square("target");
  m.positions(2, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(Message(ValidateMesh(m)), "mesh 'target': vertex 2 has a non-finite coordinate (nan)");
  m.positions(2, 1) = -std::numeric_limits<double>::infinity();
  EXPECT_EQ(Message(ValidateMesh(m)), "mesh 'target': vertex 2 has a non-finite coordinate (-inf)");
}

TEST(Validate, NonFiniteUvNormalAndAttribute) {
  TriMesh a = Square();
  a.uvs(3, 0) = std::numeric_limits<double>::infinity();
  EXPECT_EQ(Message(ValidateMesh(a)), "mesh 'square': uv 3 has a non-finite coordinate (inf)");
  TriMesh b = Square();
  b.normals(1, 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(Message(ValidateMesh(b)),
            "mesh 'square': the normal of vertex 1 has a non-finite component (nan)");
  TriMesh c = Square();
  c.vertex_attributes["weights"](3, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(Message(ValidateMesh(c)),
            "mesh 'square': vertex attribute 'weights' has a non-finite value (nan) at vertex 3, "
            "column 1");
}

TEST(Validate, FaceIndexOutOfRange) {
  TriMesh m = Square();
  m.faces(1, 2) = 99;
  EXPECT_EQ(Message(ValidateMesh(m)),
            "mesh 'square': face 1 has vertex index 99 out of range [0, 4)");
  m.faces(1, 2) = -1;
  EXPECT_EQ(Message(ValidateStructure(m)),
            "mesh 'square': face 1 has vertex index -1 out of range [0, 4)");
}

TEST(Validate, UvFacesInconsistent) {
  TriMesh rows = Square();
  rows.uv_faces.conservativeResize(1, 3);
  EXPECT_EQ(Message(ValidateMesh(rows)),
            "mesh 'square': uv_faces has 1 rows but there are 2 faces");
  TriMesh index = Square();
  index.uv_faces(0, 1) = 4;
  EXPECT_EQ(Message(ValidateMesh(index)),
            "mesh 'square': uv face 0 has uv index 4 out of range [0, 4)");
  TriMesh orphan = Square();
  orphan.uv_faces.resize(0, 3);
  EXPECT_EQ(Message(ValidateMesh(orphan)),
            "mesh 'square': uv_faces has 0 rows but there are 2 faces");
}

TEST(Validate, NormalsSize) {
  TriMesh m = Square();
  m.normals.conservativeResize(3, 3);
  EXPECT_EQ(Message(ValidateMesh(m)), "mesh 'square': normals has 3 rows but there are 4 vertices");
}

TEST(Validate, FaceLabels) {
  TriMesh size = Square();
  size.face_labels = {0};
  EXPECT_EQ(Message(ValidateMesh(size)),
            "mesh 'square': face_labels has 1 entries but there are 2 faces");
  TriMesh range = Square();
  range.face_labels = {0, 2};
  EXPECT_EQ(Message(ValidateMesh(range)), "mesh 'square': face 1 has label 2 out of range [0, 2)");
}

TEST(Validate, VertexAttributes) {
  TriMesh rows = Square();
  rows.vertex_attributes["weights"].conservativeResize(3, 2);
  EXPECT_EQ(Message(ValidateMesh(rows)),
            "mesh 'square': vertex attribute 'weights' has 3 rows but there are 4 vertices");
  TriMesh cols = Square();
  cols.vertex_attributes["empty"] = Eigen::MatrixXd(4, 0);
  EXPECT_EQ(Message(ValidateMesh(cols)), "mesh 'square': vertex attribute 'empty' has no columns");
}

TEST(Validate, DegenerateRepeatedIndex) {
  TriMesh m = Square();
  m.faces.conservativeResize(4, 3);
  m.faces.row(2) << 1, 2, 1;
  m.faces.row(3) << 3, 3, 0;
  m.uv_faces = m.faces;
  m.face_labels = {0, 1, 0, 0};
  EXPECT_EQ(Message(ValidateMesh(m)),
            "mesh 'square': 2 degenerate faces, the first is face 2 (vertex index 1 repeated)");
}

TEST(Validate, DegenerateTinyArea) {
  TriMesh m = Square();
  // Vertex 4 lies 1e-13 off the edge 0-1, a sliver.
  m.positions.conservativeResize(5, 3);
  m.positions.row(4) << 0.5, 1e-13, 0;
  m.normals.conservativeResize(5, 3);
  m.normals.row(4) << 0, 0, 1;
  m.vertex_attributes["weights"].conservativeResize(5, 2);
  m.vertex_attributes["weights"].row(4).setZero();
  m.faces.conservativeResize(3, 3);
  m.faces.row(2) << 0, 1, 4;  // area 0.5 * 1 * 1e-13 = 5e-14 < 1e-12 * 2 (diagonal^2 = 2)
  m.uvs.conservativeResize(5, 2);
  m.uvs.row(4) << 0.5, 0;
  m.uv_faces = m.faces;
  m.face_labels = {0, 1, 1};
  EXPECT_EQ(Message(ValidateMesh(m)),
            "mesh 'square': 1 degenerate face, the first is face 2 (area 5e-14 not above 1e-12 * "
            "bounding-box diagonal^2 = 2e-12)");
  // 1e-11 is a thin but valid triangle.
  m.positions(4, 1) = 1e-11;
  EXPECT_TRUE(ValidateMesh(m).ok());
}

TEST(Validate, SizeLimits) {
  MeshLimits limits;
  limits.max_vertices = 3;
  EXPECT_EQ(Message(ValidateMesh(Square(), limits)),
            "mesh 'square': has 4 vertices, over the limit of 3");
  limits = MeshLimits{};
  limits.max_faces = 1;
  EXPECT_EQ(Message(ValidateMesh(Square(), limits)),
            "mesh 'square': has 2 faces, over the limit of 1");
}

TEST(ValidateSameTopology, MatchesAndMismatches) {
  TriMesh reference = Square("source_reference");
  TriMesh posed = Square("source_deformed");
  posed.positions *= 2.0;  // geometry may differ
  EXPECT_TRUE(ValidateSameTopology(reference, posed).ok());

  TriMesh fewer = posed;
  fewer.positions.conservativeResize(3, 3);
  EXPECT_EQ(Message(ValidateSameTopology(reference, fewer)),
            "mesh 'source_deformed': has 3 vertices but mesh 'source_reference' has 4; their "
            "topologies must match");
  TriMesh one_face = posed;
  one_face.faces.conservativeResize(1, 3);
  EXPECT_EQ(Message(ValidateSameTopology(reference, one_face)),
            "mesh 'source_deformed': has 1 faces but mesh 'source_reference' has 2; their "
            "topologies must match");
  TriMesh flipped = posed;
  flipped.faces.row(1) << 0, 3, 2;
  EXPECT_EQ(Message(ValidateSameTopology(reference, flipped)),
            "mesh 'source_deformed': face 1 is (0, 3, 2) but in mesh 'source_reference' it is "
            "(0, 2, 3); their topologies must match");
}

TEST(ValidateRealData, MakeHumanBaseMeshIsValid) {
  TRYON_REQUIRE_DATA("makehuman/base.obj");
  auto mesh = ReadObj(tryon::testing::DataPath("makehuman/base.obj"));
  ASSERT_TRUE(mesh.ok()) << mesh.status();
  EXPECT_TRUE(ValidateMesh(*mesh).ok()) << ValidateMesh(*mesh);
  MeshLimits limits;
  limits.max_vertices = 19157;
  EXPECT_EQ(Message(ValidateMesh(*mesh, limits)),
            "mesh '" + mesh->name + "': has 19158 vertices, over the limit of 19157");
}

}  // namespace
}  // namespace tryon::mesh
