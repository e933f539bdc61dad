// DecodeGlb (core/mesh/gltf_codec.h) on arbitrary bytes: the CLI loads a .glb a user names with it
// (client/mesh_files.cc), through Draco's glTF decoder (Debian's libdraco, not instrumented:
// ASan sees its heap use, not its out-of-bounds reads, and coverage stops at its boundary). A
// decoded mesh must pass ValidateStructure. WithGlbExtras, the .glb container rewrite, runs on
// the same bytes.
#include <cstdint>

#include "core/mesh/gltf_codec.h"
#include "core/mesh/validate.h"
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace tryon;
  const std::string_view bytes = fuzz::AsText(data, size);
  auto decoded = mesh::DecodeGlb(bytes, "fuzz");
  if (!decoded.ok()) {
    fuzz::CheckRejection(decoded.status());
  } else {
    const absl::Status structure = mesh::ValidateStructure(*decoded);
    FUZZ_CHECK(structure.ok(), structure.ToString());
    (void)mesh::ValidateMesh(*decoded);
  }
  auto with_extras = mesh::WithGlbExtras(bytes, R"({"fuzz": 1})");
  if (!with_extras.ok()) {
    fuzz::CheckRejection(with_extras.status());
  } else {
    FUZZ_CHECK(mesh::LooksLikeGlb(*with_extras), "WithGlbExtras wrote no glb header");
  }
  return 0;
}
