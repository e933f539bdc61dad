#include "core/body/body_adaptation.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <utility>

#include <Eigen/Dense>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "core/body/landmark_lift.h"
#include "core/body/laplacian_system.h"
#include "core/geometry/vertex_adjacency.h"
#include "core/status_macros.h"

namespace tryon::body {

namespace {

// Limbs are turned away from the body in steps of this many radians, up to the maximum, while
// the skin folds where they meet it.
constexpr double kAbductionStep = 0.06;
constexpr double kMaxAbduction = 0.36;
// Weights (squared, against unit-diagonal Laplacian rows) pulling each vertex to its
// length-deformed place: everywhere, and in addition where the girth map is the identity.
constexpr double kAnchorWeight = 1e-6;
constexpr double kRigidAnchorWeight = 1e-2;
// Neighbour-averaging passes that blend the per-vertex girth maps across body-part borders.
constexpr int kSmoothingPasses = 20;
// No stretch of the torso between two landmarks is squashed below this share of its length by
// the landmark lift (an asked buttock height a few mm above the crotch is met only that far).
constexpr double kMinLiftSlope = 0.15;
// The most a landmark's knot is set beyond its asked height to make up for the girth step (mm).
constexpr double kMaxLiftCorrection = 50.0;

Eigen::Vector3d Row(const mesh::Positions& p, int v) { return p.row(v).transpose(); }

}  // namespace

// ---------------------------------------------------------------------------------------------
// SkeletonBinding

absl::StatusOr<SkeletonBinding> SkeletonBinding::Create(const BodyTemplate& body) {
  RETURN_IF_ERROR(ValidateBodyTemplate(body, 1e-3));
  SkeletonBinding binding;
  binding.skeleton_ = body.skeleton;
  binding.num_vertices_ = body.mesh.num_vertices();
  const mesh::Positions& positions = body.mesh.positions;
  const mesh::Triangles& faces = body.mesh.faces;
  binding.joint_points_.resize(body.skeleton.num_joints());
  for (int j = 0; j < body.skeleton.num_joints(); ++j) {
    const Joint& joint = body.skeleton.joint(j);
    if (joint.fixed()) {
      binding.joint_points_[j] = BindPointToSurface(positions, faces, joint.position);
    }
  }
  binding.head_points_.resize(body.skeleton.num_bones());
  binding.tail_points_.resize(body.skeleton.num_bones());
  for (int b = 0; b < body.skeleton.num_bones(); ++b) {
    const Bone& bone = body.skeleton.bone(b);
    if (bone.head_joint < 0) {
      binding.head_points_[b] = BindPointToSurface(positions, faces, bone.head);
    }
    if (bone.tail_joint < 0) {
      binding.tail_points_[b] = BindPointToSurface(positions, faces, bone.tail);
    }
  }
  return binding;
}

int SkeletonBinding::num_bound_joints() const {
  int count = 0;
  for (const VertexPoint& p : joint_points_) count += p.empty() ? 0 : 1;
  return count;
}

absl::StatusOr<Skeleton> SkeletonBinding::Apply(const mesh::Positions& positions) const {
  if (positions.rows() != num_vertices_) {
    return absl::InvalidArgumentError(absl::StrCat("skeleton binding: body has ", positions.rows(),
                                                   " vertices, the template ", num_vertices_));
  }
  std::vector<Bone> bones = skeleton_.bones();
  std::vector<Joint> joints = skeleton_.joints();
  for (size_t j = 0; j < joints.size(); ++j) {
    if (joint_points_[j].empty()) continue;
    joints[j].position = joint_points_[j].Evaluate(positions);
    joints[j].offset = joints[j].position;
  }
  for (size_t b = 0; b < bones.size(); ++b) {
    if (!head_points_[b].empty()) bones[b].head = head_points_[b].Evaluate(positions);
    if (!tail_points_[b].empty()) bones[b].tail = tail_points_[b].Evaluate(positions);
  }
  // The bones are already in the skeleton's depth-first order, so Create keeps their indices.
  ASSIGN_OR_RETURN(Skeleton skeleton, Skeleton::Create(std::move(bones), std::move(joints)));
  RETURN_IF_ERROR(skeleton.UpdateJoints(positions));
  return skeleton;
}

absl::StatusOr<BodyTemplate> DeformTemplate(const BodyTemplate& body,
                                            const mesh::Positions& positions) {
  if (positions.rows() != body.mesh.num_vertices() || !positions.allFinite()) {
    return absl::InvalidArgumentError(
        absl::StrCat("template '", body.mesh.name, "': new positions must be ",
                     body.mesh.num_vertices(), " finite rows, got ", positions.rows()));
  }
  ASSIGN_OR_RETURN(const SkeletonBinding binding, SkeletonBinding::Create(body));
  BodyTemplate result = body;
  result.mesh.positions = positions;
  result.mesh.normals.resize(0, 3);
  ASSIGN_OR_RETURN(result.skeleton, binding.Apply(positions));
  return result;
}

// ---------------------------------------------------------------------------------------------
// BodyAdapter

namespace {

// A set of bones scaled together to meet one length measurement.
struct LengthGroup {
  std::string measurement;
  std::vector<std::string> bone_names;  // ".*" = both sides; a trailing '*' any suffix
  bool vertical = false;                // scale along world Y (the feet) instead of the bone
  bool chain = false;                   // one of the height chain
  int definition = -1;                  // index in the measurement set
  std::vector<int> bones;
};

std::vector<LengthGroup> MakeLengthGroups() {
  auto group = [](std::string measurement, std::vector<std::string> bones, bool vertical,
                  bool chain) {
    LengthGroup g;
    g.measurement = std::move(measurement);
    g.bone_names = std::move(bones);
    g.vertical = vertical;
    g.chain = chain;
    return g;
  };
  return {
      group("lateralmalleolusheight", {"foot.L", "foot.R"}, true, true),
      group("tibialheight", {"lowerleg01.L", "lowerleg02.L", "lowerleg01.R", "lowerleg02.R"}, false,
            true),
      group("crotchheight", {"upperleg01.L", "upperleg02.L", "upperleg01.R", "upperleg02.R"}, false,
            true),
      group("cervicaleheight", {"spine05", "spine04", "spine03", "spine02", "spine01"}, false,
            true),
      group("stature", {"neck01", "neck02", "neck03"}, false, true),
      group("shoulderelbowlength", {"upperarm01.L", "upperarm02.L", "upperarm01.R", "upperarm02.R"},
            false, false),
      group("radialestylionlength",
            {"lowerarm01.L", "lowerarm02.L", "lowerarm01.R", "lowerarm02.R"}, false, false),
      group("biacromialbreadth", {"clavicle.L", "clavicle.R", "shoulder01.L", "shoulder01.R"},
            false, false),
  };
}

// One girth ring: the girth instance's feature points and where their constraint rows start.
struct Ring {
  int definition = -1;
  int instance = 0;
  int chain = -1;      // home chain (for interpolating an untargeted ring's scale)
  double param = 0.0;  // position along the home chain
  int first_row = 0;   // first row in C
  const GirthInstance* girth = nullptr;
};

// A chain of control points along the torso, a leg or an arm: the girth scale between two
// control points is interpolated linearly in the chain parameter; control -1 is scale 1.
struct Chain {
  std::vector<int> controls;  // ring index or -1
  std::vector<double> params;
};

// Per vertex: the girth map's interpolation between two controls of its chain, and its axis.
struct VertexGirth {
  int a = -1, b = -1;  // ring index or -1 (scale 1)
  double t = 0.0;      // weight of b
  Eigen::Vector3d axis = Eigen::Vector3d::UnitY();
};

// A polyline with arc-length parameter; projections before the start or past the end extend
// the first / last segment.
class Polyline {
 public:
  explicit Polyline(std::vector<Eigen::Vector3d> points) : points_(std::move(points)) {
    length_.push_back(0.0);
    for (size_t i = 1; i < points_.size(); ++i) {
      length_.push_back(length_.back() + (points_[i] - points_[i - 1]).norm());
    }
  }
  // (parameter, direction of the segment) of the point's projection.
  std::pair<double, Eigen::Vector3d> Project(const Eigen::Vector3d& p) const {
    double best = std::numeric_limits<double>::infinity(), param = 0.0;
    Eigen::Vector3d dir = Eigen::Vector3d::UnitY();
    const int n = static_cast<int>(points_.size()) - 1;
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d d = points_[i + 1] - points_[i];
      const double len = d.norm();
      if (len <= 0.0) continue;
      const Eigen::Vector3d u = d / len;
      double t = u.dot(p - points_[i]);
      if (i > 0) t = std::max(t, 0.0);
      if (i < n - 1) t = std::min(t, len);
      const double dist = (points_[i] + t * u - p).squaredNorm();
      if (dist < best) {
        best = dist;
        param = length_[i] + t;
        dir = u;
      }
    }
    return {param, dir};
  }
  // The parameter where the first segment's line reaches height y.
  double ParamAtHeight(double y) const {
    const Eigen::Vector3d d = (points_[1] - points_[0]).normalized();
    return std::abs(d.y()) > 1e-9 ? (y - points_[0].y()) / d.y() : 0.0;
  }

