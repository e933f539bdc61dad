#pragma once
// Real data from ../shared/data, loaded once per test binary and shared read-only by every suite
// that needs it: the MakeHuman template (base.obj + two JSON files, ~45 ms) and the ANSUR II
// survey (two CSVs, ~35 ms), and the two Korosteleva 2021 tees with their panel labels.

#include "core/body/anthropometric_survey.h"
#include "core/body/makehuman_template.h"
#include "core/body/skinning.h"
#include "core/mesh/tri_mesh.h"

namespace tryon::testing {

// Each returns nullptr when its data is missing (tests then skip via TRYON_REQUIRE_DATA); a load
// error fails the calling test.
const body::BodyTemplate* SharedMakeHumanTemplate();
const body::AnthropometricSurvey* SharedAnsurSurvey();

// The tee directories under garments/korosteleva2021_tees (centimetres, UVs = pattern cm).
inline constexpr char kTeesDir[] = "garments/korosteleva2021_tees";
inline constexpr char kTeeA[] = "tee_0ADQ2LDQJA";  // 11,442 v / 22,572 tris
inline constexpr char kTeeB[] = "tee_0AZKWACRSY";  // 19,988 v / 39,595 tris, longer, other sleeves
// `<id>_sim.obj` with face labels from `<id>_sim_segmentation.txt` (seam vertices' `stitch`
// label ignored, see core/pattern/vertex_labels.h).
const mesh::TriMesh* SharedTee(const std::string& id);

// Every vertex of MakeHuman's base.obj (the body and its helper geometry, which .mhclo files bind
// to), in millimetres, with the default skeleton's weights for all of them.
struct FullBase {
  mesh::Positions mm;
  body::SkinWeights weights;
};
const FullBase* SharedFullBase();

// FullBase::mm posed by linear blend skinning at the frame a third into makehuman/poses/walk1.bvh
// (nullptr when the data is missing; a load error fails the calling test).
const mesh::Positions* SharedWalkPose();

}  // namespace tryon::testing
