// The implicit step matrix M factored for many right-hand sides at once:
// the rows and columns ordered by breadth-first levels of M's graph, so
// that M is block tridiagonal (a level touches only its neighbours), the
// levels merged into blocks of a useful size, and the block LU kept as
// dense blocks; a solve with n columns is then a sequence of GEMMs
// (BLAS-3). Private to core.
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <vector>

namespace fieldsense::filter::detail {

class BlockTridiagonalLu {
 public:
  /// Factors M (square). False when it cannot: a diagonal block of the
  /// elimination is singular or badly conditioned (no pivoting across
  /// blocks), which M-matrices such as I − dt·J of a heat network never
  /// meet. The previous factor is then discarded.
  bool factor(const Eigen::SparseMatrix<double>& M);
  /// True when the factor is of exactly this M (pattern and values).
  bool is_of(const Eigen::SparseMatrix<double>& M) const;
  bool valid() const { return valid_; }
  /// The order: row a of the permuted system is row order()[a] of M.
  const std::vector<int>& order() const { return order_; }
  /// B ← T⁻¹ B with T = M in order() (rows and columns), B's rows in that
  /// order. Columns in parallel (OpenMP) in chunks.
  void solve_in_place(Eigen::MatrixXd& B) const;
  /// Floating-point operations of one solve with `columns` right-hand sides.
  double solve_flops(Eigen::Index columns) const;
  int blocks() const { return static_cast<int>(start_.size()) - 1; }
  int largest_block() const;

 private:
  bool valid_ = false;
  Eigen::SparseMatrix<double> of_;  // the M factored (for is_of)
  std::vector<int> order_;
  std::vector<int> start_;  // block i: permuted rows start_[i] .. start_[i+1]−1
  // S_i⁻¹ (the inverse of the i-th Schur complement), G_i = A_{i,i−1} S_{i−1}⁻¹
  // (i ≥ 1) and H_i = S_i⁻¹ A_{i,i+1} (i < N−1).
  std::vector<Eigen::MatrixXd> s_inv_, g_, h_;
};

}  // namespace fieldsense::filter::detail