 private:
  std::vector<Eigen::Vector3d> points_;
  std::vector<double> length_;
};

double Mean(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / static_cast<double>(v.size());
}

// The height above the floor at which `asked` places a torso girth (its landmark height, e.g.
// waistheightomphalion for the waist), or NaN when the request names none for it.
double AskedGirthHeight(const MeasurementDefinition& d, const MeasurementMap& asked) {
  if (d.height_measurement.empty()) return std::numeric_limits<double>::quiet_NaN();
  const auto it = asked.find(d.height_measurement);
  return it == asked.end() ? std::numeric_limits<double>::quiet_NaN() : it->second;
}

// Each torso girth whose landmark height `asked` gives is taken at that height (ANSUR II's place)
// instead of at its ring, instance by instance, in `values` (MeasureInstances' layout).
absl::Status TakeGirthsAtAskedHeights(const mesh::Positions& x, const MeasurementSet& ms,
                                      const MeasurementMap& asked, MeasurementInstances& values) {
  const double floor = x.col(1).minCoeff();
  for (size_t d = 0; d < ms.definitions.size(); ++d) {
    const double h = AskedGirthHeight(ms.definitions[d], asked);
    if (std::isnan(h)) continue;
    for (size_t i = 0; i < ms.definitions[d].girths.size(); ++i) {
      ASSIGN_OR_RETURN(const CrossSection at,
                       MeasureGirthAtHeight(x, ms, ms.definitions[d].girths[i], floor + h));
      values[d][i] = at.girth;
    }
  }
  return absl::OkStatus();
}

}  // namespace

struct BodyAdapter::Impl {
  BodyAdapterOptions options;
  SkeletonBinding binding;
  int num_vertices = 0;
  mesh::Positions rest;
  SkinWeights weights;
  std::vector<Bone> bones;
  double height = 0.0;

  std::vector<LengthGroup> groups;
  std::vector<int> group_of_bone;  // per bone, -1 when not scaled
  Eigen::MatrixXd jacobian;        // length measurement (per group) x group scale

  std::vector<Ring> rings;
  std::vector<Chain> chains;
  // Per vertex: the girth scale s as a combination of the ring scales (columns 0..R-1) and 1
  // (column R), and the directions it acts in, Q (the projector across the local axis, see
  // Prepare); the vertex's girth map is I + (s - 1) Q. Both are smoothed over the mesh so the maps
  // of two body parts blend where they meet (the armpits, the groin).
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> scale_weights;
  std::vector<Eigen::Matrix3d> girth_directions;
  std::vector<std::vector<int>> rings_of_definition;

  // The Laplacian system with the ring points as constraints (rows in ring order), factored
  // once; the contour refinement solves with it too.
  std::shared_ptr<const RingConstrainedLaplacian> system;
  // The contour refinement on the same system (§3.4).
  std::unique_ptr<ContourRefiner> contour;
  // The torso landmarks moved to their asked heights (waistheightomphalion, chestheight,
  // buttockheight) between the crotch and the cervicale, which stay where the lengths put them.
  LandmarkLift lift;
  struct LiftedLandmark {
    int definition = -1;  // the height measurement
    int vertex = -1;
  };
  std::vector<LiftedLandmark> lifted;
  int crotch = -1, cervicale = -1;

  // Linear blend skinning with every bone of each group scaled by `scale[group]` along its axis
  // and the upper arms (abduction[0]) and thighs (abduction[1]) turned sideways away from the
  // body by that many radians about their joints, the bones below following rigidly.
  mesh::Positions Lengthen(const Eigen::VectorXd& scale,
                           const std::array<double, 2>& abduction = {0.0, 0.0}) const;
  // upperarm01.L, upperarm01.R, upperleg01.L, upperleg01.R
  std::array<int, 4> abducted_bone = {-1, -1, -1, -1};
  // Per triangle: 0 = elsewhere, 1 = an armpit, 2 = the groin (where limbs meet the torso and
  // a thicker body can fold the skin: see Adapt).
  std::vector<uint8_t> junction;
  std::vector<Eigen::Vector3d> template_normals;  // per triangle (unnormalised)
  // The length measurements (one per group, mean over instances) of a body.
  absl::StatusOr<Eigen::VectorXd> Lengths(const mesh::Positions& positions,
                                          const MeasurementSet& set) const;
};

BodyAdapter::BodyAdapter() : impl_(std::make_unique<Impl>()) {}
BodyAdapter::~BodyAdapter() = default;

