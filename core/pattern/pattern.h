#pragma once
// A sewing pattern: a set of flat 2D panels, each a triangulated 2D mesh with a semantic label
// (front, back, lfsleeve, ...), and for each panel vertex the garment vertex (and UV wedge) it
// stands for. The pattern and its draped garment share one UV set (the garment's UVs are the
// pattern coordinates), which is how 2D pattern correspondences become 3D vertex markers.

#include <string>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "core/mesh/tri_mesh.h"

namespace tryon::pattern {

using Points2 = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;  // one row a point

struct Panel {
  std::string label;
  Points2 positions;      // pattern coordinates (the garment's UV units: cm for the tees)
  mesh::Triangles faces;  // into positions
  // Per panel vertex: the garment vertex it is (-1 while unknown) and the garment UV index it
  // came from (the chart's UV, or the nearest UV MapPatternToGarment found; -1 while unknown).
  std::vector<int> garment_vertex;
  std::vector<int> garment_uv;

  int num_vertices() const { return static_cast<int>(positions.rows()); }
  int num_faces() const { return static_cast<int>(faces.rows()); }
};

struct Pattern {
  std::string name;  // for error messages
  std::vector<Panel> panels;
  // How panel vertices found their garment vertices: exactly (through the UV wedges, the
  // pattern came from the garment's UV charts) or by the nearest UV within `uv_tolerance`
  // (MapPatternToGarment); `uv_misses` vertices found none and have garment_vertex -1.
  bool exact_uvs = false;
  double uv_tolerance = 0.0;
  int uv_misses = 0;

  // Index of the panel labelled `label`, or -1.
  int FindPanel(const std::string& label) const;
};

// The garment's UV charts (connected components of uv_faces over shared UV indices) are its
// panels. Each chart takes the most frequent face label among its faces (garment.face_labels,
// see vertex_labels.h to make them from per-vertex labels); when several charts get the same
// label the one with the most faces keeps it and the others are named "<label>#2", "#3", ...
// Panel vertices are the chart's UVs in index order, each with its garment vertex (exact).
// INVALID_ARGUMENT (naming the mesh) without UVs or face labels, with indices out of range.
absl::StatusOr<Pattern> PatternFromUvCharts(const mesh::TriMesh& garment);

// A pattern sent as its own 2D mesh(es): pattern coordinates are each mesh's UVs when it has
// them (topology uv_faces), else its positions' x, y (z must be 0 up to 1e-9 of the extent).
// Panels are the connected components of faces with the same face label (label_names), or the
// mesh's name for an unlabelled mesh; repeated labels are renamed as above. garment_vertex
// starts at -1: see MapPatternToGarment.
absl::StatusOr<Pattern> PatternFromMeshes(const std::vector<mesh::TriMesh>& meshes,
                                          const std::string& name = "pattern");

// For a pattern sent separately: each panel vertex takes the garment vertex whose UV is nearest,
// among the UVs of garment faces with the panel's label (panels overlap in UV space, so an
// unrestricted search would cross panels; a garment without face labels searches all UVs).
// A vertex farther than `tolerance` (pattern units) counts as a miss and keeps -1. Sets
// exact_uvs = false, uv_tolerance and uv_misses. INVALID_ARGUMENT when the garment has no UVs.
absl::Status MapPatternToGarment(const mesh::TriMesh& garment, double tolerance, Pattern* pattern);

}  // namespace tryon::pattern
