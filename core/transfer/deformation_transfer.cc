#include "core/transfer/deformation_transfer.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include <Eigen/Dense>
#include <Eigen/SparseCore>

#include "absl/strings/str_cat.h"
#include "core/geometry/connected_components.h"
#include "core/util/sparse_cholesky.h"

namespace tryon::transfer {
namespace {

// A triangle whose doubled area |n| is below this fraction of its longest squared edge is
// degenerate: its frame V = [v2-v1, v3-v1, v4-v1] would be (numerically) singular.
constexpr double kDegenerateRatio = 1e-12;
// Zero face weights are raised to this fraction of the mean weight (see the header).
constexpr double kMinRelativeWeight = 1e-8;
// How many faces are processed between two polls of the CancelToken.
constexpr int kCancelStride = 4096;

using SparseMatrix = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;
// Per-face operator: rows are the face's unknowns (v1, v2, v3, v4), columns the 3 equations.
using FaceOperator = Eigen::Matrix<double, 4, 3>;
// Right-hand sides and solutions: one row per unknown, x/y/z side by side.
using Rows3 = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;

bool IsDegenerate(const Eigen::Vector3d& p1, const Eigen::Vector3d& p2, const Eigen::Vector3d& p3) {
  const double doubled_area = (p2 - p1).cross(p3 - p1).norm();
  const double longest_sq =
      std::max({(p2 - p1).squaredNorm(), (p3 - p2).squaredNorm(), (p1 - p3).squaredNorm()});
  return !(doubled_area > kDegenerateRatio * longest_sq);  // also catches NaN and zero edges
}

Eigen::Vector3d Corner(const mesh::Positions& positions, const mesh::Triangles& faces, int f,
                       int k) {
  return positions.row(faces(f, k)).transpose();
}

absl::Status CheckFaces(const std::string& what, int num_vertices, const mesh::Triangles& faces) {
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int v = faces(f, k);
      if (v < 0 || v >= num_vertices) {
        return absl::InvalidArgumentError(absl::StrCat(what, ": face ", f, " has vertex index ", v,
                                                       " out of range [0, ", num_vertices, ")"));
      }
    }
  }
  return absl::OkStatus();
}

absl::Status CheckFinite(const std::string& what, const mesh::Positions& positions) {
  for (Eigen::Index v = 0; v < positions.rows(); ++v) {
    if (!positions.row(v).allFinite()) {
      return absl::InvalidArgumentError(
          absl::StrCat(what, ": vertex ", v, " has a non-finite coordinate"));
    }
  }
  return absl::OkStatus();
}

absl::Status DegenerateFaceError(const std::string& what, const mesh::Triangles& faces, int f) {
  return absl::InvalidArgumentError(
      absl::StrCat(what, ": face ", f, " (vertices ", faces(f, 0), ", ", faces(f, 1), ", ",
                   faces(f, 2), ") is degenerate (zero or near-zero area); remove or repair it"));
}

}  // namespace

Eigen::Matrix3d SumnerFrame(const Eigen::Vector3d& p1, const Eigen::Vector3d& p2,
                            const Eigen::Vector3d& p3) {
  Eigen::Matrix3d frame;
  frame.col(0) = p2 - p1;
  frame.col(1) = p3 - p1;
  const Eigen::Vector3d n = frame.col(0).cross(frame.col(1));
  const double length = n.norm();
  frame.col(2) = length > 0.0 ? Eigen::Vector3d(n / std::sqrt(length)) : Eigen::Vector3d::Zero();
  return frame;
}

