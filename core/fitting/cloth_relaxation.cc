#include "core/fitting/cloth_relaxation.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <string>
#include <utility>

#include <Eigen/OrderingMethods>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>

#include "absl/strings/str_cat.h"
#include "core/fitting/penetration.h"
#include "core/geometry/mesh_normals.h"
#include "core/util/parallel_for.h"

namespace tryon::fitting {
namespace {

using SparseMatrix = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;
using Rows3 = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
using Cols3 = Eigen::Matrix<double, Eigen::Dynamic, 3>;  // column-major for the sparse solve

// Items per ParallelFor task: large enough that thread hand-off stays negligible.
constexpr int kChunk = 1024;

template <typename Fn>
void ForChunks(int n, int threads, Fn&& fn) {
  const int chunks = (n + kChunk - 1) / kChunk;
  util::ParallelFor(chunks, threads, [&](int c) {
    const int end = std::min(n, (c + 1) * kChunk);
    for (int i = c * kChunk; i < end; ++i) fn(i);
  });
}

// One face-edge occurrence: the edge (lo, hi) and the face corner opposite it.
struct HalfEdge {
  int lo, hi, opposite;
  bool operator<(const HalfEdge& o) const { return lo != o.lo ? lo < o.lo : hi < o.hi; }
};

// Distance between c and d with triangles (a, b, c) and (b, a, d) unfolded into one plane.
double FlatCrossLength(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                       const Eigen::Vector3d& d) {
  const Eigen::Vector3d edge = b - a;
  const double length = edge.norm();
  if (!(length > 0)) return (c - d).norm();
  const Eigen::Vector3d u = edge / length;
  const double tc = u.dot(c - a), td = u.dot(d - a);
  const double hc = (c - a - tc * u).norm(), hd = (d - a - td * u).norm();
  return std::hypot(tc - td, hc + hd);
}

// What a vertex remembers of its last body query (see the header).
struct ContactCache {
  Eigen::Vector3d query = Eigen::Vector3d::Constant(1e300);  // forces a first query
  Eigen::Vector3d surface = Eigen::Vector3d::Zero();
  Eigen::Vector3d outward = Eigen::Vector3d::Zero();
  double signed_distance = 0;
  bool crease = false;  // the crease rule chose the skin: its plane says nothing about the push
};

// The rotation of the polar decomposition of `a`, by Mueller, Bender, Chentanez and Macklin 2016
// ("A robust method to extract the rotational part of deformations"): iterative, warm-started from
// `r` (the vertex's rotation of the previous iteration), always a proper rotation (no reflection).
void ExtractRotation(const Eigen::Matrix3d& a, int iterations, Eigen::Quaterniond& r) {
  for (int k = 0; k < iterations; ++k) {
    const Eigen::Matrix3d m = r.toRotationMatrix();
    const Eigen::Vector3d omega =
        (m.col(0).cross(a.col(0)) + m.col(1).cross(a.col(1)) + m.col(2).cross(a.col(2))) /
        (std::abs(m.col(0).dot(a.col(0)) + m.col(1).dot(a.col(1)) + m.col(2).dot(a.col(2))) + 1e-9);
    if (omega.squaredNorm() < 1e-18) break;
    // Rotation by |omega| about omega to first order (no trigonometry): the iteration's fixed
    // point (omega = 0) is unchanged.
    r = Eigen::Quaterniond(1.0, 0.5 * omega.x(), 0.5 * omega.y(), 0.5 * omega.z()) * r;
    r.normalize();
  }
}

}  // namespace

using Solver = Eigen::SimplicialLLT<SparseMatrix, Eigen::Lower, Eigen::AMDOrdering<int>>;

struct ClothRelaxation::Factor {
  Solver llt;                       // the matrix without contact weights, factored once
  SparseMatrix matrix;              // its values, to add contact weights to
  std::vector<int> diagonal_index;  // position of (v, v) in matrix.valuePtr()
};

ClothRelaxation::~ClothRelaxation() = default;

size_t ClothRelaxation::MemoryBytes() const {
  const size_t ints = spring_a_.size() + spring_b_.size() + incident_offsets_.size() +
                      incident_spring_.size() + ring_offsets_.size() + ring_.size();
  const size_t doubles = rest_length_.size() + weight_.size() + incident_sign_.size() +
                         static_cast<size_t>(rest_positions_.size());
  size_t bytes =
      ints * sizeof(int) + doubles * sizeof(double) + faces_.size() * sizeof(int) + pinned_.size();
  if (factor_ != nullptr) {
    // The matrix and the factor's L: a value and a row index per nonzero.
    const size_t nonzeros =
        static_cast<size_t>(factor_->matrix.nonZeros()) +
        static_cast<size_t>(factor_->llt.matrixL().nestedExpression().nonZeros());
    bytes +=
        nonzeros * (sizeof(double) + sizeof(int)) + factor_->diagonal_index.size() * sizeof(int);
  }
  return bytes;
}

absl::StatusOr<std::unique_ptr<ClothRelaxation>> ClothRelaxation::Prepare(
    const mesh::TriMesh& rest, const ClothRelaxationOptions& options,
    const std::vector<uint8_t>& pinned) {
  const int n = rest.num_vertices();
  if (n == 0 || rest.num_faces() == 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("mesh '", rest.name, "': the rest garment has no vertices or faces"));
  }
  if (!rest.positions.allFinite()) {
    return absl::InvalidArgumentError(
        absl::StrCat("mesh '", rest.name, "': non-finite rest positions"));
  }
  if (rest.faces.minCoeff() < 0 || rest.faces.maxCoeff() >= n) {
    return absl::InvalidArgumentError(
        absl::StrCat("mesh '", rest.name, "': a face index is outside [0, ", n, ")"));
  }
  if (!(options.stretch_stiffness > 0) || !(options.bending_stiffness >= 0) ||
      !(options.shape_stiffness >= 0) || !(options.inertia > 0) ||
      !std::isfinite(options.stretch_stiffness + options.inertia + options.bending_stiffness +
                     options.shape_stiffness)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "mesh '", rest.name,
        "': stretch stiffness and inertia must be > 0, bending and shape stiffness >= 0"));
  }

  if (!pinned.empty() && static_cast<int>(pinned.size()) != n) {
    return absl::InvalidArgumentError(
        absl::StrCat("mesh '", rest.name, "': ", pinned.size(), " pin flags for ", n, " vertices"));
  }

  std::unique_ptr<ClothRelaxation> self(new ClothRelaxation());
  self->name_ = rest.name;
  self->num_vertices_ = n;
  self->inertia_weight_ = options.inertia * options.stretch_stiffness;
  self->pin_weight_ = 1e6 * options.stretch_stiffness;
  if (std::any_of(pinned.begin(), pinned.end(), [](uint8_t p) { return p != 0; })) {
    self->pinned_ = pinned;
  }

  std::vector<HalfEdge> half_edges;
  half_edges.reserve(3 * rest.num_faces());
  for (int f = 0; f < rest.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = rest.faces(f, k), b = rest.faces(f, (k + 1) % 3),
                c = rest.faces(f, (k + 2) % 3);
      if (a == b) continue;
      half_edges.push_back({std::min(a, b), std::max(a, b), c});
    }
  }
  std::sort(half_edges.begin(), half_edges.end());
  const auto p = [&](int v) -> Eigen::Vector3d { return rest.positions.row(v).transpose(); };
  auto add_spring = [&](int a, int b, double length, double weight) {
    self->spring_a_.push_back(a);
    self->spring_b_.push_back(b);
    self->rest_length_.push_back(length);
    self->weight_.push_back(weight);
  };
  std::vector<std::array<int, 4>> cross;  // lo, hi, c, d for interior manifold edges
  for (size_t i = 0; i < half_edges.size();) {
    size_t j = i + 1;
    while (j < half_edges.size() && half_edges[j].lo == half_edges[i].lo &&
           half_edges[j].hi == half_edges[i].hi) {
      ++j;
    }
    const HalfEdge& e = half_edges[i];
    add_spring(e.lo, e.hi, (p(e.lo) - p(e.hi)).norm(), options.stretch_stiffness);
    if (j - i == 2 && half_edges[i].opposite != half_edges[i + 1].opposite) {
      cross.push_back({e.lo, e.hi, half_edges[i].opposite, half_edges[i + 1].opposite});
    }
    i = j;
  }
  self->num_stretch_ = static_cast<int>(self->spring_a_.size());
  if (options.bending_stiffness > 0) {
    for (const auto& [a, b, c, d] : cross) {
      const double length = options.bending_rest == BendingRest::kFlat
                                ? FlatCrossLength(p(a), p(b), p(c), p(d))
                                : (p(c) - p(d)).norm();
      add_spring(c, d, length, options.bending_stiffness);
    }
  }

  // Incidence lists for the parallel right-hand side.
  const int springs = self->num_springs();
  self->incident_offsets_.assign(n + 1, 0);
  for (int s = 0; s < springs; ++s) {
    ++self->incident_offsets_[self->spring_a_[s] + 1];
    ++self->incident_offsets_[self->spring_b_[s] + 1];
  }
  for (int v = 0; v < n; ++v) self->incident_offsets_[v + 1] += self->incident_offsets_[v];
  self->incident_spring_.resize(2 * springs);
  self->incident_sign_.resize(2 * springs);
  std::vector<int> fill(self->incident_offsets_.begin(), self->incident_offsets_.end() - 1);
  for (int s = 0; s < springs; ++s) {
    const int ia = fill[self->spring_a_[s]]++, ib = fill[self->spring_b_[s]]++;
    self->incident_spring_[ia] = s;
    self->incident_sign_[ia] = 1.0;
    self->incident_spring_[ib] = s;
    self->incident_sign_[ib] = -1.0;
  }

  // Shape term: one-ring adjacency (from the stretch springs, which are the unique edges).
  self->shape_weight_ = options.shape_stiffness;
  self->rest_positions_ = rest.positions;
  self->faces_ = rest.faces;
  if (self->shape_weight_ > 0) {
    self->ring_offsets_.assign(n + 1, 0);
    for (int s = 0; s < self->num_stretch_; ++s) {
      ++self->ring_offsets_[self->spring_a_[s] + 1];
      ++self->ring_offsets_[self->spring_b_[s] + 1];
    }
    for (int v = 0; v < n; ++v) self->ring_offsets_[v + 1] += self->ring_offsets_[v];
    self->ring_.resize(2 * self->num_stretch_);
    std::vector<int> at(self->ring_offsets_.begin(), self->ring_offsets_.end() - 1);
    for (int s = 0; s < self->num_stretch_; ++s) {
      self->ring_[at[self->spring_a_[s]]++] = self->spring_b_[s];
      self->ring_[at[self->spring_b_[s]]++] = self->spring_a_[s];
    }
  }

  // Global matrix m I + sum_s w_s (e_a - e_b)(e_a - e_b)^T (+ the shape term's 2 w per edge, one
  // for each end's ring): SPD for m > 0. Weak cross springs stay out of it and act through the
  // right-hand side with the previous iterate, a matrix splitting with the same fixed point: they
  // join vertices two edges apart, and in the matrix they made the factor 2.5x larger (782k
  // nonzeros against 309k on the 11.4k-vertex tee), each factorisation 5x and each solve 3x
  // slower. The splitting contracts when the lagged part is below the matrix's: a cross spring's
  // |x_c - x_d|^2 is at most 2 |x_c - x_a|^2 + 2 |x_a - x_d|^2 and each edge takes part in at
  // most 4 cross springs, so cross weight w_b is bounded by 8 w_b on the edges; lagged when that
  // is at most half the edge and shape weight (defaults: 0.4 against 7).
  const bool lag_cross = 8 * options.bending_stiffness <=
                         0.5 * (options.stretch_stiffness + 2 * options.shape_stiffness);
  self->springs_in_matrix_ = lag_cross ? self->num_stretch_ : springs;
  std::vector<Eigen::Triplet<double, int>> triplets;
  triplets.reserve(n + 4 * self->springs_in_matrix_);
  for (int v = 0; v < n; ++v) {
    const double pin = self->is_pinned(v) ? self->pin_weight_ : 0.0;
    triplets.emplace_back(v, v, self->inertia_weight_ + pin);
  }
  for (int s = 0; s < self->springs_in_matrix_; ++s) {
    const int a = self->spring_a_[s], b = self->spring_b_[s];
    const double w = self->weight_[s] + (s < self->num_stretch_ ? 2 * self->shape_weight_ : 0.0);
    triplets.emplace_back(a, a, w);
    triplets.emplace_back(b, b, w);
    triplets.emplace_back(a, b, -w);
    triplets.emplace_back(b, a, -w);
  }
  SparseMatrix matrix(n, n);
  matrix.setFromTriplets(triplets.begin(), triplets.end());
  self->factor_ = std::make_unique<Factor>();
  self->factor_->llt.compute(matrix);
  self->factor_->diagonal_index.assign(n, -1);
  for (int v = 0; v < n; ++v) {
    for (SparseMatrix::InnerIterator it(matrix, v); it; ++it) {
      if (it.row() == v)
        self->factor_->diagonal_index[v] = static_cast<int>(&it.value() - matrix.valuePtr());
    }
  }
  self->factor_->matrix = std::move(matrix);
  if (self->factor_->llt.info() != Eigen::Success) {
    return absl::InternalError(
        absl::StrCat("mesh '", rest.name, "': the relaxation matrix could not be factored"));
  }
  return self;
}

