#pragma once
// BodyTemplate (mesh + skeleton + skin weights) and its loader from MakeHuman's CC0 data files.
//
// LoadMakeHumanTemplate(dir) reads, from `dir`:
// - base.obj (decimetres, Y up): only the faces of the group `body` are kept (13,378 quads ->
//   26,756 triangles, fan-triangulated by ReadObj) with their per-wedge UVs; the vertices these
//   faces use (13,380) are renumbered compactly in base.obj order, and scaled by 100 to
//   millimetres. `original_vertex_index[v]` is the base.obj index of body vertex v, so morph
//   targets written in base.obj indices (morph_target.h) can be applied to the template.
// - default.mhskel (JSON): "bones" name -> {head, tail, parent, rotation_plane, roll?, ...} where
//   head/tail name a joint (or give a position [x, y, z] in decimetres), "joints" name -> list of
//   base.obj vertex indices (the joint is their MEAN), "planes" name -> three joint names.
//   Joint vertex lists are remapped to body indices. MakeHuman places most joints on the small
//   `joint-*` helper cubes, not on the skin: a joint whose vertices are ALL outside the body group
//   becomes a FIXED joint at the mean of their original base.obj positions (so UpdateJoints leaves
//   it where MakeHuman put it for the base body); with the shipped data 236 of the 326 joints are
//   fixed this way (elbows, wrists, knees, fingers, ...) and 90 follow the skin. A joint with only
//   some vertices outside keeps its body vertices and an offset reproducing the MakeHuman mean.
// - default_weights.mhw (JSON): "weights" bone -> [[vertex, weight], ...] in base.obj indices;
//   remapped, non-body vertices dropped, each vertex's weights normalised to sum 1 (they run
//   0.954..1.063 as shipped).
// Errors: a missing file NOT_FOUND; malformed JSON, an unknown bone or joint name, an index out of
// range of base.obj, no `body` group, or a body vertex left without any weight INVALID_ARGUMENT.

#include <map>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/body/skeleton.h"
#include "core/body/skinning.h"
#include "core/mesh/tri_mesh.h"

namespace tryon::body {

struct BodyTemplate {
  mesh::TriMesh mesh;   // millimetres, Y up; the name is used in every error message
  Skeleton skeleton;    // joints defined on mesh's vertices
  SkinWeights weights;  // one row per mesh vertex, bone indices in skeleton.bones() order
  // mesh vertex -> vertex of the source model (base.obj), or empty when there is no source model.
  std::vector<int> original_vertex_index;
  // Free-form description: "source", "license", "source_vertices", "fixed_joints", ...
  std::map<std::string, std::string> metadata;
};

// Consistency of a template: the mesh's structure (ValidateStructure), every joint vertex in
// range, weights with one row per vertex and sums within `sum_tolerance` of 1,
// original_vertex_index empty or one non-negative entry per vertex. INVALID_ARGUMENT
// "template '<mesh name>': ..." otherwise.
absl::Status ValidateBodyTemplate(const BodyTemplate& body, double sum_tolerance = 1e-6);

// Loads the MakeHuman base body from `makehuman_dir` (see above).
absl::StatusOr<BodyTemplate> LoadMakeHumanTemplate(const std::string& makehuman_dir);

// The template's mesh with each vertex v at row original_vertex_index[v] of `source` (positions
// of the whole source model, e.g. base.obj morphed or posed in its own vertex order), named
// `name`. The caller guarantees original_vertex_index is set and in range of `source`.
mesh::TriMesh TemplateAtSourcePositions(const BodyTemplate& body, const mesh::Positions& source,
                                        std::string name);

}  // namespace tryon::body
