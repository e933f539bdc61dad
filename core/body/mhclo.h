#pragma once
// MakeHuman `.mhclo` clothes bindings and their refit onto a body.
//
// A `.mhclo` file (CC0 assets, hm08 base mesh) binds each vertex of a garment OBJ to three vertices
// of MakeHuman's base.obj (ALL 19,158 vertices, helper geometry included: the suits bind to the
// `helper-tights` layer, not to the skin) with weights and an offset:
//   garment[g] = sum_k w_k body[i_k] + (dx sx, dy sy, dz sz)
// where the per-axis scales come from the body itself, `x_scale a b s`: sx = |body[a].x -
// body[b].x| / s (likewise y, z). s and the offsets are in base.obj's decimetres; since the scale
// is a ratio of body lengths over s, the refit comes out in the BODY's units whatever they are
// (a body in mm gives a garment in mm), so nothing needs converting.
//
// Format read here: `key value...` header lines (x_scale/y_scale/z_scale, obj_file, name, z_depth;
// others ignored), `verts 0` starting the binding block, one line per garment vertex in OBJ order,
// either `i0 i1 i2 w0 w1 w2 dx dy dz` or a lone `i0` (weight 1, no offset), then optionally
// `delete_verts` followed by indices and `a - b` ranges (base vertices the garment hides). `#`
// starts a comment. Every error is INVALID_ARGUMENT "mhclo '<name>': line N: ...".

#include <array>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "core/mesh/tri_mesh.h"

namespace tryon::body {

struct MhcloScale {
  int vertex_a = -1;  // base.obj vertex indices
  int vertex_b = -1;
  double reference = 1.0;  // s: the extent |a - b| along the axis on the base body (dm)
  bool present() const { return vertex_a >= 0; }
};

struct MhcloVertexBinding {
  std::array<int, 3> vertices = {0, 0, 0};
  Eigen::Vector3d weights = Eigen::Vector3d(1, 0, 0);
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  // dm, scaled per axis by the body
};

struct MhcloBinding {
  std::string name;
  std::string obj_file;                      // relative to the .mhclo's folder
  std::array<MhcloScale, 3> scales;          // x, y, z; an absent axis scales by 1
  std::vector<MhcloVertexBinding> vertices;  // one per garment vertex, in OBJ order
  std::vector<int> delete_vertices;          // base.obj vertices hidden by the garment
  int max_body_vertex() const;               // largest base index used (-1 when empty)
};

// Parses `.mhclo` text. `name` names the binding in errors.
absl::StatusOr<MhcloBinding> ParseMhclo(std::string_view text, std::string name);

// Refits the binding onto `body` (positions indexed like base.obj, any units). INVALID_ARGUMENT
// when an index is out of range for body or a scale's reference extent is zero.
absl::StatusOr<mesh::Positions> RefitMhclo(const MhcloBinding& binding,
                                           const mesh::Positions& body);

struct MhcloGarment {
  MhcloBinding binding;
  // The OBJ as stored (faces, uvs, groups). Its positions are the file's (decimetres, about
  // +8.17 dm above base.obj): use RefitMhclo for positions on a body.
  mesh::TriMesh mesh;
};

// Reads `path` (.mhclo) and the OBJ it names; INVALID_ARGUMENT when their vertex counts differ.
absl::StatusOr<MhcloGarment> ReadMhcloGarment(const std::string& path);

}  // namespace tryon::body