mesh::Positions BodyAdapter::Impl::Lengthen(const Eigen::VectorXd& scale,
                                            const std::array<double, 2>& abduction) const {
  const int num_bones = static_cast<int>(bones.size());
  std::vector<Eigen::Matrix3d> rotation(num_bones), linear(num_bones);
  std::vector<Eigen::Vector3d> translation(num_bones);
  for (int b = 0; b < num_bones; ++b) {
    const Bone& bone = bones[b];
    const Eigen::Vector3d head = bone.head;
    Eigen::Vector3d new_head = head;
    Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
    if (bone.parent >= 0) {
      new_head = linear[bone.parent] * head + translation[bone.parent];
      r = rotation[bone.parent];
    }
    for (int i = 0; i < 4; ++i) {
      const double amount = abduction[i / 2];
      if (b == abducted_bone[i] && amount != 0.0) {
        // Turn the limb sideways about its joint (z points forward; the left side is +x).
        const double angle = i % 2 == 0 ? amount : -amount;
        r = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix() * r;
      }
    }
    Eigen::Matrix3d m = Eigen::Matrix3d::Identity();
    const int g = group_of_bone[b];
    if (g >= 0 && scale(g) != 1.0) {
      Eigen::Vector3d axis =
          groups[g].vertical ? Eigen::Vector3d::UnitY() : Eigen::Vector3d(bone.tail - bone.head);
      if (axis.norm() > 1e-9) {
        axis.normalize();
        m += (scale(g) - 1.0) * axis * axis.transpose();
      }
    }
    rotation[b] = r;
    linear[b] = r * m;
    translation[b] = new_head - linear[b] * head;
  }
  mesh::Positions out(num_vertices, 3);
  for (int v = 0; v < num_vertices; ++v) {
    const Eigen::Vector3d p = Row(rest, v);
    Eigen::Vector3d q = Eigen::Vector3d::Zero();
    for (int k = 0; k < weights.max_influences(); ++k) {
      const int b = weights.bones(v, k);
      if (b < 0) continue;
      q += weights.weights(v, k) * (linear[b] * p + translation[b]);
    }
    out.row(v) = q.transpose();
  }
  return out;
}

absl::StatusOr<Eigen::VectorXd> BodyAdapter::Impl::Lengths(const mesh::Positions& positions,
                                                           const MeasurementSet& set) const {
  ASSIGN_OR_RETURN(const MeasurementInstances values, MeasureInstances(positions, set));
  Eigen::VectorXd lengths(groups.size());
  for (size_t g = 0; g < groups.size(); ++g) lengths(g) = Mean(values[groups[g].definition]);
  return lengths;
}

