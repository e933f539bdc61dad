#pragma once
// Anthropometry-based body adaptation (issue 6, item 4; the paper's §3.3): the template body is
// deformed to a set of target measurements (measurements.h: ANSUR II names, millimetres) by
//   (1) length deformation along the skeleton tree: each length group's bones are scaled along
//       their own axis (the feet vertically, about the ankle), every bone below follows rigidly
//       (it moves with where its head went), and each vertex follows its skin weights (linear
//       blend of the bones' affine maps);
//   (2) girth deformation: each girth's ring (the template's cross-section points, the paper's
//       P_G) is scaled in its plane about its centre to the target girth; a ring without a
//       target takes the scale interpolated between its targeted neighbours along its chain;
//   (3) Laplacian reconstruction: the cotangent Laplacian L of the TEMPLATE (normalised rows,
//       the paper's eq. 4) with the ring points as soft constraints (weight w),
//           min |L x - delta'|^2 + w^2 |C x - p'|^2 + sum_v a_v |x_v - l_v|^2,
//       whose normal matrix L^T L + w^2 C^T C + diag(a) depends on the template only: it is
//       factored once (SimplicialLDLT, AMD; laplacian_system.h, shared with the contour
//       refinement) when the adapter is prepared, and each request is
//       three back-substitutions. l are the length-deformed positions, delta' their
//       differential coordinates L l, each turned by its vertex's girth map I + (s - 1) Q (Q
//       projects across the local axis, s is interpolated between the rings), so a uniformly
//       scaled limb is reproduced exactly and the surface stays smooth between rings. a_v is a
//       tiny regularisation (1e-6; the Laplacian leaves nearly free modes such as the corners of
//       the mouth) plus 1e-2 where the girth map is the identity (head, hands, feet), which the
//       skeleton carries rigidly and which would otherwise drift beyond the last ring;
//   (4) the skeleton follows (SkeletonBinding).
// The measurements are then taken again and the ring targets and bone scales corrected (ratio
// per ring; a Newton step with the template's length Jacobian for the bones) until every target
// is met within the tolerance or the rounds run out.
//
// Girth chains (the scale s of each vertex between rings, then smoothed by 20 passes of
// neighbour averaging so the maps of two body parts blend at the armpits and the groin):
//   torso, neck and head, by height: buttock - waist - underbust - chest - neck - 1 (the head
//     and face keep their size); between the chest and the shoulder joints the torso's
//     sideways scale fades out (front and back still grow), so a broad chest does not grow into
//     the arms;
//   each leg, along hip -> knee -> ankle -> toe: buttock - thigh - knee - calf - ankle - 1 (foot);
//   each arm, along shoulder -> elbow -> wrist -> hand: 1 (at the shoulder joint: the acromion is
//     bone, a thicker arm must not widen the shoulders) - upper arm - forearm - wrist - 1 (hand).
// Limbs turned out: narrow shoulders with a broad chest and thick arms, or heavy thighs, press
// torso and limbs into each other and fold the skin at the armpits or the groin. When a round
// finds inverted triangles there (against the template's normals), the upper arms or the thighs
// are turned away from the body (about the forward axis through the shoulder or hip joint) by
// 0.06 rad more, up to 0.36 rad, and the round is repeated: a heavier person holds the arms and
// legs further out. AdaptedBody::abduction reports the angles; with the 20 first ANSUR II women
// given all their measurements they stay at or below 0.30 rad (0.12 rad with the hip taken at
// the template's buttock point rather than the survey's buttock height).
//
// Length groups (bones by MakeHuman name, both sides together):
//   lateralmalleolusheight  foot.*, toe*.* (vertical scale about the ankle joint)
//   tibialheight            lowerleg01/02.*        (knee to ankle)
//   crotchheight            upperleg01/02.*        (hip to knee)
//   cervicaleheight         spine05..spine01       (pelvis to the neck's base)
//   stature                 neck01..neck03         (the head keeps its size)
//   shoulderelbowlength     upperarm01/02.*
//   radialestylionlength    lowerarm01/02.*
//   biacromialbreadth       clavicle.*, shoulder01.*
// The five heights form a chain (floor < malleolus < tibiale < crotch < cervicale < top); given
// heights are met, the chain heights not given keep the template's proportions between the
// given ones (above the highest given one they keep the template's segment lengths).
//
// Where the torso girths are taken: ANSUR II takes the waist at the omphalion, the chest at the
// bust point and the hip at the buttock point, each at the subject's own height
// (waistheightomphalion, chestheight, buttockheight). When such a height is asked (given or
// predicted), the girth is measured in the horizontal plane at that height (MeasureGirthAtHeight)
// and its ring, the handle that shapes the body there, is corrected until that section meets the
// target (a secant step: the section follows a ring at another height less than one to one). The
// body's own landmarks (navel, bust point, buttock point) are moved to those heights too, by a
// vertical remap of the torso between the crotch and the cervicale (LandmarkLift, applied after
// the length deformation each round and corrected by the round's miss), so the waist is taken at
// the navel, as the survey takes it. A landmark the remap cannot reach without squashing the torso
// (a buttock point asked a few mm above the crotch) is met as far as it allows and named in
// AdaptedBody::warnings. (Splitting the spine's length group at the navel instead met it too, but
// folded the groin.) AdaptedBody::girth_heights says where each girth was taken.
//
// The skeleton: MakeHuman defines a joint as the mean of some vertices, but 236 of its 326 joints
// sit on helper cubes that are not part of the body (fixed joints), so they would not move with
// the body. SkeletonBinding binds every fixed joint to the surface once (BindPointToSurface:
// rays from the joint, an affine combination of the surrounding hits), so a joint inside a limb
// stays inside it when the limb grows, and any affine motion moves it exactly; joints on skin
// vertices keep MakeHuman's mean-of-vertices definition (plus its constant offset for the few
// joints with some helper vertices). The adapted skeleton keeps the template's structure (fixed
// joints stay fixed, at their new places).
//
// Contour refinement (§3.4, contour_refinement.h): RefineContours takes an adapted body on to
// front and side silhouette widths at given heights or named levels, with the same prefactored
// Laplacian system (the girth rings as constraints). The silhouette shows every part but the arms;
// levels lie between the knee girth and the cervicale; named levels sit at the centre height of
// their girth's ring on the body being refined:
//   chest      chestcircumference (the bust point)     waist  waistcircumference (the navel)
//   underbust  underbustcircumference                  hip    buttockcircumference
//   thigh      thighcircumference (the legs as a pair, just below the crotch)

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/body/contour_refinement.h"
#include "core/body/makehuman_template.h"
#include "core/body/measurement_predictor.h"
#include "core/body/measurements.h"
#include "core/body/skeleton.h"
#include "core/mesh/tri_mesh.h"
#include "core/util/cancel_token.h"

