#pragma once
// What a decoded template goes through next (an adapt_body job on it): joints recomputed on its
// own vertices, the rest pose's bone transforms, skinning. Shared by fuzz_template and
// fuzz_template_json.

#include "core/body/makehuman_template.h"
#include "core/body/skinning.h"
#include "core/body/template_file.h"
#include "tests/fuzz/fuzz_common.h"

namespace tryon::fuzz {

inline void UseTemplate(body::BodyTemplate& body) {
  const absl::Status valid = body::ValidateBodyTemplate(body, 1e-9);
  FUZZ_CHECK(valid.ok(), "DecodeTemplate returned a template ValidateBodyTemplate refuses: " +
                             valid.ToString());
  const absl::Status joints = body.skeleton.UpdateJoints(body.mesh.positions);
  FUZZ_CHECK(joints.ok(),
             "a validated template's joints do not fit its mesh: " + joints.ToString());
  auto transforms = body::ComputeBoneTransforms(body.skeleton, body::Pose::Rest(body.skeleton));
  if (!transforms.ok()) {
    CheckRejection(transforms.status());
    return;
  }
  auto skinned = body::SkinPositions(body.mesh.positions, body.weights, *transforms);
  FUZZ_CHECK(skinned.ok(),
             "a validated template cannot be skinned: " + skinned.status().ToString());
  // Re-encoding what was decoded must work and decode again.
  auto bytes = body::EncodeTemplate(body);
  if (!bytes.ok()) {
    CheckRejection(bytes.status());
    return;
  }
  auto again = body::DecodeTemplate(*bytes, body.mesh.name);
  FUZZ_CHECK(again.ok(), "re-encoded template does not decode: " + again.status().ToString());
  FUZZ_CHECK(again->skeleton.num_bones() == body.skeleton.num_bones(), "bones lost");
  FUZZ_CHECK(again->skeleton.num_joints() == body.skeleton.num_joints(), "joints lost");
  FUZZ_CHECK(again->mesh.num_vertices() == body.mesh.num_vertices(), "vertices lost");
}

}  // namespace tryon::fuzz
