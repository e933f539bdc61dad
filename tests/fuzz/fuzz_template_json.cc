// DecodeTemplate's skeleton JSON and skin weights, fuzzed inside a valid Draco file: random bytes
// almost never get through Draco's decoder to the JSON, so here the input IS the skeleton: the
// bytes up to the first NUL are the "tryon.body.skeleton" metadata of a 4-vertex template mesh
// (encoded with EncodeDraco, as EncodeTemplate does); the bytes after it, if any, set the skin
// (two influences per vertex: a bone index in [-1, 2] and a weight, normalised to sum 1 unless
// the byte after says otherwise). Then DecodeTemplate and what follows (template_use.h).
#include <cstdint>
#include <cstring>
#include <string>

#include "core/mesh/draco_codec.h"
#include "tests/fuzz/template_use.h"

namespace tryon::fuzz {
namespace {

constexpr int kVertices = 4, kInfluences = 2;

mesh::TriMesh TemplateMesh(std::string_view skeleton_json, std::string_view skin) {
  mesh::TriMesh m;
  m.name = "fuzz";
  m.positions.resize(kVertices, 3);
  m.positions << 0, 0, 0, 110, 0, 0, 110, 130, 0, 0, 130, 70;
  m.faces.resize(2, 3);
  m.faces << 0, 1, 2, 0, 2, 3;
  Eigen::MatrixXd bones(kVertices, kInfluences), weights(kVertices, kInfluences);
  // Default skin: vertices 0, 3 on bone 0, 1, 2 split between bones 0 and 1.
  bones << 0, -1, 0, 1, 0, 1, 0, -1;
  weights << 1, 0, 0.25, 0.75, 0.5, 0.5, 1, 0;
  size_t at = 0;
  for (int v = 0; v < kVertices && at + 2 * kInfluences < skin.size(); ++v) {
    double sum = 0;
    for (int k = 0; k < kInfluences; ++k) {
      bones(v, k) = static_cast<unsigned char>(skin[at++]) % 4 - 1.0;
      weights(v, k) = static_cast<unsigned char>(skin[at++]) / 255.0;
      sum += weights(v, k);
    }
    const bool normalise = (static_cast<unsigned char>(skin[at++]) & 1) == 0;
    if (normalise && sum > 0) weights.row(v) /= sum;
  }
  m.vertex_attributes["skin_bones"] = bones;
  m.vertex_attributes["skin_weights"] = weights;
  m.metadata["units"] = "mm";
  m.metadata["tryon.body.format"] = "tryon-body-template";
  m.metadata["tryon.body.version"] = "1";
  m.metadata["tryon.body.skeleton"] = std::string(skeleton_json);
  return m;
}

}  // namespace
}  // namespace tryon::fuzz

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace tryon;
  const std::string_view input = fuzz::AsText(data, size);
  const size_t nul = input.find('\0');
  const std::string_view json = input.substr(0, nul);
  const std::string_view skin = nul == std::string_view::npos ? "" : input.substr(nul + 1);
  auto bytes = mesh::EncodeDraco(fuzz::TemplateMesh(json, skin));
  FUZZ_CHECK(bytes.ok(), bytes.status().ToString());
  auto body = body::DecodeTemplate(*bytes, "fuzz");
  if (!body.ok()) {
    fuzz::CheckRejection(body.status());
    return 0;
  }
  fuzz::UseTemplate(*body);
  return 0;
}