namespace tryon::body {

// Carries a template's skeleton onto bodies of its topology (see the file comment).
class SkeletonBinding {
 public:
  // INVALID_ARGUMENT when the template is inconsistent (ValidateBodyTemplate).
  static absl::StatusOr<SkeletonBinding> Create(const BodyTemplate& body);

  // The template's skeleton placed on `positions`: skin joints recomputed from their vertices,
  // fixed joints (and bone ends given without a joint) at their bound points. The result keeps
  // the template's joint structure (fixed joints stay fixed, at their new place), so
  // UpdateJoints(positions) on it changes nothing. INVALID_ARGUMENT for a wrong vertex count.
  absl::StatusOr<Skeleton> Apply(const mesh::Positions& positions) const;

  int num_bound_joints() const;

 private:
  Skeleton skeleton_;
  int num_vertices_ = 0;
  std::vector<VertexPoint> joint_points_;  // per joint; empty for joints on skin vertices
  std::vector<VertexPoint> head_points_, tail_points_;  // per bone without a head/tail joint
};

// The template with new vertex positions (a morph such as MakeHuman's gender targets) and its
// skeleton carried along by SkeletonBinding; mesh topology, UVs, weights and metadata are kept
// (normals are dropped). INVALID_ARGUMENT for a wrong vertex count or non-finite positions.
absl::StatusOr<BodyTemplate> DeformTemplate(const BodyTemplate& body,
                                            const mesh::Positions& positions);

struct BodyAdapterOptions {
  // Measure-and-correct rounds after the first deformation (each one LBS + solve + measure).
  int max_iterations = 10;
  // Stop once every requested girth is within this many mm, and every length within
  // length_tolerance.
  double girth_tolerance = 0.5;
  double length_tolerance = 0.3;
  // Weight of the ring-point constraints against the Laplacian rows (each row has unit
  // diagonal): w^2 = 1e4 makes them all but hard.
  double ring_weight = 100.0;
  // Accepted targets: within [min_ratio, max_ratio] times the template's value (wider than any
  // adult needs: ANSUR II's extremes, both genders, are 0.63 to 1.96 times MakeHuman's values).
  double min_ratio = 0.4;
  double max_ratio = 2.5;
};

struct AdaptedBody {
  mesh::Positions positions;  // template topology, mm, Y up, rest pose
  Skeleton skeleton;          // on the adapted body
  MeasurementMap requested;   // the targets, as given
  MeasurementMap measured;    // every measurement of the set, taken on the result
  // Per girth, the height above the floor of the plane it was taken in: the asked landmark
  // height for a torso girth whose height was given or predicted (waist, chest, hip), else its
  // ring's centre (the mean over both sides for a limb).
  MeasurementMap girth_heights;
  int iterations = 0;  // measure-and-correct rounds used
  // How far the upper arms and the thighs were turned away from the body (radians, [0] arms,
  // [1] legs) to keep the skin from folding at the armpits and the groin (see Adapt).
  std::array<double, 2> abduction = {0.0, 0.0};
  // What the body could not be given, for the user: an asked landmark height the torso cannot
  // reach (a buttock point asked a few mm above the crotch, or below it).
  std::vector<std::string> warnings;
};

// An adapted body refined to silhouette widths.
struct RefinedBody {
  AdaptedBody body;  // positions, skeleton and `measured` of the refined body; the rest as given
  ContourRefinement contour;
};

class BodyAdapter {
 public:
  // The one-off per-template work: measurements and landmarks (DefineMeasurements), skeleton
  // binding, length groups and their Jacobian, per-vertex girth interpolation, the cotangent
  // Laplacian and the factorisation. INVALID_ARGUMENT for a template without the MakeHuman bones
  // or with bad weights; CANCELLED / DEADLINE_EXCEEDED from `cancel`.
  static absl::StatusOr<std::shared_ptr<const BodyAdapter>> Prepare(
      const BodyTemplate& body, const BodyAdapterOptions& options = {},
      const util::CancelToken& cancel = util::NeverCancelled());

