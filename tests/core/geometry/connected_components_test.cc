#include "core/geometry/connected_components.h"

#include <gtest/gtest.h>

#include "core/geometry/primitives.h"
#include "core/geometry/vertex_adjacency.h"

namespace tryon::geometry {
namespace {

TEST(ConnectedComponentsTest, SeparatesPiecesAndIsolatedVertices) {
  // Vertices 0-2 and 4-6 form two triangles, 3 and 7 are isolated; 8 joins the second piece.
  mesh::Triangles faces(3, 3);
  faces << 4, 5, 6, 0, 1, 2, 6, 5, 8;
  const Components components = ConnectedComponents(9, faces);
  EXPECT_EQ(components.count, 4);
  // Numbered by each component's lowest vertex: {0,1,2}=0, {3}=1, {4,5,6,8}=2, {7}=3.
  EXPECT_EQ(components.vertex_component, (std::vector<int>{0, 0, 0, 1, 2, 2, 2, 3, 2}));
}

TEST(ConnectedComponentsTest, ClosedAndOpenPrimitivesAreOneComponent) {
  const mesh::TriMesh sphere = MakeSubdividedIcosphere(2, 1.0);
  EXPECT_EQ(ConnectedComponents(sphere.num_vertices(), sphere.faces).count, 1);
  const mesh::TriMesh tube = MakeTube(16, 5, 1.0, 2.0);
  EXPECT_EQ(ConnectedComponents(tube.num_vertices(), tube.faces).count, 1);
}

TEST(ConnectedComponentsTest, IgnoresOutOfRangeFacesAndHandlesEmptyInput) {
  mesh::Triangles faces(2, 3);
  faces << 0, 1, 7, 1, 2, 3;
  const Components components = ConnectedComponents(4, faces);
  EXPECT_EQ(components.count, 2);  // {0} alone (its face is invalid), {1,2,3}
  EXPECT_EQ(components.vertex_component, (std::vector<int>{0, 1, 1, 1}));
  EXPECT_EQ(ConnectedComponents(0, mesh::Triangles()).count, 0);
}

TEST(ConnectedComponentsTest, UnionChainsInAnyFaceOrder) {
  // A strip whose faces arrive in reverse order still merges into one component.
  const int n = 50;
  mesh::Triangles faces(n, 3);
  for (int f = 0; f < n; ++f) faces.row(n - 1 - f) << f, f + 1, f + 2;
  const Components components = ConnectedComponents(n + 2, faces);
  EXPECT_EQ(components.count, 1);
}

TEST(ConnectedComponentsTest, VertexAdjacencyOfGridHasBorder) {
  const mesh::TriMesh grid = MakeGrid(3, 2, 3.0, 2.0);  // 4 x 3 vertices
  const VertexAdjacency adjacency = BuildVertexAdjacency(grid.num_vertices(), grid.faces);
  ASSERT_EQ(adjacency.num_vertices(), 12);
  // Corner 0 touches 1 (right), 4 (up) and 5 (the diagonal of its quad).
  EXPECT_EQ(std::vector<int>(adjacency.neighbors.begin() + adjacency.offsets[0],
                             adjacency.neighbors.begin() + adjacency.offsets[1]),
            (std::vector<int>{1, 4, 5}));
  // Interior vertex 5 of a one-diagonal grid has 6 neighbours and is not on the border.
  EXPECT_EQ(adjacency.degree(5), 6);
  EXPECT_FALSE(adjacency.on_boundary[5]);
  EXPECT_TRUE(adjacency.on_boundary[0]);
  EXPECT_TRUE(adjacency.on_boundary[1]);
  // Border neighbours of corner 0 are 1 and 4 only (the diagonal is interior).
  EXPECT_EQ(std::vector<int>(adjacency.boundary_neighbors.begin() + adjacency.boundary_offsets[0],
                             adjacency.boundary_neighbors.begin() + adjacency.boundary_offsets[1]),
            (std::vector<int>{1, 4}));
}

// Rings on the 4 x 3 grid (vertex x + 4 y): corner 0, then its ring {1, 4, 5} in adjacency
// order, then the next ring.
TEST(ConnectedComponentsTest, GrowByRingsReachesRingAfterRing) {
  const mesh::TriMesh grid = MakeGrid(3, 2, 3.0, 2.0);
  const VertexAdjacency adjacency = BuildVertexAdjacency(grid.num_vertices(), grid.faces);
  std::vector<uint8_t> flags(12, 0);
  flags[0] = 1;
  EXPECT_EQ(GrowByRings(adjacency, 0, flags), (std::vector<int>{0}));
  EXPECT_EQ(GrowByRings(adjacency, 1, flags), (std::vector<int>{0, 1, 4, 5}));
  const std::vector<int> two = GrowByRings(adjacency, 1, flags);  // one more ring
  EXPECT_EQ(std::vector<int>(two.begin(), two.begin() + 4), (std::vector<int>{0, 1, 4, 5}));
  EXPECT_EQ(two.size(), 9u);  // all but the column x = 3
  EXPECT_EQ(flags[3] + flags[7] + flags[11], 0);
}

// Flagged 0, 2, 3 and 11: 2 and 3 share an edge, 0 and 11 stand alone.
TEST(ConnectedComponentsTest, FlaggedGroupsJoinFlaggedNeighboursOnly) {
  const mesh::TriMesh grid = MakeGrid(3, 2, 3.0, 2.0);
  const VertexAdjacency adjacency = BuildVertexAdjacency(grid.num_vertices(), grid.faces);
  std::vector<uint8_t> flags(12, 0);
  for (int v : {0, 2, 3, 11}) flags[v] = 1;
  EXPECT_EQ(FlaggedGroups(adjacency, flags), (std::vector<std::vector<int>>{{0}, {2, 3}, {11}}));
  EXPECT_TRUE(FlaggedGroups(adjacency, std::vector<uint8_t>(12, 0)).empty());
}

TEST(ConnectedComponentsTest, VertexAdjacencyOfIcosphereIsClosed) {
  const mesh::TriMesh sphere = MakeSubdividedIcosphere(2, 1.0);
  const VertexAdjacency adjacency = BuildVertexAdjacency(sphere.num_vertices(), sphere.faces);
  int valence5 = 0;
  for (int v = 0; v < sphere.num_vertices(); ++v) {
    EXPECT_FALSE(adjacency.on_boundary[v]);
    EXPECT_TRUE(adjacency.degree(v) == 5 || adjacency.degree(v) == 6);
    valence5 += adjacency.degree(v) == 5;
  }
  EXPECT_EQ(valence5, 12);  // the icosahedron's original vertices
  EXPECT_TRUE(adjacency.boundary_neighbors.empty());
}

}  // namespace
}  // namespace tryon::geometry
