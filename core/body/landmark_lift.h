#ifndef TRYON_CORE_BODY_LANDMARK_LIFT_H_
#define TRYON_CORE_BODY_LANDMARK_LIFT_H_

// Moving a body's torso landmarks (the navel, the bust point, the buttock point) to asked heights
// without changing any other length: a vertical, piecewise-linear remap of the heights between
// two fixed knots (the crotch and the cervicale), applied to the torso, the head and the legs,
// while each arm moves rigidly with the point where it joins the torso.
//
// Why a remap of heights and not of bones: the survey's landmarks sit on the skin, not on the
// skeleton (the navel is not at a vertebra), and splitting the spine's bones at them folds the
// groin, where the pelvis bone's weights spread into the thighs. A map y -> f(y) with f' > 0
// cannot turn a triangle over (its Jacobian is diag(1, f', 1)), and with both end knots fixed
// the stature, the crotch height and the cervicale height stay what the length deformation made
// them. The arms hang beside the torso (the hands at hip height), so a remap of their own heights
// would squash a hand; they are carried instead, blended into the torso over a few rings of the
// mesh round the armpits.

#include <vector>

#include "core/body/measurements.h"
#include "core/mesh/tri_mesh.h"

namespace tryon::body {

// One knot of the height map: the height `from` goes to `to` (mm, the body's own frame).
struct HeightKnot {
  double from = 0.0;
  double to = 0.0;
};

// A monotone piecewise-linear map through the knots, sorted by `from`. The first and last knots
// are kept as given; the inner ones' `to` is moved as little as a forward and a backward pass can
// so that no interval shrinks below `min_slope` times its length (0 < min_slope <= 1): an asked
// height that would squash the torso is met as far as that allows. Outside the end knots the map
// continues with slope 1 (a shift by the end knot's offset).
class HeightMap {
 public:
  // At least two knots with strictly increasing `from`; otherwise the identity.
  HeightMap(std::vector<HeightKnot> knots, double min_slope);
  double operator()(double y) const;
  // The knots after the slope bound (what the map does at each asked height).
  const std::vector<HeightKnot>& knots() const { return knots_; }

 private:
  std::vector<HeightKnot> knots_;
};

class LandmarkLift {
 public:
  // `parts` per vertex (ClassifyBodyParts); `smoothing_passes` Laplacian passes spread each arm's
  // rigid share into the torso round its armpit (and the torso's into the arm's root).
  static LandmarkLift Create(const mesh::Triangles& faces, const std::vector<BodyPart>& parts,
                             int smoothing_passes);

  // The body with every non-arm vertex at height map(y) and each arm shifted by what the map does
  // at the mean height of the arm's root (its vertices next to the torso).
  mesh::Positions Apply(const mesh::Positions& positions, const HeightMap& map) const;

 private:
  std::vector<double> left_, right_;         // per vertex: share carried with the left / right arm
  std::vector<int> left_root_, right_root_;  // arm vertices next to a non-arm vertex
};

}  // namespace tryon::body

#endif  // TRYON_CORE_BODY_LANDMARK_LIFT_H_
