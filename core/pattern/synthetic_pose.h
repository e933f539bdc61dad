#pragma once
// A deterministic pose-and-wrinkle deformation of a garment, defined in SEMANTIC coordinates so
// that it means the same on every garment of a style: each sleeve bends down about its shoulder
// (the angle eases in over the first half of the sleeve's normalised length, the rest turns
// rigidly), folds run down the front and back panels as a function of the panel's normalised
// pattern (UV) width coordinate with an amplitude proportional to the panel's width, and the
// whole garment turns about the world's vertical axis; an optional torso twist grows towards the
// hem. Applied to two garments of one style it gives a posed source and the ground truth for the
// other garment, which is how the pattern transfer is tested and benchmarked on real garments;
// the demo uses it to make its sculpted source.
//
// Why these choices: deformation transfer copies LOCAL deformation gradients. A deformation
// whose gradients at corresponding points are equal on both garments is reproducible exactly:
// rigid motions, a sleeve bend over similar sleeve lengths, folds across a panel whose width
// scales with the panel. A twist whose angle is a function of the normalised height is not: its
// rate per centimetre differs between a short and a long garment, so it is off by default and
// tests that enable it bound the error more loosely.
//
// Conventions (the Korosteleva 2021 tees): Y up, sleeves along +-X, front towards +Z. Panels by
// face label: a label containing "sleeve" is a sleeve (left or right by the side of its
// centroid's x), "front" or "back" a torso panel; others only twist.

#include <string>

#include "absl/status/statusor.h"
#include "core/mesh/tri_mesh.h"

namespace tryon::pattern {

struct SyntheticPoseOptions {
  // Each sleeve's bend, reached at `sleeve_bend_span` of the sleeve's length (smoothstep of
  // s / span): 0.5 eases in over the first half and turns the rest rigidly; 1 bends
  // progressively all the way to the cuff.
  double sleeve_bend_degrees = 35;
  double sleeve_bend_span = 0.5;
  double turn_degrees = 15;        // the whole garment, about the world's Y axis
  double torso_twist_degrees = 0;  // at the hem, easing to 0 at the top: (1 - t)^2
  // Fold amplitude along the normal as a share of the panel's pattern width.
  double wrinkle_amplitude = 0.02;
  double wrinkle_folds = 3;  // folds across each torso panel
  // Only torso panels whose label contains this get folds; empty = every torso panel.
  std::string wrinkle_label;
  // Folds along the sleeves, same units; 0 = none. A sleeve panel's "width" coordinate is the UV
  // direction along which x grows, i.e. its length, so these are rings from armhole to cuff (as
  // a bent sleeve creases), zero at both ends.
  double sleeve_wrinkle_amplitude = 0;
  double sleeve_wrinkle_folds = 2;
};

// The deformed positions (garment vertex order). INVALID_ARGUMENT (naming the mesh) without UVs
// or face labels, or without any torso panel.
absl::StatusOr<mesh::Positions> SyntheticGarmentPose(const mesh::TriMesh& garment,
                                                     const SyntheticPoseOptions& options = {});

}  // namespace tryon::pattern