absl::StatusOr<std::shared_ptr<const BodyAdapter>> BodyAdapter::Prepare(
    const BodyTemplate& body, const BodyAdapterOptions& options, const util::CancelToken& cancel) {
  if (options.max_iterations < 0 || !(options.girth_tolerance > 0.0) ||
      !(options.length_tolerance > 0.0) || !(options.ring_weight > 0.0) ||
      !(options.min_ratio > 0.0) || !(options.max_ratio > options.min_ratio)) {
    return absl::InvalidArgumentError("body adapter: bad options");
  }
  RETURN_IF_ERROR(cancel.Check());
  ASSIGN_OR_RETURN(MeasurementSet set, DefineMeasurements(body));
  RETURN_IF_ERROR(cancel.Check());
  std::shared_ptr<BodyAdapter> adapter(new BodyAdapter());
  adapter->body_ = body;
  adapter->set_ = std::make_shared<const MeasurementSet>(std::move(set));
  const MeasurementSet& ms = *adapter->set_;
  Impl& impl = *adapter->impl_;
  impl.options = options;
  ASSIGN_OR_RETURN(impl.binding, SkeletonBinding::Create(body));
  RETURN_IF_ERROR(cancel.Check());
  impl.num_vertices = body.mesh.num_vertices();
  impl.rest = body.mesh.positions;
  impl.weights = body.weights;
  impl.bones = body.skeleton.bones();
  impl.height = impl.rest.col(1).maxCoeff() - impl.rest.col(1).minCoeff();
  const Skeleton& skeleton = body.skeleton;
  auto error = [&](const std::string& what) {
    return absl::InvalidArgumentError(absl::StrCat("template '", body.mesh.name, "': ", what));
  };

  impl.abducted_bone = {skeleton.FindBone("upperarm01.L"), skeleton.FindBone("upperarm01.R"),
                        skeleton.FindBone("upperleg01.L"), skeleton.FindBone("upperleg01.R")};
  for (int b : impl.abducted_bone) {
    if (b < 0) return error("no upperarm01.L/R or upperleg01.L/R bone");
  }
  {
    // Junctions: triangles within 6% of the height of a shoulder joint or of the crotch.
    const double radius = 0.06 * impl.height;
    const int crotch = ms.Landmark("crotch");
    const std::array<Eigen::Vector3d, 3> centers = {
        skeleton.bone(impl.abducted_bone[0]).head, skeleton.bone(impl.abducted_bone[1]).head,
        crotch >= 0 ? Row(impl.rest, crotch) : Eigen::Vector3d::Constant(1e30)};
    const mesh::Triangles& faces = body.mesh.faces;
    impl.junction.assign(faces.rows(), 0);
    impl.template_normals.resize(faces.rows());
    for (int f = 0; f < faces.rows(); ++f) {
      const Eigen::Vector3d a = Row(impl.rest, faces(f, 0)), b = Row(impl.rest, faces(f, 1)),
                            c = Row(impl.rest, faces(f, 2));
      impl.template_normals[f] = (b - a).cross(c - a);
      const Eigen::Vector3d m = (a + b + c) / 3.0;
      for (int i = 0; i < 3; ++i) {
        if ((m - centers[i]).norm() < radius) impl.junction[f] = i < 2 ? 1 : 2;
      }
    }
  }
  impl.lift = LandmarkLift::Create(body.mesh.faces, ms.parts, kSmoothingPasses);
  impl.crotch = ms.Landmark("crotch");
  impl.cervicale = ms.Landmark("cervicale");
  for (const auto& [name, landmark] :
       {std::pair{"waistheightomphalion", "navel"}, std::pair{"chestheight", "bust.L"},
        std::pair{"buttockheight", "buttock"}}) {
    const int d = ms.Find(name), v = ms.Landmark(landmark);
    if (d < 0 || v < 0) return error(absl::StrCat("no landmark '", landmark, "' for ", name));
    impl.lifted.push_back({d, v});
  }
  if (impl.crotch < 0 || impl.cervicale < 0) return error("no crotch or cervicale landmark");
  // Length groups: the bones and everything a foot carries (toes).
  impl.groups = MakeLengthGroups();
  impl.group_of_bone.assign(skeleton.num_bones(), -1);
  for (size_t g = 0; g < impl.groups.size(); ++g) {
    LengthGroup& group = impl.groups[g];
    group.definition = ms.Find(group.measurement);
    if (group.definition < 0) {
      return error(absl::StrCat("no measurement '", group.measurement, "'"));
    }
    for (const std::string& name : group.bone_names) {
      const int b = skeleton.FindBone(name);
      if (b < 0) {
        return error(absl::StrCat("no bone '", name, "' (a MakeHuman skeleton is needed)"));
      }
      for (int d = 0; d < skeleton.num_bones(); ++d) {
        // The feet take their toes with them (same vertical scale); other groups only their bones.
        if (d == b || (group.vertical && skeleton.IsDescendant(d, b))) {
          group.bones.push_back(d);
          impl.group_of_bone[d] = static_cast<int>(g);
        }
      }
    }
  }
  {
    // Jacobian of the lengths in the group scales, by central differences on the length
    // deformation alone (the girth step changes lengths little; the iterations absorb it).
    const int n = static_cast<int>(impl.groups.size());
    impl.jacobian.resize(n, n);
    constexpr double kStep = 0.02;
    for (int g = 0; g < n; ++g) {
      Eigen::VectorXd plus = Eigen::VectorXd::Ones(n), minus = Eigen::VectorXd::Ones(n);
      plus(g) += kStep;
      minus(g) -= kStep;
      ASSIGN_OR_RETURN(const Eigen::VectorXd lp, impl.Lengths(impl.Lengthen(plus), ms));
      ASSIGN_OR_RETURN(const Eigen::VectorXd lm, impl.Lengths(impl.Lengthen(minus), ms));
      impl.jacobian.col(g) = (lp - lm) / (2.0 * kStep);
    }
  }
  RETURN_IF_ERROR(cancel.Check());

  // Rings, in set order, and their constraint rows.
  impl.rings_of_definition.assign(ms.definitions.size(), {});
  int rows = 0;
  for (size_t d = 0; d < ms.definitions.size(); ++d) {
    const MeasurementDefinition& def = ms.definitions[d];
    if (def.kind != MeasurementKind::kGirth) continue;
    for (size_t i = 0; i < def.girths.size(); ++i) {
      Ring ring;
      ring.definition = static_cast<int>(d);
      ring.instance = static_cast<int>(i);
      ring.first_row = rows;
      ring.girth = &def.girths[i];
      rows += static_cast<int>(def.girths[i].ring.size());
      impl.rings_of_definition[d].push_back(static_cast<int>(impl.rings.size()));
      impl.rings.push_back(ring);
    }
  }
  auto ring_of = [&](const std::string& name, const std::string& side) -> int {
    const int d = ms.Find(name);
    if (d < 0) return -2;
    for (int r : impl.rings_of_definition[d]) {
      if (impl.rings[r].girth->side == side) return r;
    }
    return -2;
  };
  auto ring_center = [&](int r) { return impl.rings[r].girth->center.Evaluate(impl.rest); };

  // Chains: the torso (with the neck and head) by height; each leg and arm along its bones.
  {
    Chain torso;
    for (const char* name : {"buttockcircumference", "waistcircumference", "underbustcircumference",
                             "chestcircumference", "neckcircumference"}) {
      const int r = ring_of(name, "");
      if (r < 0) return error(absl::StrCat("no girth '", name, "'"));
      torso.controls.push_back(r);
      torso.params.push_back(ring_center(r).y());
    }
    torso.controls.push_back(-1);  // the head keeps its size
    torso.params.push_back(torso.params.back() + 0.04 * impl.height);
    impl.chains.push_back(torso);
  }
  struct LimbChain {
    std::vector<std::string> joints;  // polyline: bone ends "bone:head" / "bone:tail"
    std::vector<std::string> girths;  // along the limb
    BodyPart part;
    std::string side;
  };
  const std::vector<LimbChain> limbs = {
      {{"upperleg01.L:head", "upperleg02.L:tail", "lowerleg02.L:tail", "foot.L:tail"},
       {"thighcircumference", "lowerthighcircumference", "calfcircumference", "anklecircumference"},
       BodyPart::kLeftLeg,
       "left"},
      {{"upperleg01.R:head", "upperleg02.R:tail", "lowerleg02.R:tail", "foot.R:tail"},
       {"thighcircumference", "lowerthighcircumference", "calfcircumference", "anklecircumference"},
       BodyPart::kRightLeg,
       "right"},
      {{"upperarm01.L:head", "upperarm02.L:tail", "lowerarm02.L:tail", "wrist.L:tail"},
       {"bicepscircumferenceflexed", "forearmcircumferenceflexed", "wristcircumference"},
       BodyPart::kLeftArm,
       "left"},
      {{"upperarm01.R:head", "upperarm02.R:tail", "lowerarm02.R:tail", "wrist.R:tail"},
       {"bicepscircumferenceflexed", "forearmcircumferenceflexed", "wristcircumference"},
       BodyPart::kRightArm,
       "right"},
  };
  std::vector<Polyline> limb_lines;
  for (const LimbChain& limb : limbs) {
    std::vector<Eigen::Vector3d> points;
    for (const std::string& spec : limb.joints) {
      const size_t colon = spec.find(':');
      const int b = skeleton.FindBone(spec.substr(0, colon));
      if (b < 0) return error(absl::StrCat("no bone '", spec.substr(0, colon), "'"));
      points.push_back(spec.substr(colon + 1) == "head" ? skeleton.bone(b).head
                                                        : skeleton.bone(b).tail);
    }
    Polyline line(points);
    Chain chain;
    const bool leg = limb.part == BodyPart::kLeftLeg || limb.part == BodyPart::kRightLeg;
    if (leg) {
      // The hip girth is horizontal: it enters the leg where the leg reaches its height.
      chain.controls.push_back(impl.chains[0].controls[0]);
      chain.params.push_back(line.ParamAtHeight(impl.chains[0].params[0]));
    } else {
      // The shoulder keeps its size at the shoulder joint: the acromion is bone (ANSUR measures
      // the shoulder breadth between the bony points), so a thicker arm must not widen it.
      chain.controls.push_back(-1);
      chain.params.push_back(0.0);
    }
    for (const std::string& name : limb.girths) {
      const int r = ring_of(name, limb.side);
      if (r < 0) return error(absl::StrCat("no ", limb.side, " girth '", name, "'"));
      chain.controls.push_back(r);
      chain.params.push_back(line.Project(ring_center(r)).first);
    }
    chain.controls.push_back(-1);  // hands and feet keep their size
    chain.params.push_back(chain.params.back() + (leg ? 0.04 : 0.03) * impl.height);
    // Keep the parameters increasing (they are, for MakeHuman's body).
    for (size_t i = 1; i < chain.params.size(); ++i) {
      chain.params[i] = std::max(chain.params[i], chain.params[i - 1] + 1e-6);
    }
    impl.chains.push_back(chain);
    limb_lines.push_back(std::move(line));
  }
  for (size_t c = 0; c < impl.chains.size(); ++c) {
    const Chain& chain = impl.chains[c];
    for (size_t i = 0; i < chain.controls.size(); ++i) {
      const int r = chain.controls[i];
      if (r >= 0 && impl.rings[r].chain < 0) {
        impl.rings[r].chain = static_cast<int>(c);
        impl.rings[r].param = chain.params[i];
      }
    }
  }
  auto interpolate = [](const Chain& chain, double param, const Eigen::Vector3d& axis) {
    VertexGirth g;
    g.axis = axis;
    const size_t n = chain.params.size();
    if (param <= chain.params[0]) {
      g.a = g.b = chain.controls[0];
    } else if (param >= chain.params[n - 1]) {
      g.a = g.b = chain.controls[n - 1];
    } else {
      size_t i = 0;
      while (i + 1 < n && chain.params[i + 1] < param) ++i;
      g.a = chain.controls[i];
      g.b = chain.controls[i + 1];
      g.t = (param - chain.params[i]) / (chain.params[i + 1] - chain.params[i]);
    }
    return g;
  };
  std::vector<VertexGirth> vertex_girth(impl.num_vertices);
  const int head_bone = skeleton.FindBone("head");
  if (head_bone < 0) return error("no bone 'head'");
  for (int v = 0; v < impl.num_vertices; ++v) {
    const BodyPart part = ms.parts[v];
    const Eigen::Vector3d p = Row(impl.rest, v);
    if (part == BodyPart::kTorso || part == BodyPart::kHead) {
      vertex_girth[v] = interpolate(impl.chains[0], p.y(), Eigen::Vector3d::UnitY());
      // The head and face keep their size (the neck's girth fades into them by the smoothing).
      const int bone = impl.weights.bones(v, 0);
      if (part == BodyPart::kHead && bone >= 0 && skeleton.IsDescendant(bone, head_bone)) {
        vertex_girth[v].a = vertex_girth[v].b = -1;
      }
      continue;
    }
    for (size_t l = 0; l < limbs.size(); ++l) {
      if (limbs[l].part != part) continue;
      const auto [param, dir] = limb_lines[l].Project(p);
      vertex_girth[v] = interpolate(impl.chains[l + 1], param, dir);
    }
  }
  {
    const int num_rings = static_cast<int>(impl.rings.size());
    using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    RowMatrix weights = RowMatrix::Zero(impl.num_vertices, num_rings + 1);
    RowMatrix axes(impl.num_vertices, 6);  // Q as (xx, yy, zz, xy, xz, yz)
    // The torso widens less towards the armpits: between the chest girth and the shoulder joints
    // its sideways (x) scale fades to none, so the chest does not grow into the arms (front and
    // back still grow: the girth is reached in depth).
    const double chest_y = impl.chains[0].params[3];
    double shoulder_y = 0.0;
    for (const char* name : {"upperarm01.L", "upperarm01.R"}) {
      const int b = skeleton.FindBone(name);
      if (b < 0) return error(absl::StrCat("no bone '", name, "'"));
      shoulder_y += 0.5 * skeleton.bone(b).head.y();
    }
    for (int v = 0; v < impl.num_vertices; ++v) {
      const VertexGirth& g = vertex_girth[v];
      weights(v, g.a >= 0 ? g.a : num_rings) += 1.0 - g.t;
      weights(v, g.b >= 0 ? g.b : num_rings) += g.t;
      Eigen::Matrix3d q = Eigen::Matrix3d::Identity() - g.axis * g.axis.transpose();
      const double y = impl.rest(v, 1);
      if (ms.parts[v] == BodyPart::kTorso && y > chest_y && shoulder_y > chest_y) {
        const double sideways = std::clamp((shoulder_y - y) / (shoulder_y - chest_y), 0.0, 1.0);
        q = Eigen::Vector3d(sideways, 0.0, 1.0).asDiagonal();
      }
      axes.row(v) << q(0, 0), q(1, 1), q(2, 2), q(0, 1), q(0, 2), q(1, 2);
    }
    const geometry::VertexAdjacency adjacency =
        geometry::BuildVertexAdjacency(impl.num_vertices, body.mesh.faces);
    RowMatrix next_weights = weights, next_axes = axes;
    for (int pass = 0; pass < kSmoothingPasses; ++pass) {
      for (int v = 0; v < impl.num_vertices; ++v) {
        const int degree = adjacency.degree(v);
        if (degree == 0) continue;
        Eigen::RowVectorXd w = Eigen::RowVectorXd::Zero(num_rings + 1);
        Eigen::Matrix<double, 1, 6> a = Eigen::Matrix<double, 1, 6>::Zero();
        for (int i = adjacency.offsets[v]; i < adjacency.offsets[v + 1]; ++i) {
          w += weights.row(adjacency.neighbors[i]);
          a += axes.row(adjacency.neighbors[i]);
        }
        next_weights.row(v) = 0.5 * weights.row(v) + (0.5 / degree) * w;
        next_axes.row(v) = 0.5 * axes.row(v) + (0.5 / degree) * a;
      }
      std::swap(weights, next_weights);
      std::swap(axes, next_axes);
    }
    impl.scale_weights = std::move(weights);
    impl.girth_directions.resize(impl.num_vertices);
    for (int v = 0; v < impl.num_vertices; ++v) {
      Eigen::Matrix3d& q = impl.girth_directions[v];
      q << axes(v, 0), axes(v, 3), axes(v, 4), axes(v, 3), axes(v, 1), axes(v, 5), axes(v, 4),
          axes(v, 5), axes(v, 2);
    }
  }
  RETURN_IF_ERROR(cancel.Check());

  // The Laplacian system, factored once.
  {
    std::vector<EdgePoint> constraints;
    constraints.reserve(rows);
    for (const Ring& ring : impl.rings) {
      for (const EdgePoint& e : ring.girth->ring) constraints.push_back(e);
    }
    // Each vertex is also pulled, weakly, towards its length-deformed place: a regularisation
    // (the Laplacian alone leaves some nearly free modes, e.g. the corners of the mouth) that is
    // stronger where the girth map is the identity (head, hands, feet, which are carried rigidly
    // by the skeleton and would otherwise drift beyond the last ring).
    const int num_rings = static_cast<int>(impl.rings.size());
    Eigen::VectorXd anchor(impl.num_vertices);
    for (int v = 0; v < impl.num_vertices; ++v) {
      const double unit = std::clamp(impl.scale_weights(v, num_rings), 0.0, 1.0);
      anchor(v) = kAnchorWeight + kRigidAnchorWeight * unit;
    }
    RETURN_IF_ERROR(cancel.Check());
    auto system =
        RingConstrainedLaplacian::Create(impl.rest, body.mesh.faces, std::move(constraints),
                                         std::move(anchor), options.ring_weight, cancel);
    if (!system.ok()) {
      if (system.status().code() != absl::StatusCode::kInternal) return system.status();
      return absl::InternalError(
          absl::StrCat("template '", body.mesh.name, "': the Laplacian system cannot be factored"));
    }
    impl.system = *std::move(system);
  }
  {
    // The silhouette shows all but the arms; below the crotch it is the two legs.
    SilhouetteRegion region;
    region.shown.resize(impl.num_vertices);
    for (int v = 0; v < impl.num_vertices; ++v) {
      region.shown[v] = ms.parts[v] != BodyPart::kLeftArm && ms.parts[v] != BodyPart::kRightArm;
    }
    region.crotch_vertex = ms.Landmark("crotch");
    ASSIGN_OR_RETURN(ContourRefiner refiner,
                     ContourRefiner::Create(impl.system, body.mesh.faces, std::move(region)));
    impl.contour = std::make_unique<ContourRefiner>(std::move(refiner));
  }
  return std::shared_ptr<const BodyAdapter>(std::move(adapter));
}