absl::StatusOr<DeformationGradients> ComputeDeformationGradients(const mesh::Positions& reference,
                                                                 const mesh::Positions& deformed,
                                                                 const mesh::Triangles& faces) {
  if (reference.rows() != deformed.rows()) {
    return absl::InvalidArgumentError(absl::StrCat("deformation gradients: reference has ",
                                                   reference.rows(), " vertices but deformed has ",
                                                   deformed.rows()));
  }
  const int num_vertices = static_cast<int>(reference.rows());
  if (absl::Status s = CheckFaces("deformation gradients", num_vertices, faces); !s.ok()) return s;
  if (absl::Status s = CheckFinite("deformation gradients (reference)", reference); !s.ok()) {
    return s;
  }
  if (absl::Status s = CheckFinite("deformation gradients (deformed)", deformed); !s.ok()) return s;
  const int num_faces = static_cast<int>(faces.rows());
  DeformationGradients gradients(num_faces);
  for (int f = 0; f < num_faces; ++f) {
    const Eigen::Vector3d r1 = Corner(reference, faces, f, 0);
    const Eigen::Vector3d r2 = Corner(reference, faces, f, 1);
    const Eigen::Vector3d r3 = Corner(reference, faces, f, 2);
    if (IsDegenerate(r1, r2, r3)) {
      return DegenerateFaceError("deformation gradients (reference)", faces, f);
    }
    const Eigen::Matrix3d frame_inverse = SumnerFrame(r1, r2, r3).inverse();
    gradients[f] = SumnerFrame(Corner(deformed, faces, f, 0), Corner(deformed, faces, f, 1),
                               Corner(deformed, faces, f, 2)) *
                   frame_inverse;
  }
  return gradients;
}

// The least-squares problem, written per face j with Vt_j^-1 = Q_j (the target's inverse frame):
//   X_j Q_j = [x2 - x1, x3 - x1, x4 - x1] Q_j = sum_k x_k (E Q_j)_k,   E = [-1 -1 -1; I3]
// so column c of X_j Q_j is linear in the face's four unknowns with coefficients G_j = E Q_j
// (4 x 3). Stacking the 3 equations of every face gives the sparse A (3F x unknowns), the same for
// x, y and z; row block j of A is G_j^T. A is never stored: the normal matrix A^T W A is the sum of
// the per-face blocks w_j G_j G_j^T, and the right-hand side A^T W B the sum of w_j G_j S_j^T.
// With the fourth vertex eliminated (row 3 of G_j is g = Q_j.row(2)) the blocks become
// w_j G3 P G3^T and w_j G3 P S_j^T with P = I - g^T g / |g|^2 (the Schur complement).
struct DeformationTransfer::Impl {
  std::string name;
  int num_vertices = 0;
  int num_faces = 0;
  bool eliminated = true;
  mesh::Triangles faces;
  // Column of each vertex in the system, -1 for the pinned vertex of each component (and for
  // isolated vertices, which are components of their own).
  std::vector<int> unknown_of_vertex;
  int num_vertex_unknowns = 0;
  int num_unknowns = 0;
  // w_j G_j (or w_j G3 P with row 3 zero when eliminated): right-hand side = op * S_j^T.
  std::vector<FaceOperator> face_operators;
  geometry::Components components;
  std::vector<Eigen::Vector3d> reference_centroids;
  std::vector<int> component_sizes;
  // The factor (core/util/sparse_cholesky.h); its three-column solve reads the factor once for
  // x, y and z.
  util::SparseCholesky solver;

  absl::StatusOr<mesh::Positions> Solve(const DeformationGradients& gradients,
                                        const std::vector<Eigen::Vector3d>& offsets,
                                        const util::CancelToken& cancel) const;
};

DeformationTransfer::DeformationTransfer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
DeformationTransfer::~DeformationTransfer() = default;

absl::StatusOr<std::shared_ptr<const DeformationTransfer>> DeformationTransfer::Prepare(
    const mesh::TriMesh& target_reference, const std::vector<double>& face_weights,
    const util::CancelToken& cancel) {
  return Prepare(target_reference, face_weights, DeformationTransferOptions{}, cancel);
}