absl::StatusOr<ClothRelaxationResult> ClothRelaxation::Relax(
    const mesh::Positions& initial, const geometry::TriangleIndex* body,
    const ClothRelaxationOptions& options, const util::CancelToken& cancel) const {
  const int n = num_vertices_;
  if (initial.rows() != n) {
    return absl::InvalidArgumentError(absl::StrCat("mesh '", name_, "': ", initial.rows(),
                                                   " initial positions for ", n, " vertices"));
  }
  if (!initial.allFinite()) {
    return absl::InvalidArgumentError(
        absl::StrCat("mesh '", name_, "': non-finite initial positions"));
  }
  if (!(options.clearance >= 0) || !std::isfinite(options.clearance) ||
      !(options.requery_distance > 0) || !(options.damping >= 0 && options.damping <= 1) ||
      !(options.refactor_share >= 0 && options.refactor_share <= 1) ||
      !options.gravity.allFinite()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "mesh '", name_,
        "': relaxation needs clearance >= 0, requery_distance > 0, damping and refactor_share "
        "in [0, 1] and a finite gravity"));
  }
  const bool collide = body != nullptr && body->num_faces() > 0;
  const int springs = num_springs();
  const int threads = std::max(1, options.threads);

  ClothRelaxationResult result;
  result.stretch_springs = num_stretch_;
  result.bending_springs = springs - num_stretch_;
  Rows3 x = initial, previous = initial;
  Rows3 projected(springs, 3);
  Cols3 rhs(n, 3), solution(n, 3);
  std::vector<ContactCache> cache(collide ? n : 0);
  const bool shape = shape_weight_ > 0;
  std::vector<Eigen::Quaterniond> rotation(shape ? n : 0, Eigen::Quaterniond::Identity());
  std::vector<Eigen::Matrix3d> rotation_matrix(shape ? n : 0);
  // Each vertex's best rotation of its rest one-ring onto the current one (the ARAP local step).
  auto fit_rotations = [&](int polar_iterations) {
    ForChunks(n, threads, [&](int v) {
      Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
      for (int k = ring_offsets_[v]; k < ring_offsets_[v + 1]; ++k) {
        const int j = ring_[k];
        covariance +=
            (x.row(j) - x.row(v)).transpose() * (rest_positions_.row(j) - rest_positions_.row(v));
      }
      ExtractRotation(covariance, polar_iterations, rotation[v]);
      rotation_matrix[v] = rotation[v].toRotationMatrix();
    });
  };
  if (shape) fit_rotations(30);  // converge once from the identity; later calls warm-start
  std::atomic<int64_t> queries{0};

  // Query the body for vertex v at x.row(v) and refresh its cache.
  // Outward garment normals for the crease rule (penetration.h), refreshed every iteration; the
  // winding's orientation is voted once.
  // Without the crease rule (options.crease_rule false) no normals are needed: plain closest
  // points.
  const bool crease_rule = collide && options.crease_rule;
  mesh::Positions normals;
  double orientation = 1.0;
  if (crease_rule) {
    normals = geometry::VertexNormals(x, faces_);
    orientation = GarmentOrientation(*body, x, normals);
  }
  auto garment_normal = [&](int v) -> Eigen::Vector3d {
    return crease_rule ? Eigen::Vector3d(orientation * normals.row(v).transpose())
                       : Eigen::Vector3d::Zero();
  };
  auto query = [&](int v) {
    ContactCache& c = cache[v];
    geometry::TriangleIndex::Hit hit;
    c.query = x.row(v).transpose();
    const Eigen::Vector3d normal = garment_normal(v);
    c.signed_distance = SkinUnder(*body, c.query, &normal, &hit, &c.outward, &c.crease);
    c.surface = hit.point;
    if (hit.face < 0) c.signed_distance = 1e300;  // nothing to collide with
    queries.fetch_add(1, std::memory_order_relaxed);
  };

  // Contact weights (see the header): a vertex near the skin is held by contact_stiffness towards
  // its position projected on its contact plane. They change the matrix's diagonal, so they are
  // refreshed every refactor_interval iterations with a numeric refactorisation of a private copy.
  std::vector<double> contact_weight(n, 0.0);
  std::unique_ptr<Solver> contact_solver;
  SparseMatrix contact_matrix;
  const double contact_stiffness = options.contact_stiffness * options.stretch_stiffness;
  auto update_contacts = [&]() -> bool {
    // Refactor only when the contact set changed by more than refactor_share of the vertices
    // since the last factorisation (see the option).
    std::vector<double> wanted(n);
    int changed = 0;
    for (int v = 0; v < n; ++v) {
      const bool near =
          !is_pinned(v) && cache[v].signed_distance < options.clearance + options.requery_distance;
      wanted[v] = near ? contact_stiffness : 0.0;
      changed += wanted[v] != contact_weight[v];
    }
    if (changed == 0 || (contact_solver && changed <= options.refactor_share * n)) return true;
    contact_weight = std::move(wanted);
    if (!contact_solver) {
      contact_matrix = factor_->matrix;
      contact_solver = std::make_unique<Solver>();
      contact_solver->analyzePattern(contact_matrix);
    }
    double* values = contact_matrix.valuePtr();
    const double* base = factor_->matrix.valuePtr();
    for (int v = 0; v < n; ++v) {
      const int i = factor_->diagonal_index[v];
      values[i] = base[i] + contact_weight[v];
    }
    contact_solver->factorize(contact_matrix);
    ++result.refactorizations;
    return contact_solver->info() == Eigen::Success;
  };

  for (int iteration = 0; iteration < options.iterations; ++iteration) {
    if (absl::Status s = cancel.Check(); !s.ok()) return s;
    if (collide && contact_stiffness > 0 && iteration > 0 &&
        (iteration - 1) % std::max(1, options.refactor_interval) == 0) {
      if (!update_contacts()) {
        return absl::InternalError(absl::StrCat(
            "mesh '", name_, "': the relaxation matrix with contacts could not be factored"));
      }
    }
    // Local step: each spring's target vector, its current direction at rest length. For a
    // spring left out of the matrix (see Prepare) the right-hand side takes the target minus the
    // current vector: the pull the matrix does not hold.
    ForChunks(springs, threads, [&](int s) {
      const Eigen::RowVector3d delta = x.row(spring_a_[s]) - x.row(spring_b_[s]);
      const double length = delta.norm();
      projected.row(s) = length > 1e-12 ? Eigen::RowVector3d(delta * (rest_length_[s] / length))
                                        : Eigen::RowVector3d::Zero();
      if (s >= springs_in_matrix_) projected.row(s) -= delta;
    });
    // Rotations change slowly between iterations: refit every other one, warm-started.
    if (shape && iteration > 0 && iteration % 2 == 0) fit_rotations(2);
    // Global step right-hand side: m y + sum_s w_s (+-) p_s, assembled per vertex.
    ForChunks(n, threads, [&](int v) {
      Eigen::RowVector3d y = x.row(v) + (1.0 - options.damping) * (x.row(v) - previous.row(v)) +
                             options.gravity.transpose();
      Eigen::RowVector3d sum = inertia_weight_ * y;
      if (is_pinned(v)) sum += pin_weight_ * initial.row(v);
      if (contact_weight[v] > 0) {
        // Hold it on the feasible side of its contact plane (x is there after the last pass).
        const ContactCache& c = cache[v];
        const Eigen::Vector3d q = x.row(v).transpose();
        const double height = (q - c.surface).dot(c.outward);
        const Eigen::Vector3d target = q + std::max(0.0, options.clearance - height) * c.outward;
        sum += contact_weight[v] * target.transpose();
      }
      for (int k = incident_offsets_[v]; k < incident_offsets_[v + 1]; ++k) {
        const int s = incident_spring_[k];
        sum += (incident_sign_[k] * weight_[s]) * projected.row(s);
      }
      if (shape) {
        // ARAP right-hand side: w sum_j (R_v + R_j) (X_v - X_j).
        Eigen::Vector3d arap = Eigen::Vector3d::Zero();
        for (int k = ring_offsets_[v]; k < ring_offsets_[v + 1]; ++k) {
          const int j = ring_[k];
          arap += (rotation_matrix[v] + rotation_matrix[j]) *
                  (rest_positions_.row(v) - rest_positions_.row(j)).transpose();
        }
        sum += shape_weight_ * arap.transpose();
      }
      rhs.row(v) = sum;
    });
    previous = x;
    // The triangular solves are most of an iteration and run column by column: with two
    // threads, x on one and y, z on the other (the factor is only read).
    const Solver& solver = contact_solver ? *contact_solver : factor_->llt;
    if (threads >= 2) {
      util::ParallelFor(2, 2, [&](int part) {
        if (part == 0) {
          solution.col(0) = solver.solve(rhs.col(0));
        } else {
          solution.rightCols(2) = solver.solve(rhs.rightCols(2));
        }
      });
    } else {
      solution = solver.solve(rhs);
    }
    x = solution;
    // Collisions against remembered contact planes, re-querying vertices that moved far.
    if (collide) {
      if (crease_rule) normals = geometry::VertexNormals(x, faces_);
      ForChunks(n, threads, [&](int v) {
        if (is_pinned(v)) return;
        ContactCache& c = cache[v];
        Eigen::Vector3d q = x.row(v).transpose();
        const double moved = (q - c.query).norm();
        if (moved > options.requery_distance) {
          query(v);
        } else if (c.signed_distance - moved >= options.clearance) {
          return;  // cannot have reached the clearance band since the last query
        }
        // Across a crease: look again next iteration (the chosen skin may change).
        if (c.crease) c.query = Eigen::Vector3d::Constant(1e300);
        // To the clearance over the contact plane; across a crease onto the chosen skin from
        // either side (penetration.h's rule). Not to the contact point plus the clearance:
        // neighbours sharing a contact vertex or edge would land on one point, and their
        // triangles would collapse.
        const double height = (q - c.surface).dot(c.outward);
        if (c.crease ? c.signed_distance < options.clearance : height < options.clearance) {
          q += (options.clearance - height) * c.outward;
          x.row(v) = q.transpose();
        }
      });
    }
    ++result.iterations;
  }

  // Final exact pass: no vertex is left inside because of the plane approximation.
  if (collide && options.final_projection) {
    std::vector<uint8_t> pushed(n, 0);
    if (crease_rule) normals = geometry::VertexNormals(x, faces_);
    std::atomic<int64_t> final_queries{0};
    ForChunks(n, threads, [&](int v) {
      if (is_pinned(v)) return;
      const ContactCache& c = cache[v];
      const double moved = (x.row(v).transpose() - c.query).norm();
      // Provably clear since its last query (as in the loop): no need to look again.
      if (!c.crease && c.signed_distance - moved >= options.clearance) return;
      final_queries.fetch_add(1, std::memory_order_relaxed);
      Eigen::Vector3d target;
      const Eigen::Vector3d normal = garment_normal(v);
      if (ProjectOutside(*body, x.row(v).transpose(), options.clearance, &target, nullptr,
                         &normal)) {
        x.row(v) = target.transpose();
        pushed[v] = 1;
      }
    });
    queries += final_queries.load();
    for (uint8_t p : pushed) result.contacts += p;
  }
  result.body_queries = queries.load();
  result.positions = std::move(x);
  return result;
}

absl::StatusOr<ClothRelaxationResult> RelaxCloth(const mesh::TriMesh& rest,
                                                 const mesh::Positions& initial,
                                                 const geometry::TriangleIndex* body,
                                                 const ClothRelaxationOptions& options,
                                                 const util::CancelToken& cancel) {
  auto prepared = ClothRelaxation::Prepare(rest, options);
  if (!prepared.ok()) return prepared.status();
  return (*prepared)->Relax(initial, body, options, cancel);
}

}  // namespace tryon::fitting