  // Deforms the template to `targets` (measurement name -> mm; any subset of the set's
  // girths, heights and lengths; derived names such as thighlength are not accepted).
  // INVALID_ARGUMENT naming the measurement for an unknown or derived name, a value that is not
  // finite, not positive or outside [min_ratio, max_ratio] x the template's value, or chain
  // heights that are not increasing. An empty map gives the template. Thread-safe.
  absl::StatusOr<AdaptedBody> Adapt(const MeasurementMap& targets,
                                    const util::CancelToken& cancel = util::NeverCancelled()) const;

  // Refines an adapted body (Adapt's result, or any body of the template's topology in its
  // `positions`) to silhouette widths (see the file comment and contour_refinement.h).
  // INVALID_ARGUMENT naming the level for an unknown name, a height outside the knee girth to
  // cervicale range, or what ContourRefiner::Refine refuses. No levels: the body as given.
  absl::StatusOr<RefinedBody> RefineContours(
      const AdaptedBody& adapted, const std::vector<SilhouetteLevel>& silhouette,
      const util::CancelToken& cancel = util::NeverCancelled()) const;
  // The silhouette of a body of the template's topology at the levels (names resolved on that
  // body; the levels' widths are ignored), in the levels' order.
  absl::StatusOr<std::vector<SilhouetteWidth>> MeasureSilhouette(
      const mesh::Positions& positions, const std::vector<SilhouetteLevel>& levels) const;
  // chest, underbust, waist, hip, thigh.
  static const std::vector<std::string>& SilhouetteLevelNames();

  const MeasurementSet& measurements() const { return *set_; }
  const BodyTemplate& body_template() const { return body_; }
  // Names Adapt accepts, in the set's order.
  std::vector<std::string> AcceptedNames() const;

  ~BodyAdapter();

 private:
  struct Impl;
  BodyAdapter();

  BodyTemplate body_;
  std::shared_ptr<const MeasurementSet> set_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tryon::body
