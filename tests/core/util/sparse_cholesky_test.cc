// The CHOLMOD wrapper on systems whose solutions are known exactly.

#include "core/util/sparse_cholesky.h"

#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace tryon::util {
namespace {

// The lower triangle of tridiag(-1, 2 + shift, -1) of size n (positive definite for shift > -
// 2 (1 - cos(pi / (n + 1)))).
SparseCholesky::Matrix Tridiagonal(int n, double shift) {
  std::vector<Eigen::Triplet<double>> t;
  for (int i = 0; i < n; ++i) {
    t.emplace_back(i, i, 2.0 + shift);
    if (i + 1 < n) t.emplace_back(i + 1, i, -1.0);
  }
  SparseCholesky::Matrix m(n, n);
  m.setFromTriplets(t.begin(), t.end());
  return m;
}

// The lower triangle of the 5-point Laplacian of a side x side grid plus shift: a factor that
// fills in, as a mesh's does.
SparseCholesky::Matrix Grid(int side, double shift) {
  std::vector<Eigen::Triplet<double>> t;
  auto id = [side](int i, int j) { return i * side + j; };
  for (int i = 0; i < side; ++i) {
    for (int j = 0; j < side; ++j) {
      t.emplace_back(id(i, j), id(i, j), 4.0 + shift);
      if (i + 1 < side) t.emplace_back(id(i + 1, j), id(i, j), -1.0);
      if (j + 1 < side) t.emplace_back(id(i, j + 1), id(i, j), -1.0);
    }
  }
  SparseCholesky::Matrix m(side * side, side * side);
  m.setFromTriplets(t.begin(), t.end());
  return m;
}

SparseCholesky::Rows3 Multiply(const SparseCholesky::Matrix& lower,
                               const SparseCholesky::Rows3& x) {
  const SparseCholesky::Matrix full = lower.selfadjointView<Eigen::Lower>();
  return full * x;
}

TEST(SparseCholeskyTest, SolvesSeveralColumnsAndRefactorsTheSamePattern) {
  const int n = 500;
  const SparseCholesky::Rows3 x = SparseCholesky::Rows3::Random(n, 3);
  SparseCholesky chol;
  const SparseCholesky::Matrix a = Tridiagonal(n, 0.5);
  ASSERT_TRUE(chol.Analyze(a).ok());
  EXPECT_GE(chol.factor_nonzeros(), n - 1);  // a tridiagonal matrix does not fill
  EXPECT_GT(chol.factor_flops(), 0);
  ASSERT_TRUE(chol.Factorize(a).ok());
  EXPECT_LT((chol.Solve(Multiply(a, x)) - x).cwiseAbs().maxCoeff(), 1e-12);
  // New values, same pattern: only the numeric factorisation.
  const SparseCholesky::Matrix b = Tridiagonal(n, 3.0);
  ASSERT_TRUE(chol.Factorize(b).ok());
  EXPECT_LT((chol.Solve(Multiply(b, x)) - x).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_GT(chol.memory_bytes(), 0);
}

TEST(SparseCholeskyTest, AnIndefiniteMatrixIsFailedPrecondition) {
  SparseCholesky chol;
  const absl::Status s = chol.Factorize(Tridiagonal(10, -3.0));
  EXPECT_EQ(s.code(), absl::StatusCode::kFailedPrecondition) << s;
  EXPECT_FALSE(chol.factored());
}

TEST(SparseCholeskyTest, AnEmptySystemHasAnEmptySolution) {
  SparseCholesky chol;
  ASSERT_TRUE(chol.Factorize(SparseCholesky::Matrix(0, 0)).ok());
  EXPECT_EQ(chol.Solve(SparseCholesky::Rows3(0, 3)).rows(), 0);
}

// One factor, solves from several threads at once (a cached correspondence serving two jobs):
// every thread gets the exact answer.
TEST(SparseCholeskyTest, ConcurrentSolvesOnOneFactorAgree) {
  const int side = 60, n = side * side;
  SparseCholesky chol;
  const SparseCholesky::Matrix a = Grid(side, 0.1);
  ASSERT_TRUE(chol.Factorize(a).ok());
  std::vector<SparseCholesky::Rows3> truths, rhs;
  for (int t = 0; t < 4; ++t) {
    truths.push_back(SparseCholesky::Rows3::Random(n, 3));
    rhs.push_back(Multiply(a, truths.back()));
  }
  std::vector<double> worst(4, 0);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      for (int repeat = 0; repeat < 50; ++repeat) {
        worst[t] = std::max(worst[t], (chol.Solve(rhs[t]) - truths[t]).cwiseAbs().maxCoeff());
      }
    });
  }
  for (std::thread& thread : threads) thread.join();
  for (int t = 0; t < 4; ++t) EXPECT_LT(worst[t], 1e-10) << t;
}

}  // namespace
}  // namespace tryon::util
