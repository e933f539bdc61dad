#ifndef TRYON_CORE_MESH_GLTF_CODEC_H_
#define TRYON_CORE_MESH_GLTF_CODEC_H_

// glTF 2.0 binary (.glb) results and inputs, through Draco's own glTF encoder and decoder (Debian's
// libdraco is built with its transcoder): the web's format for 3D, which three.js' GLTFLoader
// (with its DRACOLoader) shows as is.
//
// What a .glb from tryon holds (docs/API.md, "glTF results"):
//   - one mesh, positions in metres (glTF's unit; tryon's meshes are in millimetres), normals when
//     the mesh has them, the UVs as TEXCOORD_0;
//   - one primitive per face label (a garment's panels: front, back, lfsleeve, ...), each with a
//     material named after its label and a colour of its own, so a viewer shows the panels apart;
//   - Draco-compressed (KHR_draco_mesh_compression) by default, plain accessors on request;
//   - vertex order: a glTF vertex carries one UV and one label, so a vertex on a UV seam or a
//     panel border is split, and Draco's encoder orders the glTF vertices as the triangles first
//     use them (and its compression reorders them again). Each glTF vertex therefore carries
//     _VERTEX_ID (a glTF application-specific attribute, float; round it: Draco quantizes it to
//     a quarter step): the index of its vertex in the mesh, so a shop can map its own per-vertex
//     data onto the result.

#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "core/mesh/tri_mesh.h"

namespace tryon::mesh {

struct GlbOptions {
  bool draco = true;  // KHR_draco_mesh_compression; false writes plain accessors
  // Draco position quantization (bits over the mesh's extent): 14 bits keep 0.1 mm on a body.
  int position_quantization_bits = 14;
};

// A skeleton bound to the mesh, written as a glTF skin so a viewer can pose the mesh: one joint
// node per bone (at the bone's head, parent-relative, unrotated), inverse bind matrices for the
// mesh as it is (its rest pose), and per vertex up to four (joint, weight) pairs.
struct GlbSkin {
  std::vector<std::string> joint_names;
  std::vector<int> parents;            // per joint: its parent joint, -1 for a root
  std::vector<Eigen::Vector3d> heads;  // per joint: where it is, mm, in the mesh's frame
  // Per vertex: joint indices (-1 = unused) and weights (normalised when written).
  Eigen::Matrix<int32_t, Eigen::Dynamic, 4, Eigen::RowMajor> joints;
  Eigen::Matrix<double, Eigen::Dynamic, 4, Eigen::RowMajor> weights;
};

// `skin`: the mesh's skeleton (null: none). `beside`: another mesh shown with it as a node of its
// own, one primitive in a skin-coloured material, no labels (the body a garment was fitted to).
// INVALID_ARGUMENT for a mesh that cannot be written (no faces, bad indices, non-finite
// positions) or a skin that does not fit it; INTERNAL when Draco's encoder fails.
absl::StatusOr<std::string> EncodeGlb(const TriMesh& mesh, const GlbOptions& options = {},
                                      const GlbSkin* skin = nullptr,
                                      const TriMesh* beside = nullptr);

// The .glb with `extras_json` (a JSON object: quality figures, stage timings, warnings) set as
// the asset's top-level "extras" (glTF 2.0 §5.1: any glTF property may carry extras), its JSON
// chunk rewritten and padded, the binary chunk kept byte for byte.
absl::StatusOr<std::string> WithGlbExtras(std::string_view glb, std::string_view extras_json);

// A .glb (or .gltf with embedded buffers) as a tryon mesh: every primitive of every mesh joined,
// positions back in millimetres, UVs, and the primitives' materials as face labels; glTF's split
// vertices are welded by position (Draco's glTF decoder does not read _VERTEX_ID). Named `name`
// in errors. INVALID_ARGUMENT for bytes that are not glTF or hold no triangles.
absl::StatusOr<TriMesh> DecodeGlb(std::string_view bytes, const std::string& name);

// Whether `bytes` start like a binary glTF ("glTF" magic).
bool LooksLikeGlb(std::string_view bytes);

}  // namespace tryon::mesh

#endif  // TRYON_CORE_MESH_GLTF_CODEC_H_
