// DecodeDraco (core/mesh/draco_codec.h) on arbitrary bytes: what the server does with every mesh a
// request sends inline or as an asset. Beyond "no crash, no sanitizer report", a decoded mesh must
// pass ValidateStructure (the jobs index faces into it), and re-encoding it (lossless, sequential)
// then decoding again must give it back (float32 values, everything in order: the documented
// round trip).
#include <cstdint>
#include <string>

#include "core/mesh/draco_codec.h"
#include "core/mesh/validate.h"
#include "tests/fuzz/fuzz_common.h"

namespace tryon::fuzz {
namespace {

template <typename A, typename B>
bool SameAsFloat(const A& a, const B& b) {
  return SameMatrix(a.template cast<float>(), b.template cast<float>());
}

void CheckRoundTrip(const mesh::TriMesh& m) {
  auto bytes = mesh::EncodeDraco(m);
  if (!bytes.ok()) {
    CheckRejection(bytes.status());  // e.g. a metadata key too long for tryon's prefix
    return;
  }
  auto again = mesh::DecodeDraco(*bytes, m.name);
  FUZZ_CHECK(again.ok(), again.status().ToString());
  FUZZ_CHECK(SameAsFloat(m.positions, again->positions), "positions changed");
  FUZZ_CHECK(SameMatrix(m.faces, again->faces), "faces changed");
  FUZZ_CHECK(SameAsFloat(m.uvs, again->uvs), "uvs changed");
  FUZZ_CHECK(SameMatrix(m.uv_faces, again->uv_faces), "uv_faces changed");
  FUZZ_CHECK(SameAsFloat(m.normals, again->normals), "normals changed");
  FUZZ_CHECK(m.face_labels == again->face_labels, "face_labels changed");
  FUZZ_CHECK(m.label_names == again->label_names, "label_names changed");
  FUZZ_CHECK(m.metadata == again->metadata, "metadata changed");
  FUZZ_CHECK(m.vertex_attributes.size() == again->vertex_attributes.size(),
             "vertex attributes added or lost");
  for (const auto& [name, values] : m.vertex_attributes) {
    auto it = again->vertex_attributes.find(name);
    FUZZ_CHECK(it != again->vertex_attributes.end(), "vertex attribute '" + name + "' lost");
    FUZZ_CHECK(SameAsFloat(values, it->second), "vertex attribute '" + name + "' changed");
  }
}

}  // namespace
}  // namespace tryon::fuzz

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace tryon;
  auto decoded = mesh::DecodeDraco(fuzz::AsText(data, size), "fuzz");
  if (!decoded.ok()) {
    fuzz::CheckRejection(decoded.status());
    return 0;
  }
  const absl::Status structure = mesh::ValidateStructure(*decoded);
  FUZZ_CHECK(structure.ok(), structure.ToString());
  (void)mesh::ValidateMesh(*decoded);  // what a job runs next
  fuzz::CheckRoundTrip(*decoded);
  return 0;
}
