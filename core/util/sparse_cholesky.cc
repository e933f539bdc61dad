#include "core/util/sparse_cholesky.h"

#include <iostream>  // Eigen's MetisSupport uses std::cerr without including it

#include <Eigen/MetisSupport>
#include <Eigen/OrderingMethods>
#include <Eigen/SparseCholesky>

#include "absl/strings/str_cat.h"

namespace tryon::util {
namespace {

// Above this many multiply-adds predicted under AMD (about a second of factorisation here) the
// METIS ordering is computed too, and the one with fewer is kept: nested dissection's analysis
// costs ~5 us per unknown (0.2 s at 45k) against AMD's ~1 us, and on small meshes it fills about
// as much, but on large ones far less (the 634k-triangle tee's transfer system: factorisation
// 7.5 s with AMD, 3.3 s with METIS).
constexpr double kTryMetisFlops = 1e9;

// A factor with what its symbolic analysis knows: the nonzeros of each column of L.
template <typename Ordering>
class Factor : public Eigen::SimplicialLDLT<SparseCholesky::Matrix, Eigen::Lower, Ordering> {
 public:
  // Multiply-adds of a left-looking LDLT: the sum over the columns of their squared counts.
  double Flops() const {
    double flops = 0.0;
    for (Eigen::Index j = 0; j < this->m_nonZerosPerCol.size(); ++j) {
      const double column = 1.0 + this->m_nonZerosPerCol[j];  // with the diagonal
      flops += column * column;
    }
    return flops;
  }
  double Nonzeros() const {
    double count = 0.0;
    for (Eigen::Index j = 0; j < this->m_nonZerosPerCol.size(); ++j) {
      count += this->m_nonZerosPerCol[j];
    }
    return count;
  }
};

// P^T L D L^T P x = b for the three columns of b together: each triangular substitution reads
// the factor once and updates x, y and z at each nonzero.
template <typename F>
SparseCholesky::Rows3 SolveThreeColumns(const F& f, const SparseCholesky::Rows3& b) {
  const int n = static_cast<int>(b.rows());
  // L is strictly lower (unit diagonal implied), column-compressed.
  const SparseCholesky::Matrix& l = f.matrixL().nestedExpression();
  const int* outer = l.outerIndexPtr();
  const int* inner = l.innerIndexPtr();
  const double* value = l.valuePtr();
  const Eigen::VectorXd& d = f.vectorD();
  SparseCholesky::Rows3 y = f.permutationP() * b;
  double* yp = y.data();
  // L z = y, by columns: z_j is final once reached; push it into the rows below.
  for (int j = 0; j < n; ++j) {
    const double z0 = yp[3 * j], z1 = yp[3 * j + 1], z2 = yp[3 * j + 2];
    for (int p = outer[j]; p < outer[j + 1]; ++p) {
      double* row = yp + 3 * inner[p];
      row[0] -= value[p] * z0;
      row[1] -= value[p] * z1;
      row[2] -= value[p] * z2;
    }
  }
  // D w = z.
  for (int j = 0; j < n; ++j) {
    const double inverse = 1.0 / d[j];
    yp[3 * j] *= inverse;
    yp[3 * j + 1] *= inverse;
    yp[3 * j + 2] *= inverse;
  }
  // L^T x = w, by columns of L (rows of L^T): x_j = w_j - sum_{i > j} L_ij x_i.
  for (int j = n - 1; j >= 0; --j) {
    double s0 = yp[3 * j], s1 = yp[3 * j + 1], s2 = yp[3 * j + 2];
    for (int p = outer[j]; p < outer[j + 1]; ++p) {
      const double* row = yp + 3 * inner[p];
      s0 -= value[p] * row[0];
      s1 -= value[p] * row[1];
      s2 -= value[p] * row[2];
    }
    yp[3 * j] = s0;
    yp[3 * j + 1] = s1;
    yp[3 * j + 2] = s2;
  }
  return f.permutationPinv() * y;
}

}  // namespace

struct SparseCholesky::Impl {
  Factor<Eigen::AMDOrdering<int>> amd;
  Factor<Eigen::MetisOrdering<int>> metis;
  bool use_metis = false;
  int n = 0;
};

SparseCholesky::SparseCholesky() : impl_(std::make_unique<Impl>()) {}
SparseCholesky::~SparseCholesky() = default;

absl::Status SparseCholesky::Analyze(const Matrix& lower) {
  factored_ = false;
  Impl& impl = *impl_;
  impl.n = static_cast<int>(lower.rows());
  impl.use_metis = false;
  factor_nonzeros_ = factor_flops_ = 0;
  if (impl.n == 0) {  // nothing to order (METIS refuses an empty graph); the solution is empty
    analysed_ = true;
    return absl::OkStatus();
  }
  impl.amd.analyzePattern(lower);
  if (impl.amd.info() != Eigen::Success) {
    return absl::InternalError(absl::StrCat("sparse Cholesky: the analysis of a ", lower.rows(),
                                            "-unknown system failed"));
  }
  factor_nonzeros_ = impl.amd.Nonzeros();
  factor_flops_ = impl.amd.Flops();
  if (factor_flops_ > kTryMetisFlops) {
    impl.metis.analyzePattern(lower);
    if (impl.metis.info() == Eigen::Success && impl.metis.Flops() < factor_flops_) {
      impl.use_metis = true;
      factor_nonzeros_ = impl.metis.Nonzeros();
      factor_flops_ = impl.metis.Flops();
    }
  }
  analysed_ = true;
  return absl::OkStatus();
}

absl::Status SparseCholesky::Factorize(const Matrix& lower) {
  factored_ = false;
  if (!analysed_) {
    if (absl::Status s = Analyze(lower); !s.ok()) return s;
  }
  Impl& impl = *impl_;
  if (impl.n == 0) {
    factored_ = true;
    return absl::OkStatus();
  }
  bool ok;
  if (impl.use_metis) {
    impl.metis.factorize(lower);
    ok = impl.metis.info() == Eigen::Success;
  } else {
    impl.amd.factorize(lower);
    ok = impl.amd.info() == Eigen::Success;
  }
  if (!ok) {
    return absl::FailedPreconditionError(absl::StrCat("sparse Cholesky: the ", lower.rows(),
                                                      "-unknown matrix is not positive definite"));
  }
  factored_ = true;
  return absl::OkStatus();
}

SparseCholesky::Rows3 SparseCholesky::Solve(const Rows3& b) const {
  if (impl_->n == 0) return Rows3(0, 3);
  return impl_->use_metis ? SolveThreeColumns(impl_->metis, b) : SolveThreeColumns(impl_->amd, b);
}

int64_t SparseCholesky::memory_bytes() const {
  const int64_t n = impl_->n;
  // L: a double and an int32 row index per nonzero, plus its column pointers; D; the permutation
  // and its inverse.
  return static_cast<int64_t>(factor_nonzeros_) * 12 + (n + 1) * 4 + n * 8 + n * 2 * 4;
}

}  // namespace tryon::util
