#include "core/fitting/body_matching.h"

#include <algorithm>
#include <cmath>
#include <memory>

#include "absl/strings/str_cat.h"
#include "core/geometry/point_index.h"
#include "core/geometry/triangle_index.h"
#include "core/geometry/vertex_adjacency.h"
#include "core/status_macros.h"
#include "core/util/parallel_for.h"

namespace tryon::fitting {

namespace {

absl::Status Invalid(const mesh::TriMesh& body, const std::string& why) {
  return absl::InvalidArgumentError(absl::StrCat("body '", body.name, "': ", why));
}

double Height(const mesh::TriMesh& body) {
  const Eigen::Vector3d lo = body.positions.colwise().minCoeff();
  const Eigen::Vector3d hi = body.positions.colwise().maxCoeff();
  return (hi - lo).maxCoeff();
}

double MeanEdgeLength(const mesh::TriMesh& body) {
  double sum = 0;
  for (int f = 0; f < body.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) {
      sum += (body.positions.row(body.faces(f, k)) - body.positions.row(body.faces(f, (k + 1) % 3)))
                 .norm();
    }
  }
  return sum / std::max(1, 3 * body.num_faces());
}

// The axis of one body part: band centroids along the Morse function, each with the band's mean
// Morse value and a twist-free reference direction.
struct PartAxis {
  std::vector<Eigen::Vector3d> centre, tangent, reference;
  std::vector<double> level;  // mean Morse value per band, increasing
  double d_min = 0, d_max = 1;
  // Where length along the part is measured from: d_min for the head and the limbs (their joint
  // contour), the armpit level for the torso (see MatchBodies).
  double origin = 0;
  double length() const { return d_max - origin; }
};

// A vertex of a part in cylindrical coordinates about the part's axis. Length along the part is
// the Morse function itself (a geodesic length from the head top): d - origin.
struct Cylindrical {
  double l = 0;    // d - origin (negative above the torso's armpit line)
  double s = 0;    // l / length
  double phi = 0;  // angle about the axis from the reference direction
  double rho = 0;  // distance from the axis
};

struct BodyParts {
  std::vector<std::vector<int>> vertices;            // per part
  std::vector<PartAxis> axis;                        // per part
  Eigen::Vector3d down = -Eigen::Vector3d::UnitY();  // torso axis, head to crotch
  Eigen::Vector3d front = Eigen::Vector3d::UnitZ();
};

double Fraction(const PartAxis& axis, double d) {
  return std::clamp((d - axis.d_min) / std::max(axis.d_max - axis.d_min, 1e-12), 0.0, 1.0);
}

// Fractional band index of Morse value d: piecewise linear through the band levels, extrapolated
// past the first and last band (so the ends of a part are not flattened).
double BandOf(const PartAxis& axis, double d) {
  const int last = static_cast<int>(axis.level.size()) - 1;
  if (last == 0) return 0;
  int k = 0;
  while (k < last - 1 && d > axis.level[k + 1]) ++k;
  const double span = axis.level[k + 1] - axis.level[k];
  return k + (span > 0 ? (d - axis.level[k]) / span : 0.0);
}

template <typename T>
T Lerp(const std::vector<T>& values, double u) {
  const int last = static_cast<int>(values.size()) - 1;
  if (last == 0) return values[0];
  const int k0 = std::clamp(static_cast<int>(std::floor(u)), 0, last - 1);
  const double f = u - k0;
  return (1 - f) * values[k0] + f * values[k0 + 1];
}

// Axis point, unit tangent and unit reference (orthogonal to the tangent) at band index u.
void FrameAt(const PartAxis& axis, double u, Eigen::Vector3d& centre, Eigen::Vector3d& t,
             Eigen::Vector3d& r) {
  centre = Lerp(axis.centre, u);
  t = Lerp(axis.tangent, u).normalized();
  r = Lerp(axis.reference, u);
  r = (r - r.dot(t) * t).normalized();
}

Cylindrical ToCylindrical(const PartAxis& axis, double d, const Eigen::Vector3d& p) {
  Cylindrical c;
  c.l = d - axis.origin;
  c.s = c.l / std::max(axis.length(), 1e-12);
  Eigen::Vector3d centre, t, r;
  FrameAt(axis, BandOf(axis, d), centre, t, r);
  Eigen::Vector3d q = p - centre;
  q -= q.dot(t) * t;
  c.phi = std::atan2(q.dot(t.cross(r)), q.dot(r));
  c.rho = q.norm();
  return c;
}

Eigen::Vector3d FromCylindrical(const PartAxis& axis, double d, double phi, double rho) {
  Eigen::Vector3d centre, t, r;
  FrameAt(axis, BandOf(axis, d), centre, t, r);
  return centre + rho * (std::cos(phi) * r + std::sin(phi) * t.cross(r));
}

// The least rotation taking unit `from` onto unit `to`. Near the antipode that rotation is not
// unique (FromTwoVectors would pick an axis from rounding noise, differently band by band), so
// there it turns about the axis orthogonal to `from` and `front`: a limb pointing straight up
// from a downward torso axis flips front to back consistently.
Eigen::Quaterniond TwistFreeTurn(const Eigen::Vector3d& from, const Eigen::Vector3d& to,
                                 const Eigen::Vector3d& front) {
  if (from.dot(to) > -0.999) return Eigen::Quaterniond::FromTwoVectors(from, to);
  const Eigen::Vector3d side = from.cross(front).normalized();
  const Eigen::Quaterniond half(Eigen::AngleAxisd(M_PI, side));
  return Eigen::Quaterniond::FromTwoVectors(half * from, to) * half;
}

BodyParts BuildParts(const mesh::TriMesh& body, const BodySegmentation& seg,
                     const Eigen::VectorXd& morse, int bands, const Eigen::Vector3d& front) {
  BodyParts out;
  out.vertices.resize(kNumBodyParts);
  out.axis.resize(kNumBodyParts);
  for (int v = 0; v < body.num_vertices(); ++v) {
    if (std::isfinite(morse[v])) out.vertices[seg.vertex_part[v]].push_back(v);
  }
  for (int p = 0; p < kNumBodyParts; ++p) {
    PartAxis& axis = out.axis[p];
    const std::vector<int>& verts = out.vertices[p];
    if (verts.empty()) continue;
    axis.d_min = axis.d_max = morse[verts[0]];
    for (int v : verts) {
      axis.d_min = std::min(axis.d_min, morse[v]);
      axis.d_max = std::max(axis.d_max, morse[v]);
    }
    axis.origin = axis.d_min;
    // The torso's length runs from the armpit line: the neck contour (the least perimeter) lies
    // 25 cm below the head top on one body and 37 cm on another (MakeHuman against the SMPL
    // template), the armpits within a centimetre, so measured from the neck a collar would climb
    // the neck. Above the line, l is negative.
    if (p == static_cast<int>(BodyPart::kTorso) && seg.armpit_level > axis.d_min &&
        seg.armpit_level < axis.d_max) {
      axis.origin = seg.armpit_level;
    }
    std::vector<Eigen::Vector3d> sum(bands, Eigen::Vector3d::Zero());
    std::vector<double> level_sum(bands, 0.0);
    std::vector<int> count(bands, 0);
    for (int v : verts) {
      const int k = std::min(bands - 1, static_cast<int>(Fraction(axis, morse[v]) * bands));
      sum[k] += body.positions.row(v).transpose();
      level_sum[k] += morse[v];
      ++count[k];
    }
    // Empty bands (tiny parts, coarse meshes) are dropped.
    for (int k = 0; k < bands; ++k) {
      if (count[k] == 0) continue;
      axis.centre.push_back(sum[k] / count[k]);
      axis.level.push_back(level_sum[k] / count[k]);
    }
    const int filled = static_cast<int>(axis.centre.size());
    axis.tangent.resize(filled);
    for (int k = 0; k < filled; ++k) {
      Eigen::Vector3d t =
          axis.centre[std::min(k + 1, filled - 1)] - axis.centre[std::max(k - 1, 0)];
      if (!(t.norm() > 0)) t = axis.centre.back() - axis.centre.front();
      if (!(t.norm() > 0)) t = -Eigen::Vector3d::UnitY();
      axis.tangent[k] = t.normalized();
    }
  }
  const PartAxis& torso = out.axis[static_cast<int>(BodyPart::kTorso)];
  if (!torso.centre.empty() && (torso.centre.back() - torso.centre.front()).norm() > 0) {
    out.down = (torso.centre.back() - torso.centre.front()).normalized();
  }
  out.front = (front - front.dot(out.down) * out.down).normalized();
  // Reference directions: the torso's front turned by the least rotation from the torso's axis
  // onto the local axis (no twist about the limb).
  for (PartAxis& axis : out.axis) {
    axis.reference.resize(axis.tangent.size());
    for (size_t k = 0; k < axis.tangent.size(); ++k) {
      axis.reference[k] = TwistFreeTurn(out.down, axis.tangent[k], out.front) * out.front;
    }
  }
  return out;
}

absl::StatusOr<Eigen::VectorXd> MorseOf(const mesh::TriMesh& body, const BodySegmentation& seg,
                                        const util::CancelToken& cancel) {
  if (seg.morse.size() == body.num_vertices()) return seg.morse;
  int top = seg.head_top;
  if (top < 0) body.positions.col(1).maxCoeff(&top);
  return HeatGeodesicDistance(body, top, {}, cancel);
}

// See BodyMatchingOptions::border_rings and smoothing_iterations.
void SmoothDisplacements(const mesh::TriMesh& reference, const BodySegmentation& reference_seg,
                         const BodyPartIndex& target_parts, const BodyMatchingOptions& options,
                         BodyMatch& match) {
  const int n = reference.num_vertices();
  const geometry::VertexAdjacency adjacency = geometry::BuildVertexAdjacency(n, reference.faces);
  const std::vector<int> ring = PartBorderRings(adjacency, reference_seg, options.border_rings);
  mesh::Positions t = match.image - reference.positions;
  mesh::Positions next = t;
  auto sweep = [&](bool border_only, double weight) {
    for (int v = 0; v < n; ++v) {
      const int degree = adjacency.degree(v);
      // Open-border vertices keep theirs: their one-sided mean would drag them inwards.
      if (degree == 0 || adjacency.on_boundary[v] || (border_only && ring[v] < 0)) continue;
      Eigen::RowVector3d mean = Eigen::RowVector3d::Zero();
      for (int i = adjacency.offsets[v]; i < adjacency.offsets[v + 1]; ++i) {
        mean += t.row(adjacency.neighbors[i]);
      }
      next.row(v) = (1 - weight) * t.row(v) + weight * mean / degree;
    }
    std::swap(t, next);
    next = t;
  };
  for (int k = 0; k < options.border_iterations; ++k) sweep(true, 1.0);
  for (int k = 0; k < options.smoothing_iterations; ++k) sweep(false, 0.5);
  const bool smoothed_all = options.smoothing_iterations > 0;
  util::ParallelFor(n, 2, [&](int v) {
    if (!smoothed_all && ring[v] < 0) return;
    const Eigen::Vector3d guess = (reference.positions.row(v) + t.row(v)).transpose();
    // Snap onto the faces of the vertex's part, or anywhere near a border (its neighbours across
    // it).
    const geometry::TriangleIndex::Hit hit =
        ring[v] >= 0 ? target_parts.surface().Closest(guess)
                     : target_parts.surface().ClosestIf(
                           guess, BodyPartIndex::WithACornerIn(reference_seg.part(v)));
    match.image.row(v) = (hit.face >= 0 ? hit.point : guess).transpose();
  });
}

}  // namespace

