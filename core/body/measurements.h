#pragma once
// Body measurements defined geometrically on any body with a template's topology (issue 6, item
// 2; the paper's §3.1: girths, lengths and breadths "nicely linked with the template mesh, joints
// and skeleton").
//
// DefineMeasurements(template) finds, once, every landmark on the template by the rules below and
// ties it to the template's vertices, so that MeasureBody(positions, set) measures any body of the
// same topology (a morph, an adapted body) the same way, in millimetres. Bodies are in the rest
// pose, Y up (the template's frame); the floor is the lowest vertex.
//
// Girths: the tape-measure length, i.e. the perimeter of the 2-D convex hull of the body's
// cross-section in a plane. On the template the plane runs across the local bone (the
// joint-to-joint line of the MakeHuman bones named below) through the landmark, or horizontally
// for the torso girths, which ANSUR II measures horizontally; the closed loop of the section
// around the landmark (only the triangles of the girth's body parts, ClassifyBodyParts, so an arm
// never joins a chest section) is the girth's RING: fixed points on mesh edges, the paper's
// feature points P_G. On any body the plane passes through the ring's centroid and is horizontal
// (torso) or the least-squares plane of the ring's points (limbs, neck: on the template exactly
// the plane across the bone); it cuts the triangles of the girth's parts, and the tape is laid
// round the closed loop whose hull contains the ring's centre (the largest, when several do), as
// on the template. So a girth is measured at the same place of the body after any deformation
// (found once on the template, then kept), the tape bridges concave parts (the convex hull), and
// a tilted plane that also cuts a heel or a hand elsewhere on the part does not swallow it. Limb
// girths are measured on both sides and reported as the mean (ANSUR II measures the right side; the
// template is symmetric).
//
// Landmark rules (H = the template's height, windows scale with H/1666 mm; +x is the body's
// left, +z its front, as in MakeHuman):
//   crotch      the lowest vertex on the midline (|x| < 0.002 H)
//   bust point  the most anterior torso vertex with x in [0.03, 0.12] H, 0.2-0.45 H above the
//               crotch (the left breast / pectoral)
//   underbust   the level 0.01-0.06 H below the bust point where the torso's front, in the
//               sagittal plane through the bust point, is furthest back (the inframammary fold);
//               without such a dip (a flat chest) 0.025 H below the bust point
//   navel       on the front midline between 0.1 H above the crotch and 0.05 H below the
//               underbust, the point lying deepest below the mean of the profile 0.012 H above
//               and below it (the navel pit: ANSUR II's waist is at the omphalion)
//   buttock     the most posterior torso or leg vertex between the crotch and the navel
//   cervicale   the back-midline vertex nearest the neck's base joint (neck01 head): C7
//   neck        the plane through the front-midline point halfway between the jugular notch
//               (the front profile's deepest point from 0.06 H below to 0.01 H above the
//               cervicale's height) and the chin (where the profile comes 0.012 H forward of
//               the notch), and the nape (the back profile's most forward point from 0.01 H
//               below to 0.05 H above the cervicale's height), across the
//               sagittal plane: below the chin in front, ~33 degrees to the horizontal
//   thigh       across hip joint -> knee joint (upperleg01 head -> upperleg02 tail) where the
//               axis is 0.015 H (25 mm) below the crotch's height (ANSUR: gluteal furrow)
//   knee        across the same axis 5% of its length above the knee joint (above the patella)
//   calf        across knee -> ankle joint (lowerleg02 tail) where the girth is largest, 10-60%
//   ankle       across the same axis where the girth is smallest, 60-95%
//   upper arm   across shoulder -> elbow joint (upperarm01 head -> upperarm02 tail), midpoint
//   forearm     across elbow -> wrist joint (lowerarm02 tail), 20% from the elbow
//   wrist       across the same axis through the wrist joint
//   tibiale     the most medial leg vertex within 0.006 H of the knee joint's height
//   lateral malleolus  the most lateral leg vertex within 0.007 H of the ankle joint's height,
//               not in front of the joint by more than 0.006 H (not the foot's edge)
//   acromion    the corner of the shoulder: on the upper outline of the coronal section through
//               the shoulder joint, the point furthest above the chord from 0.04 H inside the
//               joint to 0.06 H outside it (the vertex nearest that point)
//   olecranon / radiale  the rearmost / outermost arm vertex within 0.015 H of the elbow joint
//   stylion     the arm vertex within 0.009 H of the wrist plane furthest towards the thumb
// Lengths: heights are the landmark's height above the floor (the lowest vertex), stature is
// the highest vertex above it; lengths and breadths are straight lines between landmarks (the
// right and left sides averaged).
//
// Names are the ANSUR II columns where ANSUR II has the measurement (the names the measurement
// predictor uses) and tryon's own otherwise:
//   name                         ANSUR II column               difference in definition
//   neckcircumference            neckcircumference             ANSUR: just below the larynx,
//                                                              across the neck's axis
//   chestcircumference           chestcircumference            as ANSUR (at the bust point)
//   underbustcircumference       - (none)                      tryon's own, no survey data
//   waistcircumference           waistcircumference            as ANSUR (at the omphalion)
//   buttockcircumference         buttockcircumference          as ANSUR (max. buttock protrusion)
//   thighcircumference           thighcircumference            ANSUR: at the gluteal furrow
//   lowerthighcircumference      lowerthighcircumference       the knee girth, just above the
//                                                              patella as ANSUR's lower thigh
//   calfcircumference            calfcircumference             as ANSUR (largest)
//   anklecircumference           anklecircumference            as ANSUR (smallest, above the
//                                                              malleoli)
//   bicepscircumferenceflexed    bicepscircumferenceflexed     ANSUR flexes the biceps; the
//                                                              template's arm is relaxed
//   forearmcircumferenceflexed   forearmcircumferenceflexed    ANSUR clenches the fist; relaxed
//   wristcircumference           wristcircumference            as ANSUR (at the wrist joint)
//   stature                      stature                       as ANSUR (standing)
//   crotchheight                 crotchheight                  as ANSUR
//   cervicaleheight              cervicaleheight               as ANSUR (C7 vertebra)
//   tibialheight                 tibialheight                  as ANSUR
//   lateralmalleolusheight       lateralmalleolusheight        as ANSUR
//   biacromialbreadth            biacromialbreadth             straight acromion to acromion
//                                                              (ANSUR palpates the bone)
//   shoulderelbowlength          shoulderelbowlength           ANSUR bends the elbow 90 degrees
//                                                              and measures to its underside;
//                                                              here acromion -> olecranon in
//                                                              the template's A-pose
//   radialestylionlength         radialestylionlength          as ANSUR (radiale to stylion)
//   waistheightomphalion         waistheightomphalion          as ANSUR (the navel's height)
//   chestheight                  chestheight                   ANSUR: nipple (men) / bust point
//                                                              (women); here the left bust point
//   buttockheight                buttockheight                 as ANSUR (the buttock point)
//   thighlength                  crotchheight - tibialheight   derived (the predictor's height-
//   calflength                   tibialheight - lateralmalleolusheight   chain segments)
// The template's values are whatever the MakeHuman body measures (see the tests): a slim body
// whose upper arm is short for ANSUR II (252 mm against a female mean of 334 mm), so adapted
// bodies get markedly longer upper arms.

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "core/body/makehuman_template.h"
#include "core/body/measurement_predictor.h"
#include "core/mesh/tri_mesh.h"

