#pragma once
// Mesh files on the client: OBJ, Draco or glTF binary by extension (.obj, .drc, .glb; a .glb is
// in metres, read and written through core/mesh/gltf_codec.h).

#include <string>

#include "absl/status/statusor.h"
#include "core/mesh/draco_codec.h"
#include "core/mesh/tri_mesh.h"

namespace tryon::client {

absl::StatusOr<mesh::TriMesh> LoadMesh(const std::string& path);
absl::Status SaveMesh(const mesh::TriMesh& mesh, const std::string& path,
                      const mesh::DracoEncodeOptions& options = {});

absl::StatusOr<std::string> ReadFileBytes(const std::string& path);
absl::Status WriteFileBytes(const std::string& path, const std::string& bytes);

// Whether a result can be saved at `path`, checked before a job is sent (so a typo costs no job):
// INVALID_ARGUMENT unless it ends in .obj, .drc or .glb, PERMISSION_DENIED when the folder it would
// be written in (or the nearest one that exists: missing folders are created) is not writable.
absl::Status CheckOutputPath(const std::string& path);

// "out.obj" with index 2 -> "out_2.obj": one file per result when a job returns several.
std::string IndexedPath(const std::string& path, int index);

}  // namespace tryon::client
