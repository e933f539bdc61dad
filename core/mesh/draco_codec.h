#pragma once
// Draco encode/decode that keeps tryon's vertex order and data.
//
// Draco's faces index *points* (one point = one combination of attribute values), and its
// Edgebreaker coder reorders them. We therefore store, per point, a generic attribute holding the
// tryon vertex index, plus the vertex count in metadata, and rebuild vertices, per-wedge UVs and
// per-vertex attributes from it on decode. In sequential files point v is also vertex v, so
// decoders that ignore the vertex ids (three.js, draco3d) read the vertices in order too. Face
// labels, label names, attribute names and string metadata travel in Draco geometry metadata. Files
// from elsewhere (no vertex-id attribute) decode with one vertex per Draco point.
//
// What a round trip keeps (EncodeDraco then DecodeDraco):
// - Precision: Draco stores float32. Lossless (bits = 0) positions, uvs, normals and vertex
//   attributes come back exactly equal to the input rounded to float32, not to the double.
//   With quantization, positions (uvs) are off by at most half a step, step = the largest side
//   of their bounding box / (2^bits - 1); normals use Draco's octahedral coding. Vertex
//   attributes are never quantized. Integers (faces, uv rows, labels) are exact.
// - Sequential (the default): everything in order: vertices, faces, each face's corner order,
//   uv rows (uvs and uv_faces exactly), labels, vertices and uvs no face uses. Read by any Draco
//   decoder, point v is vertex v for every vertex and face f is face f (see the layout).
// - Edgebreaker: vertices keep their order and values (the vertex ids); uv rows, label names,
//   attributes and metadata are kept; but the faces come back in Edgebreaker's traversal order
//   and each face's corners may be rotated (orientation is kept): the same set of faces, each
//   with its own uv rows and label (those travel per point), in another order. Two meshes with
//   identical faces get the same order. Edgebreaker would silently drop vertices no face uses
//   and faces that repeat a vertex: EncodeDraco refuses such meshes (INVALID_ARGUMENT) unless
//   `sequential` is set.
// - Quantization or coincident vertices never merge vertices (the ids keep them apart).
//
// Layout written (readable by any Draco decoder; attribute metadata "tryon.role" marks ours):
//   points   = first one per vertex, point v = vertex v, holding the uv row and label of the first
//              face corner that meets the vertex (none for a vertex no face uses); then the other
//              distinct (vertex, uv row, label) combinations (UV seams, label borders) in the
//              order the faces meet them. Sequential coding keeps this numbering, Edgebreaker
//              renumbers the points in its traversal order
//   POSITION float32 x3; TEX_COORD float32 x2 (if uvs); NORMAL float32 x3 (if normals)
//   GENERIC int32 role "vertex_id" (the tryon vertex of each point), role "uv_id" (its uv row,
//              -1 for points of unused vertices), role "face_label" (the label of the faces the
//              point belongs to; a point never straddles two labels)
//   GENERIC float32 role "attribute" per named vertex attribute, entries "name", "tryon.column"
//              and "tryon.columns"; attributes wider than 64 columns span several of these
//   geometry metadata: "tryon.version" (1), "tryon.num_vertices", "tryon.num_faces",
//              "tryon.num_uvs", "tryon.unused_uvs" (uvs no face uses, float32 values stored as
//              doubles), "tryon.label_names" ('\0'-terminated names), "meta.<key>" = each metadata
//              value, "tryon.empty_metadata_keys" (keys whose value is empty: Draco cannot store
//              those)
// Limits: metadata keys up to 250 bytes; no NUL in label names or metadata keys; vertex
// attribute names non-empty.
//
// Files from elsewhere: POSITION per point, TEX_COORD -> uvs with uv_faces = faces, NORMAL ->
// normals, any other attribute -> vertex_attributes named by its "name" metadata or its type in
// lower case ("color", "generic"), "meta.*" geometry metadata -> metadata.

#include <memory>
#include <string>
#include <string_view>

#include "absl/status/statusor.h"
#include "core/mesh/tri_mesh.h"

namespace tryon::mesh {

struct DracoEncodeOptions {
  // 0 = lossless (float32 attributes, the default for inputs); otherwise quantization bits
  // (1..30 accepted, 8..30 sensible). INVALID_ARGUMENT outside [0, 30].
  int position_quantization_bits = 0;
  int uv_quantization_bits = 0;
  int normal_quantization_bits = 0;
  // Draco speed 0..10 (10 = fastest). Sequential coding keeps the point and face order;
  // Edgebreaker compresses better (base.obj: 466 kB instead of 686 kB lossless) and keeps the
  // vertices thanks to the vertex-id attribute, but reorders faces (see above).
  int speed = 5;
  bool sequential = true;
  // false: attribute values are stored as they are, without Draco's prediction and entropy
  // coding (its "use_built_in_attribute_compression" off): at 100k lossless triangles ~30% less
  // encode time (8 instead of 11 ms) and ~20% faster decode for ~15% more bytes (1.87 instead of
  // 1.62 MB). Any Draco decoder reads it. Meant for lossless output that must leave fast; with
  // quantization it would keep the quantized integers unpacked, so keep it true there.
  bool compress_attributes = true;
};

// INVALID_ARGUMENT for a mesh failing ValidateStructure, without faces, beyond the limits above,
// or (Edgebreaker) with unused vertices or faces repeating a vertex.
absl::StatusOr<std::string> EncodeDraco(const TriMesh& mesh,
                                        const DracoEncodeOptions& options = {});

// EncodeDraco split in two for a mesh known but for its positions ahead of time (a transfer's
// result: the target with the solved positions and no normals). Create lays out everything else
// while the job still solves; Encode then writes the positions and runs Draco's coder: the same
// bytes as EncodeDraco(mesh, options). One Encode per encoder.
class DracoResultEncoder {
 public:
  // `topology`: the mesh as the result will be, positions aside. Fails as EncodeDraco would.
  static absl::StatusOr<std::unique_ptr<DracoResultEncoder>> Create(
      const TriMesh& topology, const DracoEncodeOptions& options = {});
  ~DracoResultEncoder();

  // Whether `mesh` is the topology but for its positions (faces, uvs, labels, normals, vertex
  // attributes, metadata all equal) and this encoder is unused.
  bool Matches(const TriMesh& mesh) const;
  // INVALID_ARGUMENT unless Matches(mesh).
  absl::StatusOr<std::string> Encode(const TriMesh& mesh);

 private:
  struct Impl;
  explicit DracoResultEncoder(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// Decodes Draco bytes; `name` names the mesh (and its errors). Corrupt or truncated input, a point
// cloud or a mesh without faces, and a tryon file whose vertex ids are out of range or miss a
// vertex, or whose face count disagrees with its metadata -> INVALID_ARGUMENT, never a crash.
absl::StatusOr<TriMesh> DecodeDraco(std::string_view bytes, std::string name);

}  // namespace tryon::mesh
