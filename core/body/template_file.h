#pragma once
// tryon's own body-template file: ONE Draco file (mesh/draco_codec.h, sequential, lossless)
// holding everything a BodyTemplate has (MakeHuman body: 1.65 MB, mostly the V x 9 weights).
//
// Layout:
//   mesh                 positions (mm), faces, per-wedge UVs, normals: as EncodeDraco keeps them
//   vertex attributes    "skin_bones"   V x K  bone index per influence (-1 = padding)
//                        "skin_weights" V x K  weight per influence (0 = padding)
//                        "original_vertex_index" V x 1 (only when the template has one)
//                        (the mesh's own vertex attributes travel too, under their names)
//   metadata             "units" = "mm"
//                        "tryon.body.format" = "tryon-body-template", "tryon.body.version" = "1"
//                        "tryon.body.skeleton" = the skeleton as JSON (below)
//                        "tryon.body.meta.<key>" = each BodyTemplate::metadata entry
//                        (the mesh's own metadata travels too)
//   skeleton JSON        {"bones": [{"name", "parent" (index, -1 = root), "head": [x,y,z],
//                          "tail": [x,y,z], "head_joint", "tail_joint" (joint index or -1),
//                          "roll", "plane": [j0, j1, j2] (optional)}, ... in bone order],
//                         "joints": [{"name", "vertices": [...], "offset": [x,y,z],
//                          "position": [x,y,z]}, ...]}
//                        numbers in shortest round-trip form, so the skeleton comes back exactly.
// Precision: Draco stores float32, so positions, uvs and normals come back rounded to float32;
// bone and vertex indices are exact (integers below 2^24); weights come back rounded to float32
// and are then renormalised in double so each vertex sums to 1 again (each weight within 1e-7 of
// the original).

#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/body/makehuman_template.h"

namespace tryon::body {

// INVALID_ARGUMENT when ValidateBodyTemplate fails or a mesh vertex attribute or metadata key
// collides with the names above.
absl::StatusOr<std::string> EncodeTemplate(const BodyTemplate& body);

// Decodes EncodeTemplate's bytes, or any Draco mesh carrying the same attributes and metadata (a
// template sent with a request; "tryon.body.format"/"version" may then be absent, but must be right
// when present). `name` names the template's mesh and its errors. INVALID_ARGUMENT naming the
// template and what is missing or wrong, in this order: "template 'x': has no skeleton" (or a
// malformed one), "... has no skin weights", "... has no units (expected 'mm')", "... units are
// 'cm', expected 'mm'", a bone index out of range, weights not summing to 1 (within 1e-4), a joint
// vertex out of range; Draco errors are passed on. original_vertex_index is optional (empty when
// absent).
absl::StatusOr<BodyTemplate> DecodeTemplate(std::string_view bytes, std::string name);

// EncodeTemplate to a file: NOT_FOUND when the directory does not exist, PERMISSION_DENIED, or
// INTERNAL for other I/O errors.
absl::Status WriteTemplateFile(const BodyTemplate& body, const std::string& path);

// Reads and decodes a template file (named after the path): NOT_FOUND when it does not exist.
absl::StatusOr<BodyTemplate> ReadTemplateFile(const std::string& path);

}  // namespace tryon::body
