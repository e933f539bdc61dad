#include "core/body/gltf_skin.h"

#include <algorithm>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"

namespace tryon::body {

absl::StatusOr<mesh::GlbSkin> GltfSkin(const BodyTemplate& body) {
  const std::vector<Bone>& bones = body.skeleton.bones();
  const SkinWeights& w = body.weights;
  if (w.num_vertices() != body.mesh.num_vertices()) {
    return absl::InvalidArgumentError(absl::StrCat("template '", body.mesh.name,
                                                   "': ", w.num_vertices(), " weight rows for ",
                                                   body.mesh.num_vertices(), " vertices"));
  }
  mesh::GlbSkin skin;
  for (size_t b = 0; b < bones.size(); ++b) {
    if (bones[b].parent >= static_cast<int>(b)) {
      return absl::InvalidArgumentError(
          absl::StrCat("bone '", bones[b].name, "' comes before its parent"));
    }
    skin.joint_names.push_back(bones[b].name);
    skin.parents.push_back(bones[b].parent);
    skin.heads.push_back(bones[b].head);
  }
  const int n = body.mesh.num_vertices();
  skin.joints.setConstant(n, 4, -1);
  skin.weights.setZero(n, 4);
  std::vector<std::pair<double, int>> influences;
  for (int v = 0; v < n; ++v) {
    influences.clear();
    for (int k = 0; k < w.max_influences(); ++k) {
      if (w.bones(v, k) >= 0 && w.weights(v, k) > 0.0) {
        influences.emplace_back(w.weights(v, k), w.bones(v, k));
      }
    }
    // glTF's four: the largest weights (EncodeGlb normalises what is kept).
    std::sort(influences.begin(), influences.end(), std::greater<>());
    for (int k = 0; k < std::min<int>(4, static_cast<int>(influences.size())); ++k) {
      skin.joints(v, k) = influences[k].second;
      skin.weights(v, k) = influences[k].first;
    }
  }
  return skin;
}

}  // namespace tryon::body
