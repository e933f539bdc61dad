#pragma once
// Garment binding and transfer (Lee et al. 2013 sections 4 and 5.3).
//
// Binding: each garment vertex goes to its closest body triangle whose normal agrees with the
// garment's (n_C . n_f > 0; the paper's check, so a sleeve's inner side does not bind to the
// torso it faces). It is stored as the barycentric point on that triangle plus the offset from
// that point on the reference body. Garment segment: the body part of
// the bound triangle's nearest corner. A vertex whose plain closest triangle faces away gets its
// segment by flood fill from its neighbours (the paper's rule) and is then bound to the closest
// agreeing triangle of that segment.
//
// Transfer: the bound point is carried through the body match (body_matching.h) corner by corner,
// the offset turned by the body's local rotation there (LocalRotations, blended over the three
// corners); each vertex keeps its offset length (size-preserving). The paper turns the offset
// with the triangle's frame; a frame per triangle turns with every in-plane shear of the matched
// triangle, and at the several centimetres a loose garment hangs from the skin that jitter tore
// the garment apart (other topology: 30% of the edges within 10% after the transfer). A vertex is
// valid when the normal check passed, its triangle lies within one body segment and the match
// trusted all three corners; part 2 of fitting smooths the others.

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "core/fitting/body_matching.h"
#include "core/fitting/body_segmentation.h"
#include "core/fitting/transferred_garment.h"
#include "core/geometry/triangle_index.h"
#include "core/mesh/tri_mesh.h"
#include "core/util/cancel_token.h"

namespace tryon::fitting {

struct GarmentBinding {
  std::vector<int> face;                     // per garment vertex, a body face
  std::vector<Eigen::Vector3d> barycentric;  // weights of the face's corners
  std::vector<Eigen::Vector3d> offset;  // garment vertex minus its bound point, on the reference
  std::vector<uint8_t> segment;         // per garment vertex, a BodyPart
  std::vector<uint8_t> valid;
  int normal_check_failures = 0;
  int border_vertices = 0;
};

struct BindingOptions {
  // Garment normals from its faces; their orientation is checked against the body (most of a
  // garment faces away from the skin) and flipped when the garment is inside out.
  bool orient_garment_normals = true;
};

// INVALID_ARGUMENT naming the mesh for an empty or malformed garment or body, or a segmentation of
// another size.
// `surface`: the body's BVH when the caller has one (built here otherwise).
absl::StatusOr<GarmentBinding> BindGarment(const mesh::TriMesh& garment, const mesh::TriMesh& body,
                                           const BodySegmentation& segmentation,
                                           const BindingOptions& options = {},
                                           const util::CancelToken& cancel = util::NeverCancelled(),
                                           const geometry::TriangleIndex* surface = nullptr);

// Positions of the bound garment when the vertices of `body` (the body it was bound to) are at
// `body_positions` (a deformed copy, or a BodyMatch image): each vertex at its barycentric point
// plus its offset turned by the blend of the three corners' geometry::LocalRotations from
// body.positions to body_positions. INVALID_ARGUMENT on a size mismatch.
absl::StatusOr<mesh::Positions> ApplyBinding(const GarmentBinding& binding,
                                             const mesh::TriMesh& body,
                                             const mesh::Positions& body_positions);

struct TransferOptions {
  BindingOptions binding;
  BodyMatchingOptions matching;
  // The reference's BVH and the target's part index (for target_segmentation) when the caller
  // has them (the fit job does); built here otherwise.
  const geometry::TriangleIndex* reference_surface = nullptr;
  const BodyPartIndex* target_parts = nullptr;
};

// The whole of part 1: binding on the reference, body matching, transfer. The segmentations are
// the caller's (SegmentBodyBySkinWeights or SegmentBodyByMorse). Both bodies must be in
// millimetres (DetectBodyUnits; INVALID_ARGUMENT otherwise, naming the body).
absl::StatusOr<TransferredGarment> TransferGarment(
    const mesh::TriMesh& garment, const mesh::TriMesh& reference,
    const BodySegmentation& reference_segmentation, const mesh::TriMesh& target,
    const BodySegmentation& target_segmentation, const TransferOptions& options = {},
    const util::CancelToken& cancel = util::NeverCancelled());

}  // namespace tryon::fitting