absl::StatusOr<std::shared_ptr<const DeformationTransfer>> DeformationTransfer::Prepare(
    const mesh::TriMesh& target_reference, const std::vector<double>& face_weights,
    const DeformationTransferOptions& options, const util::CancelToken& cancel) {
  const std::string what = absl::StrCat("mesh '", target_reference.name, "'");
  const mesh::Positions& positions = target_reference.positions;
  const mesh::Triangles& faces = target_reference.faces;
  const int num_vertices = target_reference.num_vertices();
  const int num_faces = target_reference.num_faces();
  if (num_faces == 0) return absl::InvalidArgumentError(absl::StrCat(what, " has no faces"));
  if (absl::Status s = CheckFaces(what, num_vertices, faces); !s.ok()) return s;
  if (absl::Status s = CheckFinite(what, positions); !s.ok()) return s;

  // Face weights: validated, zeros raised to a small fraction of the mean.
  std::vector<double> weights(num_faces, 1.0);
  if (!face_weights.empty()) {
    if (static_cast<int>(face_weights.size()) != num_faces) {
      return absl::InvalidArgumentError(absl::StrCat(
          what, ": ", face_weights.size(), " face weights given for ", num_faces, " faces"));
    }
    double sum = 0.0;
    for (int f = 0; f < num_faces; ++f) {
      const double w = face_weights[f];
      if (!std::isfinite(w) || w < 0.0) {
        return absl::InvalidArgumentError(absl::StrCat(what, ": face ", f, " has weight ", w,
                                                       "; weights must be finite and >= 0"));
      }
      sum += w;
    }
    if (!(sum > 0.0)) {
      return absl::InvalidArgumentError(absl::StrCat(what, ": all face weights are zero"));
    }
    const double floor = kMinRelativeWeight * sum / num_faces;
    for (int f = 0; f < num_faces; ++f) weights[f] = std::max(face_weights[f], floor);
  }

  auto impl = std::make_unique<Impl>();
  impl->name = target_reference.name;
  impl->num_vertices = num_vertices;
  impl->num_faces = num_faces;
  impl->eliminated = options.eliminate_fourth_vertices;
  impl->faces = faces;

  // Components, their reference centroids, and one pinned vertex (the lowest index) each.
  impl->components = geometry::ConnectedComponents(num_vertices, faces);
  const int num_components = impl->components.count;
  impl->reference_centroids.assign(num_components, Eigen::Vector3d::Zero());
  impl->component_sizes.assign(num_components, 0);
  impl->unknown_of_vertex.assign(num_vertices, -1);
  std::vector<bool> pinned(num_components, false);
  int next = 0;
  for (int v = 0; v < num_vertices; ++v) {
    const int c = impl->components.vertex_component[v];
    impl->reference_centroids[c] += positions.row(v).transpose();
    ++impl->component_sizes[c];
    if (!pinned[c]) {
      pinned[c] = true;  // the component's first vertex stays at the origin during the solve
    } else {
      impl->unknown_of_vertex[v] = next++;
    }
  }
  for (int c = 0; c < num_components; ++c) {
    impl->reference_centroids[c] /= static_cast<double>(impl->component_sizes[c]);
  }
  impl->num_vertex_unknowns = next;
  impl->num_unknowns = next + (impl->eliminated ? 0 : num_faces);
  if (absl::Status s = cancel.Check(); !s.ok()) return s;

  // Per-face operators and the lower triangle of the normal matrix, as triplets.
  const int block = impl->eliminated ? 3 : 4;
  std::vector<Eigen::Triplet<double, int>> triplets;
  triplets.reserve(static_cast<size_t>(num_faces) * (block * (block + 1) / 2));
  impl->face_operators.resize(num_faces);
  Eigen::Matrix<double, 4, 3> e;
  e << -1, -1, -1, 1, 0, 0, 0, 1, 0, 0, 0, 1;
  for (int f = 0; f < num_faces; ++f) {
    if (f % kCancelStride == 0) {
      if (absl::Status s = cancel.Check(); !s.ok()) return s;
    }
    const Eigen::Vector3d p1 = Corner(positions, faces, f, 0);
    const Eigen::Vector3d p2 = Corner(positions, faces, f, 1);
    const Eigen::Vector3d p3 = Corner(positions, faces, f, 2);
    if (IsDegenerate(p1, p2, p3)) return DegenerateFaceError(what, faces, f);
    const Eigen::Matrix3d q = SumnerFrame(p1, p2, p3).inverse();
    const FaceOperator g = e * q;
    FaceOperator& op = impl->face_operators[f];
    Eigen::Matrix4d element;
    if (impl->eliminated) {
      const Eigen::RowVector3d g4 = g.row(3);
      const Eigen::Matrix3d projector =
          Eigen::Matrix3d::Identity() - g4.transpose() * g4 / g4.squaredNorm();
      op.topRows<3>() = weights[f] * g.topRows<3>() * projector;
      op.row(3).setZero();
      element.topLeftCorner<3, 3>() = op.topRows<3>() * g.topRows<3>().transpose();
    } else {
      op = weights[f] * g;
      element = op * g.transpose();
    }
    int unknowns[4];
    for (int k = 0; k < 3; ++k) unknowns[k] = impl->unknown_of_vertex[faces(f, k)];
    unknowns[3] = impl->num_vertex_unknowns + f;
    for (int a = 0; a < block; ++a) {
      if (unknowns[a] < 0) continue;
      for (int b = 0; b <= a; ++b) {
        if (unknowns[b] < 0) continue;
        // Symmetric element: store (max, min) so only the lower triangle is filled.
        triplets.emplace_back(std::max(unknowns[a], unknowns[b]),
                              std::min(unknowns[a], unknowns[b]),
                              0.5 * (element(a, b) + element(b, a)));
      }
    }
  }
  SparseMatrix normal(impl->num_unknowns, impl->num_unknowns);
  normal.setFromTriplets(triplets.begin(), triplets.end());
  triplets = {};
  if (absl::Status s = cancel.Check(); !s.ok()) return s;

  if (absl::Status s = impl->solver.Analyze(normal); !s.ok()) return s;
  if (absl::Status s = cancel.Check(); !s.ok()) return s;
  const absl::Status factored = impl->solver.Factorize(normal);
  if (absl::IsFailedPrecondition(factored)) {
    return absl::InvalidArgumentError(absl::StrCat(
        what,
        ": the deformation-transfer system could not be factored (numerically singular; "
        "look for near-degenerate triangles or extreme scale differences)"));
  }
  if (!factored.ok()) return factored;
  return std::shared_ptr<const DeformationTransfer>(new DeformationTransfer(std::move(impl)));
}