namespace {

// Named silhouette levels: the centre height of a girth's ring (mean over its instances).
struct NamedLevel {
  const char* name;
  const char* girth;
};
constexpr NamedLevel kNamedLevels[] = {{"chest", "chestcircumference"},
                                       {"underbust", "underbustcircumference"},
                                       {"waist", "waistcircumference"},
                                       {"hip", "buttockcircumference"},
                                       {"thigh", "thighcircumference"}};

double RingHeight(const MeasurementDefinition& def, const mesh::Positions& p) {
  double sum = 0.0;
  for (const GirthInstance& g : def.girths) sum += g.center.Evaluate(p).y();
  return def.girths.empty() ? 0.0 : sum / static_cast<double>(def.girths.size());
}

// The levels with their names turned into heights above the floor of `p`; with `check_range`,
// INVALID_ARGUMENT for a level below the knee girth's centre or above the cervicale.
absl::StatusOr<std::vector<SilhouetteLevel>> ResolveLevels(const MeasurementSet& ms,
                                                           const mesh::Positions& p,
                                                           std::vector<SilhouetteLevel> levels,
                                                           bool check_range) {
  const double floor = p.col(1).minCoeff();
  for (SilhouetteLevel& level : levels) {
    if (level.name.empty()) continue;
    int d = -1;
    for (const NamedLevel& named : kNamedLevels) {
      if (level.name == named.name) d = ms.Find(named.girth);
    }
    if (d < 0) {
      return absl::InvalidArgumentError(absl::StrCat(
          "unknown silhouette level '", level.name,
          "'; named levels: ", absl::StrJoin(BodyAdapter::SilhouetteLevelNames(), ", "),
          " (or give a height in mm above the floor)"));
    }
    level.height = RingHeight(ms.definitions[d], p) - floor;
  }
  if (!check_range) return levels;
  const int knee = ms.Find("lowerthighcircumference");
  const int cervicale = ms.Landmark("cervicale");
  if (knee < 0 || cervicale < 0) {
    return absl::InvalidArgumentError("silhouette: the template has no knee girth or cervicale");
  }
  const double lo = RingHeight(ms.definitions[knee], p) - floor;
  const double hi = p(cervicale, 1) - floor;
  for (const SilhouetteLevel& level : levels) {
    if (!(level.height >= lo && level.height <= hi)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "silhouette level ", level.name.empty() ? "" : absl::StrCat("'", level.name, "' "), "at ",
          level.height, " mm is outside the refinable range of this body: ", lo, " to ", hi,
          " mm above the floor (the knee girth to the cervicale)"));
    }
  }
  return levels;
}

}  // namespace