namespace tryon::body {

// A point tied to a body: an affine combination of its vertices (the weights sum to 1) plus a
// constant offset (zero unless binding had to fall back), so it follows any deformation.
struct VertexPoint {
  std::vector<std::pair<int, double>> terms;  // (vertex, weight)
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();

  bool empty() const { return terms.empty(); }
  Eigen::Vector3d Evaluate(const mesh::Positions& positions) const;
};

// A point on a mesh edge: (1 - lambda) p[v0] + lambda p[v1].
struct EdgePoint {
  int v0 = 0;
  int v1 = 0;
  double lambda = 0.0;

  Eigen::Vector3d Evaluate(const mesh::Positions& positions) const {
    return (1.0 - lambda) * positions.row(v0).transpose() + lambda * positions.row(v1).transpose();
  }
};

// Binds a point inside a closed body surface (a joint) to the surface: rays are cast from the
// point in 48 directions, each first hit is a barycentric point of one triangle, and the point is
// written as the affine combination of the hits with the least distance-weighted norm
// (sum_k w_k^2 d_k, so near hits count most). The hits surround the point, so a limb's joint stays
// inside the limb when its girth changes, and any affine map of the body moves the bound point
// exactly. With fewer than four usable hits (an open surface) the nearest vertices are used the
// same way. The result reproduces `point` on `positions` to rounding.
VertexPoint BindPointToSurface(const mesh::Positions& positions, const mesh::Triangles& faces,
                               const Eigen::Vector3d& point);

// Body parts, from the skin weights: each vertex goes to the part with the largest sum of weights.
// Bones below neck01 are the head (with the neck), below shoulder01.L/R the arms, below
// upperleg01.L/R the legs, the rest (root, pelvis, spine, clavicles, breasts) the torso.
enum class BodyPart : uint8_t { kTorso, kHead, kLeftArm, kRightArm, kLeftLeg, kRightLeg };
inline constexpr int kNumBodyParts = 6;
const std::string& BodyPartName(BodyPart part);
// INVALID_ARGUMENT when a bone the rule names is missing or the weights do not fit the mesh.
absl::StatusOr<std::vector<BodyPart>> ClassifyBodyParts(const BodyTemplate& body);

enum class MeasurementKind : uint8_t {
  kGirth,    // convex-hull perimeter of a cross-section
  kHeight,   // height of a landmark above the floor
  kLength,   // distance between two landmarks (a breadth is a length across the body)
  kDerived,  // difference of two other measurements
};
const std::string& MeasurementKindName(MeasurementKind kind);

// One girth measured at one place (one side of a limb).
struct GirthInstance {
  std::string side;  // "", "left" or "right"
  // The template's cross-section points, in loop order: the paper's feature points P_G.
  // (Each on an edge of the template; the ring follows the body.)
  std::vector<EdgePoint> ring;
  VertexPoint center;  // the ring's centroid (each ring point counted once)
  // true: the plane is horizontal (normal +Y, the torso girths); false: it is the least-squares
  // plane of the ring's points as they lie on the measured body (on the template: the plane
  // across the local bone that defined the ring).
  bool horizontal = false;
  Eigen::Vector3d template_normal = Eigen::Vector3d::UnitY();  // the template plane's normal
  std::vector<int> triangles;   // the triangles of `parts`: what the plane cuts
  std::vector<BodyPart> parts;  // the body parts the patch was taken from
};

// One length measured at one place. kHeight: `from`'s height above the floor (`to` empty);
// kLength: |to - from|.
struct LengthInstance {
  std::string side;
  VertexPoint from, to;
};

struct MeasurementDefinition {
  std::string name;   // ANSUR II column name, or tryon's own (see the table above)
  std::string label;  // human-readable: "waist girth (at the navel)"
  MeasurementKind kind = MeasurementKind::kGirth;
  std::string ansur_column;           // the ANSUR II column, "" when there is none
  std::string ansur_note;             // how the definition differs from ANSUR II's ("" = the same)
  std::vector<GirthInstance> girths;  // kGirth
  std::vector<LengthInstance> lengths;  // kHeight, kLength
  std::string minuend, subtrahend;      // kDerived: value(minuend) - value(subtrahend)
  // A torso girth's landmark height in the set (waistheightomphalion, chestheight,
  // buttockheight): where ANSUR II takes the girth. "" for the others.
  std::string height_measurement;
  double template_value = 0.0;  // measured on the template (mm)
};

// Every measurement of one template, ready to measure bodies of its topology.
struct MeasurementSet {
  std::string template_name;
  int num_vertices = 0;
  mesh::Triangles faces;
  std::vector<BodyPart> parts;  // per vertex
  std::vector<MeasurementDefinition> definitions;
  // Landmark vertices by name ("crotch", "navel", "acromion.L", ...), for tests and docs.
  std::vector<std::pair<std::string, int>> landmarks;