absl::StatusOr<mesh::Positions> DeformationTransfer::Impl::Solve(
    const DeformationGradients& gradients, const std::vector<Eigen::Vector3d>& offsets,
    const util::CancelToken& cancel) const {
  const std::string what = absl::StrCat("deformation transfer onto '", name, "'");
  if (static_cast<int>(gradients.size()) != num_faces) {
    return absl::InvalidArgumentError(
        absl::StrCat(what, ": ", gradients.size(), " gradients given for ", num_faces, " faces"));
  }
  if (!offsets.empty() && static_cast<int>(offsets.size()) != components.count) {
    return absl::InvalidArgumentError(absl::StrCat(what, ": ", offsets.size(),
                                                   " component offsets given for ",
                                                   components.count, " components"));
  }
  for (const Eigen::Vector3d& offset : offsets) {
    if (!offset.allFinite()) {
      return absl::InvalidArgumentError(absl::StrCat(what, ": a component offset is not finite"));
    }
  }

  // Right-hand side A^T W B, one column per coordinate.
  Rows3 rhs = Rows3::Zero(num_unknowns, 3);
  const int block = eliminated ? 3 : 4;
  for (int f = 0; f < num_faces; ++f) {
    if (!gradients[f].allFinite()) {
      return absl::InvalidArgumentError(
          absl::StrCat(what, ": the gradient of face ", f, " is not finite"));
    }
    const FaceOperator contribution = face_operators[f] * gradients[f].transpose();
    for (int k = 0; k < block; ++k) {
      const int u = k < 3 ? unknown_of_vertex[faces(f, k)] : num_vertex_unknowns + f;
      if (u >= 0) rhs.row(u) += contribution.row(k);
    }
  }
  if (absl::Status s = cancel.Check(); !s.ok()) return s;
  const Rows3 solution = solver.Solve(rhs);
  if (absl::Status s = cancel.Check(); !s.ok()) return s;

  // Pinned vertices sit at the origin; then each component is moved to its requested centroid.
  mesh::Positions result = mesh::Positions::Zero(num_vertices, 3);
  std::vector<Eigen::Vector3d> centroids(components.count, Eigen::Vector3d::Zero());
  for (int v = 0; v < num_vertices; ++v) {
    const int u = unknown_of_vertex[v];
    if (u >= 0) result.row(v) = solution.row(u);
    centroids[components.vertex_component[v]] += result.row(v).transpose();
  }
  for (int c = 0; c < components.count; ++c) {
    centroids[c] = reference_centroids[c] - centroids[c] / component_sizes[c];
    if (!offsets.empty()) centroids[c] += offsets[c];
  }
  for (int v = 0; v < num_vertices; ++v) {
    result.row(v) += centroids[components.vertex_component[v]].transpose();
  }
  if (!result.allFinite()) {
    return absl::InternalError(absl::StrCat(what, ": the solve produced non-finite positions"));
  }
  return result;
}

