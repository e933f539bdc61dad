#pragma once
// Wavefront OBJ reading and writing. v/vt/vn/f are read; quads and polygons are fan-triangulated;
// `g` and `o` groups become per-face labels. Negative (relative) indices are accepted.
//
// Reading, in detail:
// - `f` corners may be v, v/vt, v//vn or v/vt/vn; a polygon (v0 v1 ... vn) becomes the fan
//   (v0 v1 v2) (v0 v2 v3) ... An index must refer to an element defined on an earlier line.
// - UVs are per wedge (uvs keeps every `vt`, in file order). Either all faces give `vt` or none.
// - Normals: `vn` given per corner become per-vertex normals (each vertex's first), but only if
//   every vertex some face uses gets one; vertices no face uses get (0, 0, 0).
// - Labels: label_names are the group names in the order their `g`/`o` lines first appear
//   (`g` without a name is "default"; a repeated name continues its group; the whole rest of
//   the line is the name). Faces before the first group are labelled "default". A file without
//   `g`/`o` lines has no labels.
// - mtllib, usemtl, s, l, p, comments (also after a statement) and other OBJ statements are
//   ignored; an unknown statement with a printable keyword is ignored too, a binary one is an
//   error. A `v` may carry w or colours after x y z (ignored); `vt u` means v = 0.
// - Errors are INVALID_ARGUMENT "mesh '<name>': line N: ..." and stop the parse.
//
// Writing: every double in its shortest round-trip form, so ParseObj(FormatObj(m)) gives back
// positions, faces, uvs, uv_faces, label_names and face_labels exactly, and normals too except
// for vertices no face uses (zero). Label names must be non-empty, single-line, without '#' or
// surrounding blanks, and distinct.
// When faces do not use the labels in index order, `g` lines declaring all labels in order come
// first. vertex_attributes and metadata are not written (OBJ has no place for them).

#include <string>
#include <string_view>

#include "absl/status/statusor.h"
#include "core/mesh/tri_mesh.h"

namespace tryon::mesh {

// Parses OBJ text. `name` is the mesh's name in errors. Malformed input gives INVALID_ARGUMENT
// with the line number; never a crash. Vertex order is kept exactly as in the file.
absl::StatusOr<TriMesh> ParseObj(std::string_view text, std::string name);

// Reads an OBJ file (NOT_FOUND when it does not exist, PERMISSION_DENIED, INTERNAL for other
// I/O errors); the mesh is named after the path.
absl::StatusOr<TriMesh> ReadObj(const std::string& path);

// Formats a mesh as OBJ: v (+vt) (+vn, one per vertex) and f with groups; full double precision
// round-trips. Parts whose sizes disagree with the mesh (see ValidateStructure) are left out.
std::string FormatObj(const TriMesh& mesh);

// Writes FormatObj(mesh) to `path`: INVALID_ARGUMENT if ValidateStructure fails, NOT_FOUND
// when the directory does not exist, PERMISSION_DENIED, or INTERNAL for other I/O errors.
absl::Status WriteObj(const TriMesh& mesh, const std::string& path);

}  // namespace tryon::mesh