  // Index of the definition named `name` (exact), or -1.
  int Find(std::string_view name) const;
  int Landmark(std::string_view name) const;  // vertex or -1
  // Whether `name` is a girth's landmark height (height_measurement): asked, it says where that
  // girth is taken, and the adapter moves the body's own landmark there (LandmarkLift).
  bool IsGirthHeight(std::string_view name) const;
};

// Finds the landmarks on a MakeHuman-skeleton template (the bone names above must exist) and
// defines every measurement. INVALID_ARGUMENT naming what is missing (a bone, a landmark that the
// rules cannot find, a cross-section that is not closed on the template).
absl::StatusOr<MeasurementSet> DefineMeasurements(const BodyTemplate& body);

// A cross-section measured on a body.
struct CrossSection {
  double girth = 0.0;  // convex-hull perimeter (mm)
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitY();
  std::vector<EdgePoint> points;      // the cut points (on mesh edges), grouped by loop
  std::vector<Eigen::Vector3d> hull;  // the convex hull's corners, in order
};

// Cuts `positions` (a body of the set's topology) with the instance's plane. INVALID_ARGUMENT if
// the sizes differ or the plane misses the patch (a degenerate body).
absl::StatusOr<CrossSection> MeasureGirth(const mesh::Positions& positions,
                                          const MeasurementSet& set, const GirthInstance& girth);

// The same girth taken in the horizontal plane at height `y` (absolute, the body's frame)
// instead of its ring's: the loop of the girth's parts round the ring's centre moved to that
// height (where no loop surrounds it, e.g. a hip girth asked at the crotch's height, the tape
// goes round every piece of the parts there). For a torso girth whose landmark height is asked
// (ANSUR II takes the waist at the omphalion, the chest at the bust point, the hip at the
// buttock point, each at the subject's own height). INVALID_ARGUMENT as MeasureGirth, or when
// the plane misses the parts.
absl::StatusOr<CrossSection> MeasureGirthAtHeight(const mesh::Positions& positions,
                                                  const MeasurementSet& set,
                                                  const GirthInstance& girth, double y);

// Per definition (in set order), the value of each instance (girths, lengths) or the one value
// (derived).
using MeasurementInstances = std::vector<std::vector<double>>;
absl::StatusOr<MeasurementInstances> MeasureInstances(const mesh::Positions& positions,
                                                      const MeasurementSet& set);

// Every measurement of the set on `positions` (the mean over its instances), name -> mm.
absl::StatusOr<MeasurementMap> MeasureBody(const mesh::Positions& positions,
                                           const MeasurementSet& set);

// Perimeter of the convex hull of 2-D points (0 for fewer than two distinct points); `hull`, when
// given, receives the corners counter-clockwise.
double ConvexHullPerimeter(std::vector<Eigen::Vector2d> points,
                           std::vector<Eigen::Vector2d>* hull = nullptr);

}  // namespace tryon::body
