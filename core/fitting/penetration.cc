#include "core/fitting/penetration.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <string>

#include "absl/strings/str_cat.h"
#include "core/geometry/mesh_normals.h"
#include "core/util/parallel_for.h"

namespace tryon::fitting {
namespace {

// Vertices per ParallelFor task and between two polls of the CancelToken.
constexpr int kChunk = 512;

}  // namespace

namespace {

// The way out of the body at the closest point: from the surface towards the query outside, the
// other way inside; the face normal on (or numerically on) the surface.
Eigen::Vector3d OutwardDirection(const geometry::TriangleIndex& body,
                                 const geometry::TriangleIndex::Hit& hit,
                                 const Eigen::Vector3d& query, double distance) {
  const Eigen::Vector3d out = query - hit.point;
  const double length = out.norm();
  if (!(length > 1e-9)) return body.face_normal(hit.face);
  return distance < 0 ? Eigen::Vector3d(-out / length) : Eigen::Vector3d(out / length);
}

// The crease rule's reach beyond 4x the depth, in body units (mm): a vertex right on the skin
// still looks a few mm across a tight crease.
constexpr double kCreaseReachFloor = 10.0;

// In a crease (armpit, crotch) one push can land within the clearance of the facing surface:
// a few more pushes settle it; beyond that the crease is narrower than twice the clearance.
constexpr int kMaxPushes = 4;

}  // namespace

double SkinUnder(const geometry::TriangleIndex& body, const Eigen::Vector3d& query,
                 const Eigen::Vector3d* garment_normal, geometry::TriangleIndex::Hit* hit,
                 Eigen::Vector3d* outward, bool* crease) {
  if (crease != nullptr) *crease = false;
  const double distance = body.SignedDistance(query, hit);
  if (hit->face < 0) return distance;
  if (garment_normal != nullptr && garment_normal->squaredNorm() > 0 &&
      body.face_normal(hit->face).dot(*garment_normal) < 0) {
    // Crease: the closest skin faces the garment's inside. Take the closest skin facing its way,
    // unless that is much farther than the crease (the far side of a limb is no better).
    // Skin facing the garment's way (n_f . n > 0) and within reach, both filtered inside the
    // tree: a predicate would visit every face of the crease's far side closer than the answer,
    // and the search would walk on past the reach.
    const double reach = 4.0 * std::abs(distance) + kCreaseReachFloor;
    geometry::TriangleIndex::FaceFilter facing_way;
    facing_way.facing = garment_normal->normalized();
    facing_way.max_distance = reach;
    const geometry::TriangleIndex::Hit same_side = body.ClosestIf(query, facing_way);
    if (same_side.face >= 0) {
      *hit = same_side;
      *outward = body.face_normal(same_side.face);
      if (crease != nullptr) *crease = true;
      // Inside the body (in the facing part) it must be pushed whatever its height over this skin.
      return std::min(distance, (query - same_side.point).dot(*outward));
    }
  }
  *outward = OutwardDirection(body, *hit, query, distance);
  return distance;
}

bool ProjectOutside(const geometry::TriangleIndex& body, const Eigen::Vector3d& query,
                    double clearance, Eigen::Vector3d* projected, double* signed_distance,
                    const Eigen::Vector3d* garment_normal) {
  geometry::TriangleIndex::Hit hit;
  Eigen::Vector3d outward;
  double distance = SkinUnder(body, query, garment_normal, &hit, &outward);
  if (signed_distance != nullptr) *signed_distance = distance;
  if (!(distance < clearance) || hit.face < 0) return false;
  // To the clearance over the plane through the skin point, normal to the outward direction.
  // Off a face's interior, or radially off an edge or a vertex, that is the skin point plus the
  // clearance. Across a crease it keeps what lies along the chosen skin: snapping to the skin
  // point would put every vertex whose chosen point is one skin vertex or edge on one point, and
  // the garment's triangles there would collapse.
  auto lift = [&](const Eigen::Vector3d& q) {
    return Eigen::Vector3d(q + (clearance - (q - hit.point).dot(outward)) * outward);
  };
  Eigen::Vector3d p = lift(query);
  // Re-check only what the push could have spoiled; stop at the first push that is clear
  // (the tolerance absorbs rounding of the exact clearance).
  for (int k = 1; k < kMaxPushes; ++k) {
    distance = SkinUnder(body, p, garment_normal, &hit, &outward);
    if (distance >= clearance * (1 - 1e-9) - 1e-12 || hit.face < 0) break;
    p = lift(p);
  }
  *projected = p;
  return true;
}

double GarmentOrientation(const geometry::TriangleIndex& body, const mesh::Positions& positions,
                          const mesh::Positions& normals, double near) {
  const int n = static_cast<int>(positions.rows());
  const int stride = std::max(1, n / 256);
  int agree = 0, disagree = 0;
  for (int v = 0; v < n && body.num_faces() > 0; v += stride) {
    if (normals.row(v).squaredNorm() == 0) continue;
    const geometry::TriangleIndex::Hit hit = body.Closest(positions.row(v).transpose());
    if (hit.face < 0 || hit.squared_distance > near * near) continue;
    (body.face_normal(hit.face).dot(normals.row(v).transpose()) >= 0 ? agree : disagree) += 1;
  }
  return disagree > agree ? -1.0 : 1.0;
}

mesh::Positions OutwardGarmentNormals(const geometry::TriangleIndex& body,
                                      const mesh::Triangles& garment_faces,
                                      const mesh::Positions& positions, double near) {
  mesh::Positions normals = geometry::VertexNormals(positions, garment_faces);
  return GarmentOrientation(body, positions, normals, near) * normals;
}

absl::StatusOr<PenetrationReport> PushOutOfBody(const geometry::TriangleIndex& body,
                                                const mesh::Triangles& garment_faces,
                                                mesh::Positions& positions,
                                                const PenetrationOptions& options,
                                                const std::vector<uint8_t>& movable,
                                                const util::CancelToken& cancel) {
  if (!(options.clearance >= 0) || !std::isfinite(options.clearance)) {
    return absl::InvalidArgumentError(
        absl::StrCat("push-out: clearance must be finite and >= 0, got ", options.clearance));
  }
  if (!(options.max_depth > 0)) {
    return absl::InvalidArgumentError(
        absl::StrCat("push-out: max_depth must be > 0, got ", options.max_depth));
  }
  const int n = static_cast<int>(positions.rows());
  if (!movable.empty() && static_cast<int>(movable.size()) != n) {
    return absl::InvalidArgumentError(absl::StrCat("push-out: garment has ", n, " vertices but ",
                                                   movable.size(), " movable flags"));
  }
  if (!positions.allFinite()) {
    return absl::InvalidArgumentError("push-out: garment positions are not finite");
  }
  if (garment_faces.rows() > 0 && (garment_faces.minCoeff() < 0 || garment_faces.maxCoeff() >= n)) {
    return absl::InvalidArgumentError(
        absl::StrCat("push-out: a garment face index is outside [0, ", n, ")"));
  }
  PenetrationReport report;
  if (n == 0 || body.num_faces() == 0) return report;
  const mesh::Positions normals = options.crease_rule && garment_faces.rows() > 0
                                      ? OutwardGarmentNormals(body, garment_faces, positions)
                                      : mesh::Positions();

  // Per-vertex outcome, merged after the parallel pass: 0 clear, 1 moved, 2 too deep, 3 pinned.
  std::vector<uint8_t> outcome(n, 0);
  std::vector<double> before(n), displacement(n, 0.0);
  const int chunks = (n + kChunk - 1) / kChunk;
  std::atomic<bool> stop{false};
  util::ParallelFor(chunks, options.threads, [&](int chunk) {
    if (stop.load(std::memory_order_relaxed)) return;
    if (!cancel.Check().ok()) {
      stop = true;
      return;
    }
    const int end = std::min(n, (chunk + 1) * kChunk);
    for (int v = chunk * kChunk; v < end; ++v) {
      const Eigen::Vector3d q = positions.row(v).transpose();
      Eigen::Vector3d target;
      const Eigen::Vector3d normal = normals.rows() > 0
                                         ? Eigen::Vector3d(normals.row(v).transpose())
                                         : Eigen::Vector3d::Zero();
      if (!ProjectOutside(body, q, options.clearance, &target, &before[v], &normal)) continue;
      if (!movable.empty() && !movable[v]) {
        outcome[v] = 3;
      } else if (-before[v] > options.max_depth) {
        outcome[v] = 2;
      } else {
        outcome[v] = 1;
        displacement[v] = (target - q).norm();
        positions.row(v) = target.transpose();
      }
    }
  });
  if (absl::Status s = cancel.Check(); !s.ok()) return s;

  for (int v = 0; v < n; ++v) {
    if (before[v] < 0) {
      ++report.inside_before;
      report.max_depth_before = std::max(report.max_depth_before, -before[v]);
    }
    if (before[v] < options.clearance) ++report.below_clearance_before;
    report.moved += outcome[v] == 1;
    report.too_deep += outcome[v] == 2;
    report.max_displacement = std::max(report.max_displacement, displacement[v]);
  }
  // Re-measure: a push can land inside another body part where two parts nearly touch.
  std::vector<uint8_t> inside_after(n, 0);
  util::ParallelFor(chunks, options.threads, [&](int chunk) {
    const int end = std::min(n, (chunk + 1) * kChunk);
    for (int v = chunk * kChunk; v < end; ++v) {
      if (outcome[v] == 0) continue;  // untouched and clear before: still clear
      inside_after[v] = body.SignedDistance(positions.row(v).transpose()) < 0;
    }
  });
  for (int v = 0; v < n; ++v) report.inside_after += inside_after[v];
  return report;
}

}  // namespace tryon::fitting
