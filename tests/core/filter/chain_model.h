// Test support: a 1-D chain of cells as the filters' tests' model, and the
// matrix that measures some of its cells.
#pragma once

#include <Eigen/Sparse>
#include <vector>

namespace fieldsense::filter::testing {

/// M = I + dt·C⁻¹K for n cells coupled by `a` to their neighbours, with a
/// loss `loss` on every cell (row diagonally dominant, like the model's).
inline Eigen::SparseMatrix<double> chain_step(int n, double a, double loss) {
  std::vector<Eigen::Triplet<double>> t;
  for (int i = 0; i < n; ++i) {
    double d = 1 + loss;
    if (i > 0) t.emplace_back(i, i - 1, -a), d += a;
    if (i + 1 < n) t.emplace_back(i, i + 1, -a), d += a;
    t.emplace_back(i, i, d);
  }
  Eigen::SparseMatrix<double> M(n, n);
  M.setFromTriplets(t.begin(), t.end());
  return M;
}

/// Rows picking the cells `idx` of n.
inline Eigen::SparseMatrix<double> selection(const std::vector<int>& idx, int n) {
  std::vector<Eigen::Triplet<double>> t;
  for (size_t r = 0; r < idx.size(); ++r) t.emplace_back(static_cast<int>(r), idx[r], 1.0);
  Eigen::SparseMatrix<double> C(static_cast<Eigen::Index>(idx.size()), n);
  C.setFromTriplets(t.begin(), t.end());
  return C;
}

}  // namespace fieldsense::filter::testing