absl::StatusOr<mesh::Positions> DeformationTransfer::Apply(
    const DeformationGradients& target_gradients,
    const std::vector<Eigen::Vector3d>& component_offsets, const util::CancelToken& cancel) const {
  if (absl::Status s = cancel.Check(); !s.ok()) return s;
  return impl_->Solve(target_gradients, component_offsets, cancel);
}

absl::StatusOr<mesh::Positions> DeformationTransfer::ApplySameTopology(
    const mesh::Positions& source_reference, const mesh::Positions& source_deformed,
    const util::CancelToken& cancel) const {
  const Impl& impl = *impl_;
  if (source_reference.rows() != impl.num_vertices || source_deformed.rows() != impl.num_vertices) {
    return absl::InvalidArgumentError(
        absl::StrCat("deformation transfer onto '", impl.name, "': same-topology source has ",
                     source_reference.rows(), " reference and ", source_deformed.rows(),
                     " deformed vertices, target has ", impl.num_vertices));
  }
  if (absl::Status s = cancel.Check(); !s.ok()) return s;
  absl::StatusOr<DeformationGradients> gradients =
      ComputeDeformationGradients(source_reference, source_deformed, impl.faces);
  if (!gradients.ok()) return gradients.status();
  // The source's mean motion per component (components are the target's, i.e. the source's).
  std::vector<Eigen::Vector3d> offsets(impl.components.count, Eigen::Vector3d::Zero());
  for (int v = 0; v < impl.num_vertices; ++v) {
    offsets[impl.components.vertex_component[v]] +=
        (source_deformed.row(v) - source_reference.row(v)).transpose();
  }
  for (int c = 0; c < impl.components.count; ++c) offsets[c] /= impl.component_sizes[c];
  return impl.Solve(*gradients, offsets, cancel);
}

int DeformationTransfer::num_vertices() const { return impl_->num_vertices; }
int DeformationTransfer::num_faces() const { return impl_->num_faces; }
int DeformationTransfer::num_components() const { return impl_->components.count; }
const std::vector<int>& DeformationTransfer::vertex_component() const {
  return impl_->components.vertex_component;
}
int DeformationTransfer::num_unknowns() const { return impl_->num_unknowns; }

int64_t DeformationTransfer::factor_nonzeros() const {
  return static_cast<int64_t>(impl_->solver.factor_nonzeros());
}

size_t DeformationTransfer::memory_bytes() const {
  const Impl& impl = *impl_;
  const size_t n = static_cast<size_t>(impl.num_unknowns);
  // The factor (supernodal blocks and their row lists, the permutation), and the right-hand side
  // and solution of one solve.
  size_t bytes = static_cast<size_t>(impl.solver.memory_bytes()) + n * 6 * sizeof(double);
  bytes += impl.face_operators.size() * sizeof(FaceOperator);
  bytes += static_cast<size_t>(impl.faces.size()) * sizeof(int32_t);
  bytes += impl.unknown_of_vertex.size() * sizeof(int);
  bytes += impl.components.vertex_component.size() * sizeof(int);
  bytes += impl.reference_centroids.size() * sizeof(Eigen::Vector3d);
  bytes += impl.component_sizes.size() * sizeof(int);
  bytes += sizeof(Impl) + impl.name.size();
  return bytes;
}

}  // namespace tryon::transfer