const std::vector<std::string>& BodyAdapter::SilhouetteLevelNames() {
  static const std::vector<std::string>* names = [] {
    auto* v = new std::vector<std::string>();
    for (const NamedLevel& named : kNamedLevels) v->push_back(named.name);
    return v;
  }();
  return *names;
}

absl::StatusOr<std::vector<SilhouetteWidth>> BodyAdapter::MeasureSilhouette(
    const mesh::Positions& positions, const std::vector<SilhouetteLevel>& levels) const {
  if (positions.rows() != impl_->num_vertices || !positions.allFinite()) {
    return absl::InvalidArgumentError(absl::StrCat("silhouette: the body must have ",
                                                   impl_->num_vertices, " finite vertices, got ",
                                                   positions.rows()));
  }
  ASSIGN_OR_RETURN(const std::vector<SilhouetteLevel> resolved,
                   ResolveLevels(*set_, positions, levels, false));
  std::vector<double> heights;
  for (const SilhouetteLevel& level : resolved) heights.push_back(level.height);
  return body::MeasureSilhouette(positions, set_->faces, impl_->contour->region(), heights);
}

absl::StatusOr<RefinedBody> BodyAdapter::RefineContours(
    const AdaptedBody& adapted, const std::vector<SilhouetteLevel>& silhouette,
    const util::CancelToken& cancel) const {
  RefinedBody refined;
  refined.body = adapted;
  if (adapted.positions.rows() != impl_->num_vertices || !adapted.positions.allFinite()) {
    return absl::InvalidArgumentError(absl::StrCat("contour refinement: the body must have ",
                                                   impl_->num_vertices, " finite vertices, got ",
                                                   adapted.positions.rows()));
  }
  if (silhouette.empty()) {
    refined.contour.positions = adapted.positions;
    return refined;
  }
  ASSIGN_OR_RETURN(const std::vector<SilhouetteLevel> levels,
                   ResolveLevels(*set_, adapted.positions, silhouette, true));
  ASSIGN_OR_RETURN(refined.contour, impl_->contour->Refine(adapted.positions, levels, cancel));
  refined.body.positions = refined.contour.positions;
  ASSIGN_OR_RETURN(refined.body.skeleton, impl_->binding.Apply(refined.body.positions));
  // Measured as Adapt measures: the torso girths asked at a landmark height taken there.
  ASSIGN_OR_RETURN(MeasurementInstances values, MeasureInstances(refined.body.positions, *set_));
  RETURN_IF_ERROR(
      TakeGirthsAtAskedHeights(refined.body.positions, *set_, adapted.requested, values));
  refined.body.measured.clear();
  for (size_t d = 0; d < set_->definitions.size(); ++d) {
    refined.body.measured[set_->definitions[d].name] = Mean(values[d]);
  }
  return refined;
}

std::vector<std::string> BodyAdapter::AcceptedNames() const {
  std::vector<std::string> names;
  for (const MeasurementDefinition& d : set_->definitions) {
    if (d.kind != MeasurementKind::kDerived) names.push_back(d.name);
  }
  return names;
}

