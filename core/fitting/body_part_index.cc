#include "core/fitting/body_part_index.h"

#include <vector>

#include "absl/strings/str_cat.h"
#include "core/mesh/validate.h"

namespace tryon::fitting {

// Masks 1..63 are the group ids: FaceFilter::group_set holds groups 0..63.
static_assert(kNumBodyParts <= 6, "part masks must fit FaceFilter::group_set");

absl::StatusOr<std::unique_ptr<const BodyPartIndex>> BodyPartIndex::Build(
    const mesh::TriMesh& body, const BodySegmentation& segmentation) {
  if (static_cast<int>(segmentation.vertex_part.size()) != body.num_vertices()) {
    return absl::InvalidArgumentError(
        absl::StrCat("mesh '", body.name, "': segmentation has another vertex count"));
  }
  for (uint8_t part : segmentation.vertex_part) {
    if (part >= kNumBodyParts) {
      return absl::InvalidArgumentError(
          absl::StrCat("mesh '", body.name, "': segmentation has a part value ", int{part}));
    }
  }
  if (absl::Status s = mesh::ValidateStructure(body); !s.ok()) return s;  // faces in range
  std::vector<int> masks(body.num_faces(), 0);
  for (int f = 0; f < body.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) masks[f] |= 1 << segmentation.vertex_part[body.faces(f, k)];
  }
  return std::unique_ptr<const BodyPartIndex>(new BodyPartIndex(body, std::move(masks)));
}

geometry::TriangleIndex::FaceFilter BodyPartIndex::WithACornerIn(BodyPart part) {
  geometry::TriangleIndex::FaceFilter filter;
  const int bit = 1 << static_cast<int>(part);
  for (int mask = 1; mask < (1 << kNumBodyParts); ++mask) {
    if (mask & bit) filter.group_set |= uint64_t{1} << mask;
  }
  return filter;
}

absl::StatusOr<const BodyPartIndex*> PartIndexOrBuild(const BodyPartIndex* given,
                                                      const mesh::TriMesh& body,
                                                      const BodySegmentation& segmentation,
                                                      std::unique_ptr<const BodyPartIndex>& own) {
  if (given != nullptr) return given;
  auto built = BodyPartIndex::Build(body, segmentation);
  if (!built.ok()) return built.status();
  own = *std::move(built);
  return own.get();
}

}  // namespace tryon::fitting
