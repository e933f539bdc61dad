#include "client/mesh_files.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "core/geometry/mesh_normals.h"
#include "core/mesh/gltf_codec.h"
#include "core/mesh/obj_io.h"

namespace tryon::client {
namespace {

bool IsDraco(const std::string& path) { return absl::EndsWithIgnoreCase(path, ".drc"); }
bool IsObj(const std::string& path) { return absl::EndsWithIgnoreCase(path, ".obj"); }
bool IsGlb(const std::string& path) { return absl::EndsWithIgnoreCase(path, ".glb"); }

}  // namespace

absl::Status CheckOutputPath(const std::string& path) {
  if (!IsObj(path) && !IsDraco(path) && !IsGlb(path)) {
    return absl::InvalidArgumentError(absl::StrCat("cannot write a result to '", path,
                                                   "': give a file ending in .obj, .drc or .glb"));
  }
  std::error_code ec;
  std::filesystem::path folder = std::filesystem::absolute(path, ec).parent_path();
  while (!folder.empty() && !std::filesystem::exists(folder, ec) &&
         folder != folder.parent_path()) {
    folder = folder.parent_path();
  }
  if (!std::filesystem::is_directory(folder, ec) || ::access(folder.c_str(), W_OK) != 0) {
    return absl::PermissionDeniedError(absl::StrCat("cannot write a result to '", path, "': '",
                                                    folder.string(), "' is not a writable folder"));
  }
  return absl::OkStatus();
}

absl::StatusOr<std::string> ReadFileBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open '", path, "'"));
  std::ostringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

absl::Status WriteFileBytes(const std::string& path, const std::string& bytes) {
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  std::error_code ec;
  if (!parent.empty()) std::filesystem::create_directories(parent, ec);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return absl::PermissionDeniedError(absl::StrCat("cannot write '", path, "'"));
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) return absl::DataLossError(absl::StrCat("short write to '", path, "'"));
  return absl::OkStatus();
}

absl::StatusOr<mesh::TriMesh> LoadMesh(const std::string& path) {
  if (IsObj(path)) return mesh::ReadObj(path);
  if (IsDraco(path)) {
    auto bytes = ReadFileBytes(path);
    if (!bytes.ok()) return bytes.status();
    return mesh::DecodeDraco(*bytes, path);
  }
  if (IsGlb(path)) {
    auto bytes = ReadFileBytes(path);
    if (!bytes.ok()) return bytes.status();
    return mesh::DecodeGlb(*bytes, path);
  }
  return absl::InvalidArgumentError(
      absl::StrCat("'", path, "': unknown mesh format (use a .obj, .drc or .glb file)"));
}

absl::Status SaveMesh(const mesh::TriMesh& mesh, const std::string& path,
                      const mesh::DracoEncodeOptions& options) {
  if (IsObj(path)) return WriteFileBytes(path, mesh::FormatObj(mesh));
  if (IsDraco(path)) {
    auto bytes = mesh::EncodeDraco(mesh, options);
    if (!bytes.ok()) return bytes.status();
    return WriteFileBytes(path, *bytes);
  }
  if (IsGlb(path)) {
    mesh::TriMesh shaded = mesh;
    if (!shaded.has_normals()) shaded.normals = geometry::VertexNormals(mesh.positions, mesh.faces);
    auto bytes = mesh::EncodeGlb(shaded);
    if (!bytes.ok()) return bytes.status();
    return WriteFileBytes(path, *bytes);
  }
  return absl::InvalidArgumentError(
      absl::StrCat("'", path, "': unknown mesh format (use a .obj, .drc or .glb file)"));
}

std::string IndexedPath(const std::string& path, int index) {
  const std::filesystem::path p(path);
  return (p.parent_path() / absl::StrCat(p.stem().string(), "_", index, p.extension().string()))
      .string();
}

}  // namespace tryon::client
