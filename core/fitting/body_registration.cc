#include "core/fitting/body_registration.h"

#include <algorithm>
#include <cmath>
#include <memory>

#include <Eigen/SparseCholesky>

#include "absl/strings/str_cat.h"
#include "core/geometry/local_rotations.h"
#include "core/geometry/mesh_normals.h"
#include "core/geometry/triangle_index.h"
#include "core/geometry/vertex_adjacency.h"
#include "core/status_macros.h"
#include "core/util/parallel_for.h"

namespace tryon::fitting {
namespace {

using SparseMatrix = Eigen::SparseMatrix<double>;

// The uniform graph Laplacian: (L d)_i = d_i - mean of the neighbours' d. Rows of vertices no
// face uses are zero (their displacement is set by the data term alone), and so are the rows of
// open-border vertices: their one-sided mean is not zero for an affine field, so it would pull a
// stretched part (a limb's cut end, a hole's rim) back towards its reference length.
SparseMatrix UniformLaplacian(const geometry::VertexAdjacency& adjacency) {
  const int n = adjacency.num_vertices();
  std::vector<Eigen::Triplet<double>> entries;
  entries.reserve(n + adjacency.neighbors.size());
  for (int v = 0; v < n; ++v) {
    const int degree = adjacency.degree(v);
    if (degree == 0 || adjacency.on_boundary[v]) continue;
    entries.emplace_back(v, v, 1.0);
    for (int i = adjacency.offsets[v]; i < adjacency.offsets[v + 1]; ++i) {
      entries.emplace_back(v, adjacency.neighbors[i], -1.0 / degree);
    }
  }
  SparseMatrix laplacian(n, n);
  laplacian.setFromTriplets(entries.begin(), entries.end());
  return laplacian;
}

// How much vertex v's one-ring grew from `from` to `to` (root mean square of the edge-length
// ratios): a body of other proportions has larger or smaller Laplacian coordinates.
double RingScale(const geometry::VertexAdjacency& adjacency, const mesh::Positions& from,
                 const mesh::Positions& to, int v) {
  double sum_from = 0, sum_to = 0;
  for (int i = adjacency.offsets[v]; i < adjacency.offsets[v + 1]; ++i) {
    const int w = adjacency.neighbors[i];
    sum_from += (from.row(w) - from.row(v)).squaredNorm();
    sum_to += (to.row(w) - to.row(v)).squaredNorm();
  }
  return sum_from > 0 ? std::sqrt(sum_to / sum_from) : 1.0;
}

}  // namespace

absl::StatusOr<BodyRegistration> RegisterBody(
    const mesh::TriMesh& reference, const BodySegmentation& reference_segmentation,
    const mesh::TriMesh& target, const BodySegmentation& target_segmentation,
    const mesh::Positions& initial, const std::vector<uint8_t>& trusted,
    const BodyRegistrationOptions& options, const util::CancelToken& cancel,
    const BodyPartIndex* given_target_parts) {
  const int n = reference.num_vertices();
  if (static_cast<int>(reference_segmentation.vertex_part.size()) != n || initial.rows() != n ||
      (!trusted.empty() && static_cast<int>(trusted.size()) != n)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "body registration: the segmentation, the initial points and the trust flags must have "
        "one entry per vertex of body '",
        reference.name, "' (", n, ")"));
  }
  if (static_cast<int>(target_segmentation.vertex_part.size()) != target.num_vertices() ||
      target.num_faces() == 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("body registration: body '", target.name,
                     "' has no faces or its segmentation another size"));
  }
  if (!(options.smoothness_start > 0) || !(options.smoothness_end > 0) || options.levels < 1 ||
      options.iterations_per_level < 1 || !(options.untrusted_weight > 0) ||
      !(options.untrusted_weight <= 1)) {
    return absl::InvalidArgumentError(
        "body registration: smoothness must be > 0, levels and iterations >= 1, untrusted_weight "
        "in (0, 1]");
  }

  const geometry::VertexAdjacency adjacency = geometry::BuildVertexAdjacency(n, reference.faces);
  const std::vector<int> ring =
      PartBorderRings(adjacency, reference_segmentation, options.border_rings);
  const SparseMatrix laplacian = UniformLaplacian(adjacency);
  const SparseMatrix bending = laplacian.transpose() * laplacian;
  std::unique_ptr<const BodyPartIndex> own_parts;
  ASSIGN_OR_RETURN(const BodyPartIndex* target_parts,
                   PartIndexOrBuild(given_target_parts, target, target_segmentation, own_parts));
  const geometry::TriangleIndex& target_surface = target_parts->surface();
  const double min_cos = std::cos(options.max_normal_angle_degrees * M_PI / 180.0);

  BodyRegistration out;
  const mesh::Positions& x = reference.positions;
  const Eigen::MatrixXd laplacian_x = laplacian * x;  // the reference's Laplacian coordinates
  mesh::Positions goal = initial;
  mesh::Positions positions = initial;
  std::vector<int> hint(n, -1);

  // The closest accepted target point of every vertex at `positions`; returns the mean distance
  // of the accepted ones and counts the rejected.
  auto closest_points = [&]() {
    const mesh::Positions normals = geometry::VertexNormals(positions, reference.faces);
    std::vector<double> distance(n, -1.0);
    util::ParallelFor(n, 2, [&](int v) {
      const Eigen::Vector3d p = positions.row(v).transpose();
      // Faces of the vertex's part (any part near a border) whose normal is within the angle of
      // the vertex's; a vertex without a normal (no face) has no acceptable point.
      geometry::TriangleIndex::FaceFilter filter;
      if (ring[v] < 0) filter = BodyPartIndex::WithACornerIn(reference_segmentation.part(v));
      filter.facing = normals.row(v).transpose();
      filter.min_cosine = min_cos;
      geometry::TriangleIndex::Hit hit;
      if (!filter.facing.isZero(0.0)) hit = target_surface.ClosestIf(p, filter, hint[v]);
      if (hit.face < 0) {
        goal.row(v) = positions.row(v);
        return;
      }
      hint[v] = hit.face;
      goal.row(v) = hit.point.transpose();
      distance[v] = std::sqrt(hit.squared_distance);
    });
    double sum = 0;
    int accepted = 0;
    for (double d : distance) {
      if (d < 0) continue;
      sum += d;
      ++accepted;
    }
    out.rejected = n - accepted;
    out.mean_distance.push_back(accepted > 0 ? sum / accepted : 0.0);
  };

  Eigen::SimplicialLLT<SparseMatrix> solver;
  for (int level = 0; level < options.levels; ++level) {
    const double t = options.levels > 1 ? static_cast<double>(level) / (options.levels - 1) : 0.0;
    const double lambda =
        options.smoothness_start * std::pow(options.smoothness_end / options.smoothness_start, t);
    // The first level weighs the rough correspondence by trust; from then on every vertex has a
    // closest point of the same standing.
    Eigen::VectorXd weight = Eigen::VectorXd::Ones(n);
    if (level == 0 && !trusted.empty()) {
      for (int v = 0; v < n; ++v) {
        if (!trusted[v]) weight[v] = options.untrusted_weight;
      }
    }
    SparseMatrix system = lambda * bending;
    for (int v = 0; v < n; ++v) system.coeffRef(v, v) += weight[v];
    if (level == 0) solver.analyzePattern(system);
    solver.factorize(system);
    ++out.factorizations;
    if (solver.info() != Eigen::Success) {
      return absl::InternalError(
          absl::StrCat("body registration: factorisation failed for body '", reference.name, "'"));
    }
    for (int iteration = 0; iteration < options.iterations_per_level; ++iteration) {
      RETURN_IF_ERROR(cancel.Check());
      if (level > 0 || iteration > 0) closest_points();
      // The bending term asks each vertex's Laplacian coordinate to be the reference's, turned by
      // the ring's current rotation: a limb turned about its joint costs nothing.
      const std::vector<Eigen::Matrix3d> rotation =
          geometry::LocalRotations(adjacency, reference.faces, x, positions);
      Eigen::MatrixXd turned(n, 3);
      for (int v = 0; v < n; ++v) {
        turned.row(v) =
            (RingScale(adjacency, x, positions, v) * rotation[v] * laplacian_x.row(v).transpose())
                .transpose();
      }
      const Eigen::MatrixXd rhs =
          weight.asDiagonal() * goal + lambda * (laplacian.transpose() * turned);
      positions = solver.solve(rhs);
    }
  }
  closest_points();
  out.positions = std::move(positions);
  return out;
}

}  // namespace tryon::fitting
