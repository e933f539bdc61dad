// ParseObj (core/mesh/obj_io.h) on arbitrary text: the CLI reads every .obj a user names with it.
// A parsed mesh must pass ValidateStructure, and FormatObj then ParseObj must give back positions,
// faces, uvs, uv_faces, labels exactly and the normals of every vertex a face uses (obj_io.h).
#include <cstdint>
#include <string>
#include <vector>

#include "core/mesh/obj_io.h"
#include "core/mesh/validate.h"
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace tryon;
  auto parsed = mesh::ParseObj(fuzz::AsText(data, size), "fuzz");
  if (!parsed.ok()) {
    fuzz::CheckRejection(parsed.status());
    return 0;
  }
  const mesh::TriMesh& m = *parsed;
  const absl::Status structure = mesh::ValidateStructure(m);
  FUZZ_CHECK(structure.ok(), structure.ToString());
  (void)mesh::ValidateMesh(m);

  const std::string text = mesh::FormatObj(m);
  auto again = mesh::ParseObj(text, "again");
  FUZZ_CHECK(again.ok(), again.status().ToString() + "\n" + text);
  FUZZ_CHECK(fuzz::SameMatrix(m.positions, again->positions), "positions changed");
  FUZZ_CHECK(fuzz::SameMatrix(m.faces, again->faces), "faces changed");
  FUZZ_CHECK(fuzz::SameMatrix(m.uvs, again->uvs), "uvs changed");
  FUZZ_CHECK(fuzz::SameMatrix(m.uv_faces, again->uv_faces), "uv_faces changed");
  FUZZ_CHECK(m.face_labels == again->face_labels, "face_labels changed");
  FUZZ_CHECK(m.label_names == again->label_names, "label_names changed");
  FUZZ_CHECK(m.has_normals() == again->has_normals(), "normals appeared or vanished");
  if (m.has_normals()) {
    std::vector<char> used(m.num_vertices(), 0);
    for (int f = 0; f < m.num_faces(); ++f) {
      for (int k = 0; k < 3; ++k) used[m.faces(f, k)] = 1;
    }
    for (int v = 0; v < m.num_vertices(); ++v) {
      if (!used[v]) continue;
      FUZZ_CHECK(fuzz::SameMatrix(m.normals.row(v), again->normals.row(v)),
                 "normal of vertex " + std::to_string(v) + " changed");
    }
  }
  return 0;
}
