#pragma once
// A body template's skeleton and skin weights as a glTF skin (mesh::GlbSkin), so a web viewer can
// pose the adapted body: one joint per bone at its head, each vertex's four largest weights.

#include "core/body/makehuman_template.h"
#include "core/mesh/gltf_codec.h"

namespace tryon::body {

// INVALID_ARGUMENT when the weights do not fit the mesh or a bone's parent comes after it (glTF
// joints are written parents first).
absl::StatusOr<mesh::GlbSkin> GltfSkin(const BodyTemplate& body);

}  // namespace tryon::body