absl::StatusOr<AdaptedBody> BodyAdapter::Adapt(const MeasurementMap& targets,
                                               const util::CancelToken& cancel) const {
  const MeasurementSet& ms = *set_;
  const Impl& impl = *impl_;
  const BodyAdapterOptions& options = impl.options;
  const int num_defs = static_cast<int>(ms.definitions.size());
  const double nan = std::numeric_limits<double>::quiet_NaN();

  // --- Validation.
  std::vector<double> target(num_defs, nan);
  for (const auto& [name, value] : targets) {
    const int d = ms.Find(name);
    if (d < 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("unknown measurement '", name,
                       "'; body adaptation accepts: ", absl::StrJoin(AcceptedNames(), ", ")));
    }
    const MeasurementDefinition& def = ms.definitions[d];
    if (def.kind == MeasurementKind::kDerived) {
      return absl::InvalidArgumentError(absl::StrCat("measurement '", name, "' is derived (",
                                                     def.minuend, " - ", def.subtrahend,
                                                     "); give those instead"));
    }
    if (!std::isfinite(value) || value <= 0.0) {
      return absl::InvalidArgumentError(
          absl::StrCat("measurement '", name, "' must be a positive length in mm, got ", value));
    }
    const double lo = options.min_ratio * def.template_value;
    const double hi = options.max_ratio * def.template_value;
    if (value < lo || value > hi) {
      return absl::InvalidArgumentError(absl::StrCat(
          "measurement '", name, "' = ", value, " mm is outside the range the template '",
          body_.mesh.name, "' can be adapted to: [", lo, ", ", hi, "] mm (", options.min_ratio,
          " to ", options.max_ratio, " times its ", def.template_value, " mm)"));
    }
    target[d] = value;
  }

  // --- Length targets: the height chain is completed from the given heights.
  const int num_groups = static_cast<int>(impl.groups.size());
  Eigen::VectorXd template_lengths(num_groups), length_target(num_groups);
  std::vector<bool> active(num_groups, false);
  std::vector<int> chain;
  for (int g = 0; g < num_groups; ++g) {
    template_lengths(g) = ms.definitions[impl.groups[g].definition].template_value;
    length_target(g) = template_lengths(g);
    if (impl.groups[g].chain) {
      chain.push_back(g);
    } else if (!std::isnan(target[impl.groups[g].definition])) {
      length_target(g) = target[impl.groups[g].definition];
      active[g] = true;
    }
  }
  {
    // Heights bottom to top: the floor (0) is given.
    std::vector<double> given_value = {0.0};
    std::vector<int> given_index = {-1};
    for (size_t i = 0; i < chain.size(); ++i) {
      const double t = target[impl.groups[chain[i]].definition];
      if (std::isnan(t)) continue;
      if (t <= given_value.back()) {
        return absl::InvalidArgumentError(absl::StrCat(
            "height '", impl.groups[chain[i]].measurement, "' = ", t,
            " mm must be above the lower heights of the chain (",
            given_index.back() < 0 ? std::string("the floor")
                                   : impl.groups[chain[given_index.back()]].measurement,
            " = ", given_value.back(), " mm)"));
      }
      given_value.push_back(t);
      given_index.push_back(static_cast<int>(i));
    }
    if (given_index.size() > 1) {
      auto template_height = [&](int i) { return i < 0 ? 0.0 : template_lengths(chain[i]); };
      for (size_t i = 0; i < chain.size(); ++i) {
        active[chain[i]] = true;
        // The given heights around chain position i.
        size_t upper = 1;
        while (upper < given_index.size() && given_index[upper] < static_cast<int>(i)) ++upper;
        if (upper < given_index.size()) {
          const int a = given_index[upper - 1], b = given_index[upper];
          const double ratio = (given_value[upper] - given_value[upper - 1]) /
                               (template_height(b) - template_height(a));
          length_target(chain[i]) =
              given_value[upper - 1] +
              ratio * (template_height(static_cast<int>(i)) - template_height(a));
        } else {
          // Above the highest given height: the template's segment lengths.
          const int a = given_index.back();
          length_target(chain[i]) =
              given_value.back() + template_height(static_cast<int>(i)) - template_height(a);
        }
      }
    }
  }
  std::vector<int> active_groups;
  for (int g = 0; g < num_groups; ++g) {
    if (active[g]) active_groups.push_back(g);
  }
  Eigen::MatrixXd jacobian(active_groups.size(), active_groups.size());
  for (size_t i = 0; i < active_groups.size(); ++i) {
    for (size_t j = 0; j < active_groups.size(); ++j) {
      jacobian(i, j) = impl.jacobian(active_groups[i], active_groups[j]);
    }
  }
  const Eigen::FullPivLU<Eigen::MatrixXd> jacobian_lu(
      active_groups.empty() ? Eigen::MatrixXd::Identity(1, 1) : jacobian);
  Eigen::VectorXd scale = Eigen::VectorXd::Ones(num_groups);
  auto newton_step = [&](const Eigen::VectorXd& measured) {
    if (active_groups.empty()) return;
    Eigen::VectorXd residual(active_groups.size());
    for (size_t i = 0; i < active_groups.size(); ++i) {
      residual(i) = length_target(active_groups[i]) - measured(active_groups[i]);
    }
    const Eigen::VectorXd step = jacobian_lu.solve(residual);
    for (size_t i = 0; i < active_groups.size(); ++i) {
      scale(active_groups[i]) = std::clamp(scale(active_groups[i]) + step(i), 0.3, 3.0);
    }
  };
  newton_step(template_lengths);

  // --- Girth targets per ring.
  const int num_rings = static_cast<int>(impl.rings.size());
  std::vector<double> ring_target(num_rings, nan);
  for (int r = 0; r < num_rings; ++r) ring_target[r] = target[impl.rings[r].definition];
  std::vector<double> ring_goal = ring_target;  // corrected each round
  std::vector<double> previous_goal(num_rings, nan), previous_measured(num_rings, nan);

  // Arms and legs are turned away from the body only when the skin folds where they meet it.
  std::array<double, 2> abduction = {0.0, 0.0};
  AdaptedBody result;
  result.requested = targets;
  // The asked landmark heights, and per landmark how far its knot is set beyond the asked height
  // (the girth step moves a landmark a little; each round corrects by the last round's miss).
  struct AskedLandmark {
    int vertex = -1;
    int definition = -1;
    double height = 0.0;
    double correction = 0.0;
    bool reachable = true;  // false when the map's slope bound held the knot back
  };
  std::vector<AskedLandmark> asked_landmarks;
  for (const Impl::LiftedLandmark& l : impl.lifted) {
    if (!std::isnan(target[l.definition])) {
      asked_landmarks.push_back({l.vertex, l.definition, target[l.definition], 0.0, true});
    }
  }
  mesh::Positions x;
  for (int round = 0;; ++round) {
    RETURN_IF_ERROR(cancel.Check());
    mesh::Positions lengthened = impl.Lengthen(scale, abduction);
    if (!asked_landmarks.empty()) {
      const double floor = lengthened.col(1).minCoeff();
      const double low = lengthened(impl.crotch, 1), high = lengthened(impl.cervicale, 1);
      std::vector<HeightKnot> knots = {{low, low}, {high, high}};
      for (AskedLandmark& l : asked_landmarks) {
        const double from = lengthened(l.vertex, 1);
        if (!(from > low && from < high)) {
          l.reachable = false;
          continue;
        }
        knots.push_back({from, floor + l.height + l.correction});
      }
      const HeightMap map(knots, kMinLiftSlope);
      for (AskedLandmark& l : asked_landmarks) {
        const double from = lengthened(l.vertex, 1);
        if (!(from > low && from < high)) continue;
        l.reachable = std::abs(map(from) - (floor + l.height + l.correction)) < 1e-6;
      }
      lengthened = impl.lift.Apply(lengthened, map);
    }

    // Girth deformation of the rings.
    std::vector<double> ring_scale(num_rings, nan);
    std::vector<Eigen::Vector3d> centers(num_rings), normals(num_rings);
    std::vector<std::vector<Eigen::Vector3d>> points(num_rings);
    for (int r = 0; r < num_rings; ++r) {
      const GirthInstance& girth = *impl.rings[r].girth;
      for (const EdgePoint& e : girth.ring) points[r].push_back(e.Evaluate(lengthened));
      Eigen::Vector3d c = Eigen::Vector3d::Zero();
      for (const Eigen::Vector3d& p : points[r]) c += p;
      c /= static_cast<double>(points[r].size());
      Eigen::Vector3d n = Eigen::Vector3d::UnitY();
      if (!girth.horizontal) {
        Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
        for (const Eigen::Vector3d& p : points[r]) cov += (p - c) * (p - c).transpose();
        n = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(cov).eigenvectors().col(0);
      }
      centers[r] = c;
      normals[r] = n;
      if (std::isnan(ring_goal[r])) continue;
      const Eigen::Vector3d helper =
          std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
      const Eigen::Vector3d u = n.cross(helper).normalized(), w = n.cross(u);
      std::vector<Eigen::Vector2d> flat;
      for (const Eigen::Vector3d& p : points[r]) flat.emplace_back(u.dot(p - c), w.dot(p - c));
      const double current = ConvexHullPerimeter(std::move(flat));
      ring_scale[r] = current > 0.0 ? ring_goal[r] / current : 1.0;
    }
    // Untargeted rings: interpolated between the targeted ones of their chain.
    for (int r = 0; r < num_rings; ++r) {
      if (!std::isnan(ring_scale[r])) continue;
      const Ring& ring = impl.rings[r];
      double below_param = -std::numeric_limits<double>::infinity();
      double above_param = std::numeric_limits<double>::infinity();
      int below = -1, above = -1;
      const Chain& c = impl.chains[ring.chain];
      for (size_t i = 0; i < c.controls.size(); ++i) {
        const int o = c.controls[i];
        // Controls without a ring (the head, hands and feet) keep scale 1.
        if (o >= 0 && std::isnan(ring_target[o])) continue;
        const double p = c.params[i];
        if (p <= ring.param && p > below_param) {
          below_param = p;
          below = o;
        }
        if (p >= ring.param && p < above_param) {
          above_param = p;
          above = o;
        }
      }
      // Targeted rings have their scales already.
      const double sb = std::isinf(below_param) ? nan : below < 0 ? 1.0 : ring_scale[below];
      const double sa = std::isinf(above_param) ? nan : above < 0 ? 1.0 : ring_scale[above];
      if (std::isnan(sb) && std::isnan(sa)) {
        ring_scale[r] = 1.0;
      } else if (std::isnan(sb)) {
        ring_scale[r] = sa;
      } else if (std::isnan(sa) || above_param <= below_param) {
        ring_scale[r] = sb;
      } else {
        const double t = (ring.param - below_param) / (above_param - below_param);
        ring_scale[r] = (1.0 - t) * sb + t * sa;
      }
    }
    // Constraint targets p' and the turned differential coordinates.
    Eigen::MatrixXd ring_positions(impl.system->num_constraints(), 3);
    for (int r = 0; r < num_rings; ++r) {
      const Eigen::Vector3d& c = centers[r];
      const Eigen::Vector3d& n = normals[r];
      for (size_t i = 0; i < points[r].size(); ++i) {
        const Eigen::Vector3d d = points[r][i] - c;
        const Eigen::Vector3d along = n.dot(d) * n;
        ring_positions.row(impl.rings[r].first_row + static_cast<int>(i)) =
            (c + along + ring_scale[r] * (d - along)).transpose();
      }
    }
    Eigen::VectorXd scales(num_rings + 1);
    for (int r = 0; r < num_rings; ++r) scales(r) = ring_scale[r];
    scales(num_rings) = 1.0;
    const Eigen::VectorXd vertex_scale = impl.scale_weights * scales;
    Eigen::MatrixXd delta = impl.system->Delta(lengthened);
    for (int v = 0; v < impl.num_vertices; ++v) {
      const Eigen::Vector3d d = delta.row(v).transpose();
      delta.row(v) = (d + (vertex_scale(v) - 1.0) * (impl.girth_directions[v] * d)).transpose();
    }
    RETURN_IF_ERROR(cancel.Check());
    ASSIGN_OR_RETURN(x, impl.system->Solve(delta, ring_positions, lengthened));

    // Measure and correct. A torso girth whose landmark height is asked is taken at that height
    // (ANSUR II's place), not at its ring's: the ring is only the handle that shapes it.
    ASSIGN_OR_RETURN(MeasurementInstances values, MeasureInstances(x, ms));
    RETURN_IF_ERROR(TakeGirthsAtAskedHeights(x, ms, targets, values));
    const double floor = x.col(1).minCoeff();
    double worst_girth = 0.0, worst_length = 0.0;
    for (int r = 0; r < num_rings; ++r) {
      if (std::isnan(ring_target[r])) continue;
      const double m = values[impl.rings[r].definition][impl.rings[r].instance];
      worst_girth = std::max(worst_girth, std::abs(m - ring_target[r]));
    }
    for (AskedLandmark& l : asked_landmarks) {
      const double miss = l.height - (x(l.vertex, 1) - floor);
      if (l.reachable) worst_length = std::max(worst_length, std::abs(miss));
      l.correction = std::clamp(l.correction + miss, -kMaxLiftCorrection, kMaxLiftCorrection);
    }
    Eigen::VectorXd measured_lengths(num_groups);
    for (int g = 0; g < num_groups; ++g) {
      measured_lengths(g) = Mean(values[impl.groups[g].definition]);
      const int d = impl.groups[g].definition;
      if (!std::isnan(target[d])) {
        worst_length = std::max(worst_length, std::abs(measured_lengths(g) - target[d]));
      }
    }
    // Folded skin at an armpit or the groin: the thicker torso and limbs press into each other
    // (narrow shoulders with a broad chest, heavy thighs). A person then holds the limbs further
    // out: turn them away from the body a little more and go round again.
    std::array<int, 3> folds = {0, 0, 0};
    for (int f = 0; f < static_cast<int>(impl.junction.size()); ++f) {
      if (impl.junction[f] == 0) continue;
      const Eigen::Vector3d a = Row(x, ms.faces(f, 0)), b = Row(x, ms.faces(f, 1)),
                            c = Row(x, ms.faces(f, 2));
      if ((b - a).cross(c - a).dot(impl.template_normals[f]) <= 0.0) ++folds[impl.junction[f]];
    }
    bool turned = false;
    for (int i = 0; i < 2; ++i) {
      if (folds[i + 1] > 0 && abduction[i] < kMaxAbduction - 1e-9) {
        abduction[i] = std::min(kMaxAbduction, abduction[i] + kAbductionStep);
        turned = true;
      }
    }
    result.iterations = round;
    result.abduction = abduction;
    const bool done = worst_girth <= options.girth_tolerance &&
                      worst_length <= options.length_tolerance && !turned;
    if (done || round >= options.max_iterations) {
      result.measured.clear();
      for (int d = 0; d < num_defs; ++d) result.measured[ms.definitions[d].name] = Mean(values[d]);
      for (const AskedLandmark& l : asked_landmarks) {
        const double met = x(l.vertex, 1) - floor;
        if (l.reachable || std::abs(met - l.height) <= options.length_tolerance) continue;
        const MeasurementDefinition& def = ms.definitions[l.definition];
        result.warnings.push_back(absl::StrFormat(
            "%s = %.0f mm is out of this body's reach: its landmark keeps at least %.0f%% of "
            "its unlifted distance to the crotch (%.0f mm), the cervicale and the other "
            "landmarks, so it is at %.0f mm; the girth it places is still taken at %.0f mm",
            def.name, l.height, 100.0 * kMinLiftSlope, x(impl.crotch, 1) - floor, met, l.height));
      }
      result.girth_heights.clear();
      for (int r = 0; r < num_rings; ++r) {
        const MeasurementDefinition& def = ms.definitions[impl.rings[r].definition];
        const double h = AskedGirthHeight(def, targets);
        const double y = std::isnan(h) ? impl.rings[r].girth->center.Evaluate(x).y() - floor : h;
        // The mean over the instances (both sides of a limb).
        result.girth_heights[def.name] +=
            y / static_cast<double>(impl.rings_of_definition[impl.rings[r].definition].size());
      }
      break;
    }
    for (int r = 0; r < num_rings; ++r) {
      if (std::isnan(ring_target[r])) continue;
      const double m = values[impl.rings[r].definition][impl.rings[r].instance];
      if (m <= 0.0) continue;
      // A girth taken at its ring follows the ring's goal one to one: the ratio step. One taken
      // at another height follows it less (the ring is only nearby): a secant step on the last
      // two rounds, bounded to the ratio step's size twice over, converges there.
      double next = ring_goal[r] * ring_target[r] / m;
      if (!std::isnan(previous_goal[r]) && std::abs(m - previous_measured[r]) > 1e-6) {
        const double slope = (ring_goal[r] - previous_goal[r]) / (m - previous_measured[r]);
        if (slope > 0.0) {
          const double secant = ring_goal[r] + slope * (ring_target[r] - m);
          const double ratio_step = next - ring_goal[r];
          next = ring_goal[r] + std::clamp(secant - ring_goal[r], -2.0 * std::abs(ratio_step),
                                           2.0 * std::abs(ratio_step));
        }
      }
      previous_goal[r] = ring_goal[r];
      previous_measured[r] = m;
      ring_goal[r] = next;
    }
    newton_step(measured_lengths);
  }
  result.positions = std::move(x);
  ASSIGN_OR_RETURN(result.skeleton, impl.binding.Apply(result.positions));
  return result;
}

}  // namespace tryon::body