bool SharesTopology(const mesh::TriMesh& a, const mesh::TriMesh& b) {
  return a.num_vertices() == b.num_vertices() && a.num_faces() == b.num_faces() &&
         a.faces == b.faces;
}

absl::StatusOr<BodyMatch> MatchBodies(const mesh::TriMesh& reference,
                                      const BodySegmentation& reference_segmentation,
                                      const mesh::TriMesh& target,
                                      const BodySegmentation& target_segmentation,
                                      const BodyMatchingOptions& options,
                                      const util::CancelToken& cancel,
                                      const BodyPartIndex* given_target_parts) {
  if (static_cast<int>(reference_segmentation.vertex_part.size()) != reference.num_vertices()) {
    return Invalid(reference, "segmentation has another vertex count");
  }
  if (static_cast<int>(target_segmentation.vertex_part.size()) != target.num_vertices()) {
    return Invalid(target, "segmentation has another vertex count");
  }
  const double h_ref = Height(reference), h_target = Height(target);
  if (!(h_ref > 0) || !(h_target > 0) || h_ref > 3 * h_target || h_target > 3 * h_ref) {
    return Invalid(target, absl::StrCat("is ", h_target, " tall against ", h_ref,
                                        " for the reference: bodies in different units?"));
  }
  BodyMatch out;
  const int n = reference.num_vertices();
  if (SharesTopology(reference, target) && !options.force_parameterised) {
    out.shared_topology = true;
    out.image = target.positions;
    out.trusted.assign(n, 1);
    return out;
  }
  const int bands = std::max(2, options.axis_samples);
  ASSIGN_OR_RETURN(const Eigen::VectorXd morse_ref,
                   MorseOf(reference, reference_segmentation, cancel));
  ASSIGN_OR_RETURN(const Eigen::VectorXd morse_target,
                   MorseOf(target, target_segmentation, cancel));
  const BodyParts parts_ref =
      BuildParts(reference, reference_segmentation, morse_ref, bands, options.front);
  const BodyParts parts_target =
      BuildParts(target, target_segmentation, morse_target, bands, options.front);
  std::unique_ptr<const BodyPartIndex> own_parts;
  ASSIGN_OR_RETURN(const BodyPartIndex* target_parts,
                   PartIndexOrBuild(given_target_parts, target, target_segmentation, own_parts));
  const geometry::TriangleIndex& target_surface = target_parts->surface();
  const double trust = options.trust_distance * MeanEdgeLength(target);
  out.image.resize(n, 3);
  out.image = reference.positions;  // vertices no part covers stay (untrusted)
  out.trusted.assign(n, 0);
  for (int p = 0; p < kNumBodyParts; ++p) {
    RETURN_IF_ERROR(cancel.Check());
    const std::vector<int>& ref_verts = parts_ref.vertices[p];
    const std::vector<int>& target_verts = parts_target.vertices[p];
    if (ref_verts.empty()) continue;
    if (target_verts.empty()) {
      return Invalid(target, absl::StrCat("has no ", BodyPartName(static_cast<BodyPart>(p)),
                                          " to match the reference's"));
    }
    const PartAxis& axis_ref = parts_ref.axis[p];
    const PartAxis& axis_target = parts_target.axis[p];
    std::vector<Cylindrical> cyl_ref(ref_verts.size()), cyl_target(target_verts.size());
    double radius = 0;
    for (size_t i = 0; i < ref_verts.size(); ++i) {
      const int v = ref_verts[i];
      cyl_ref[i] = ToCylindrical(axis_ref, morse_ref[v], reference.positions.row(v).transpose());
      radius += cyl_ref[i].rho;
    }
    radius /= ref_verts.size();
    const bool size = options.mode == MatchMode::kSizePreserving;
    const double length_ref = axis_ref.length();
    const double length_target = axis_target.length();
    // (length, R cos phi, R sin phi): the angle weighs like arc length on the mean circumference.
    auto key = [&](const Cylindrical& c) {
      return Eigen::Vector3d(size ? c.l : c.s * length_ref, radius * std::cos(c.phi),
                             radius * std::sin(c.phi));
    };
    geometry::PointIndex3::Points keys(target_verts.size(), 3);
    for (size_t i = 0; i < target_verts.size(); ++i) {
      const int v = target_verts[i];
      cyl_target[i] =
          ToCylindrical(axis_target, morse_target[v], target.positions.row(v).transpose());
      keys.row(i) = key(cyl_target[i]).transpose();
    }
    const geometry::PointIndex3 index(keys);
    // Faces of the part (any corner in it): the snap must not jump onto a neighbouring part.
    const geometry::TriangleIndex::FaceFilter in_part =
        BodyPartIndex::WithACornerIn(static_cast<BodyPart>(p));
    util::ParallelFor(static_cast<int>(ref_verts.size()), 2, [&](int i) {
      const Cylindrical& c = cyl_ref[i];
      const double l = size ? std::min(c.l, length_target) : c.s * length_target;
      const Eigen::Vector3d q = key(c);
      const std::vector<int> near = index.KNearest(q, std::max(1, options.neighbours));
      double weight_sum = 0, rho = 0;
      const double nearest = (index.point(near[0]) - q).norm();
      for (int j : near) {
        const double w = 1.0 / (1e-9 + (index.point(j) - q).squaredNorm());
        rho += w * cyl_target[j].rho;
        weight_sum += w;
      }
      rho /= weight_sum;
      const Eigen::Vector3d guess =
          FromCylindrical(axis_target, axis_target.origin + l, c.phi, rho);
      const int v = ref_verts[i];
      const bool inside = !size || c.l <= length_target;
      out.trusted[v] = inside && nearest <= trust;
      out.image.row(v) = guess.transpose();
      // With smoothing on, SmoothDisplacements snaps every vertex once at the end.
      if (options.smoothing_iterations > 0) return;
      const geometry::TriangleIndex::Hit hit = target_surface.ClosestIf(guess, in_part);
      if (hit.face < 0) return;
      out.image.row(v) = hit.point.transpose();
      if (std::sqrt(hit.squared_distance) > trust) out.trusted[v] = 0;
    });
  }
  RETURN_IF_ERROR(cancel.Check());
  SmoothDisplacements(reference, reference_segmentation, *target_parts, options, out);
  if (options.register_bodies) {
    ASSIGN_OR_RETURN(
        BodyRegistration registration,
        RegisterBody(reference, reference_segmentation, target, target_segmentation, out.image,
                     out.trusted, options.registration, cancel, target_parts));
    out.image = std::move(registration.positions);
  }
  return out;
}

}  // namespace tryon::fitting
