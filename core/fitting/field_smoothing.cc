#include "core/fitting/field_smoothing.h"

#include <string>

#include <Eigen/OrderingMethods>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include "absl/strings/str_cat.h"
#include "core/geometry/connected_components.h"
#include "core/geometry/vertex_adjacency.h"

namespace tryon::fitting {
namespace {

using SparseMatrix = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;
using Solver = Eigen::SimplicialLDLT<SparseMatrix, Eigen::Lower, Eigen::AMDOrdering<int>>;

absl::Status CheckInputs(const mesh::TriMesh& rest, const mesh::Positions& transferred,
                         const std::vector<uint8_t>* valid) {
  const int n = rest.num_vertices();
  if (transferred.rows() != n) {
    return absl::InvalidArgumentError(
        absl::StrCat("mesh '", rest.name, "': the transferred positions have ", transferred.rows(),
                     " rows for ", n, " garment vertices"));
  }
  if (valid != nullptr && static_cast<int>(valid->size()) != n) {
    return absl::InvalidArgumentError(absl::StrCat("mesh '", rest.name, "': ", valid->size(),
                                                   " validity flags for ", n, " vertices"));
  }
  if (!rest.positions.allFinite() || !transferred.allFinite()) {
    return absl::InvalidArgumentError(
        absl::StrCat("mesh '", rest.name, "': non-finite rest or transferred positions"));
  }
  if (rest.num_faces() > 0 && (rest.faces.minCoeff() < 0 || rest.faces.maxCoeff() >= n)) {
    return absl::InvalidArgumentError(
        absl::StrCat("mesh '", rest.name, "': a face index is outside [0, ", n, ")"));
  }
  return absl::OkStatus();
}

// Uniform graph Laplacian L = D - A over the mesh's edges (symmetric, both triangles stored).
SparseMatrix UniformLaplacian(const geometry::VertexAdjacency& adjacency) {
  const int n = adjacency.num_vertices();
  std::vector<Eigen::Triplet<double, int>> triplets;
  triplets.reserve(adjacency.neighbors.size() + n);
  for (int v = 0; v < n; ++v) {
    triplets.emplace_back(v, v, adjacency.degree(v));
    for (int k = adjacency.offsets[v]; k < adjacency.offsets[v + 1]; ++k) {
      triplets.emplace_back(v, adjacency.neighbors[k], -1.0);
    }
  }
  SparseMatrix laplacian(n, n);
  laplacian.setFromTriplets(triplets.begin(), triplets.end());
  return laplacian;
}

}  // namespace

absl::StatusOr<SmoothedField> SmoothTranslationField(const mesh::TriMesh& rest,
                                                     const mesh::Positions& transferred,
                                                     const std::vector<uint8_t>& valid,
                                                     const FieldSmoothingOptions& options,
                                                     const util::CancelToken& cancel) {
  if (absl::Status s = CheckInputs(rest, transferred, &valid); !s.ok()) return s;
  const int n = rest.num_vertices();
  SmoothedField result;
  result.positions = transferred;

  // A vertex is free (re-solved) when it is invalid and its component has a valid vertex.
  const geometry::Components components = geometry::ConnectedComponents(n, rest.faces);
  std::vector<uint8_t> component_constrained(components.count, 0);
  for (int v = 0; v < n; ++v) {
    if (valid[v]) component_constrained[components.vertex_component[v]] = 1;
  }
  std::vector<int> free_index(n, -1);
  int num_free = 0;
  for (int v = 0; v < n; ++v) {
    if (valid[v]) continue;
    if (component_constrained[components.vertex_component[v]]) {
      free_index[v] = num_free++;
    } else {
      ++result.kept_unconstrained;
    }
  }
  result.solved_vertices = num_free;
  if (num_free == 0) return result;

  const geometry::VertexAdjacency adjacency = geometry::BuildVertexAdjacency(n, rest.faces);
  SparseMatrix system = UniformLaplacian(adjacency);
  if (options.smoothness == FieldSmoothness::kBiharmonic) {
    system = SparseMatrix(system * system);
  }
  if (absl::Status s = cancel.Check(); !s.ok()) return s;

  // Split the quadratic form d^T Q d into free and fixed parts: Q_ff d_f = -Q_fc d_c.
  const mesh::Positions translation = transferred - rest.positions;
  Eigen::Matrix<double, Eigen::Dynamic, 3> rhs = Eigen::MatrixXd::Zero(num_free, 3);
  std::vector<Eigen::Triplet<double, int>> triplets;
  triplets.reserve(system.nonZeros());
  for (int column = 0; column < n; ++column) {
    const int fc = free_index[column];
    if (fc < 0) continue;
    for (SparseMatrix::InnerIterator it(system, column); it; ++it) {
      const int fr = free_index[it.row()];
      if (fr >= 0) {
        triplets.emplace_back(fr, fc, it.value());
      } else {
        rhs.row(fc) -= it.value() * translation.row(it.row());
      }
    }
  }
  SparseMatrix reduced(num_free, num_free);
  reduced.setFromTriplets(triplets.begin(), triplets.end());
  Solver solver(reduced);
  if (solver.info() != Eigen::Success) {
    return absl::InternalError(
        absl::StrCat("mesh '", rest.name, "': the smoothing system could not be factored"));
  }
  if (absl::Status s = cancel.Check(); !s.ok()) return s;
  const Eigen::Matrix<double, Eigen::Dynamic, 3> solved = solver.solve(rhs);
  for (int v = 0; v < n; ++v) {
    if (free_index[v] >= 0) {
      result.positions.row(v) = rest.positions.row(v) + solved.row(free_index[v]);
    }
  }
  return result;
}

absl::StatusOr<Eigen::VectorXd> TranslationRoughness(const mesh::TriMesh& rest,
                                                     const mesh::Positions& transferred) {
  if (absl::Status s = CheckInputs(rest, transferred, nullptr); !s.ok()) return s;
  const int n = rest.num_vertices();
  Eigen::VectorXd roughness = Eigen::VectorXd::Zero(n);
  const geometry::VertexAdjacency adjacency = geometry::BuildVertexAdjacency(n, rest.faces);
  const mesh::Positions translation = transferred - rest.positions;
  for (int v = 0; v < n; ++v) {
    for (int k = adjacency.offsets[v]; k < adjacency.offsets[v + 1]; ++k) {
      roughness[v] += (translation.row(v) - translation.row(adjacency.neighbors[k])).squaredNorm();
    }
  }
  return roughness;
}

}  // namespace tryon::fitting
