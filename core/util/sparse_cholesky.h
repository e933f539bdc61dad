#pragma once
// A sparse symmetric positive definite factorisation, P A P^T = L D L^T, by Eigen's simplicial
// LDLT under the better of two fill-reducing orderings: AMD, and for systems whose AMD factor is
// predicted to cost over 1e9 multiply-adds also METIS nested dissection (Debian's libmetis,
// Eigen's MetisSupport), whichever predicts fewer. On small meshes the two fill alike and METIS'
// analysis costs more; on large ones nested dissection fills far less (the 634k-triangle tee's
// transfer system: factorisation 7.5 s with AMD, 3.3 s with METIS; bench_garment_transfer).
//
// Why not SuiteSparse CHOLMOD's supernodal factor: with OpenBLAS it factored Sumner's V + F
// correspondence systems 3x faster again, but Debian's CHOLMOD needs LAPACK, which brings
// libgfortran and libquadmath; libquadmath registers printf hooks when it is loaded, which sends
// every printf of the process down glibc's positional path, and that overflowed the 100 KB
// thread stacks of civetweb (prometheus-cpp's metrics server): tryon-server crashed at start-up.
//
// Usage: Analyze(pattern) once, Factorize(values) for every matrix of that pattern, Solve(b) any
// number of times. Solve is const and thread-safe, so a cached factor may serve concurrent jobs.
// The matrix is passed as its lower triangle, column-major (entries above the diagonal are
// ignored).

#include <cstdint>
#include <memory>

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "absl/status/status.h"

namespace tryon::util {

class SparseCholesky {
 public:
  using Matrix = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;
  // Right-hand sides with one row per unknown (x, y, z side by side), the meshes' layout.
  using Rows3 = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;

  SparseCholesky();
  ~SparseCholesky();
  SparseCholesky(const SparseCholesky&) = delete;
  SparseCholesky& operator=(const SparseCholesky&) = delete;

  // The ordering and the symbolic factor of `lower`'s pattern.
  absl::Status Analyze(const Matrix& lower);
  // The numeric factor of a matrix with the analysed pattern (analysed here if it was not).
  // FAILED_PRECONDITION when the matrix is not positive definite (numerically singular).
  absl::Status Factorize(const Matrix& lower);
  bool analysed() const { return analysed_; }
  bool factored() const { return factored_; }

  // A x = b. Requires a successful Factorize. The three columns share one pass over the factor
  // per substitution (Eigen's own solve streams it twice per column).
  Rows3 Solve(const Rows3& b) const;

  // From the analysis: the factor's nonzeros and the multiply-adds of one factorisation.
  double factor_nonzeros() const { return factor_nonzeros_; }
  double factor_flops() const { return factor_flops_; }
  int64_t memory_bytes() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  bool analysed_ = false, factored_ = false;
  double factor_nonzeros_ = 0, factor_flops_ = 0;
};

}  // namespace tryon::util
