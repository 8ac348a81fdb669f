// Equality of compressed sparse matrices, for the filters' caches of a
// factor of M (reused while M repeats). Private to core.
#pragma once

#include <Eigen/SparseCore>
#include <algorithm>

namespace fieldsense::filter::detail {

/// Same size and stored pattern (both compressed; explicit zeros count).
inline bool same_pattern(const Eigen::SparseMatrix<double>& a, const Eigen::SparseMatrix<double>& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols() || a.nonZeros() != b.nonZeros() || !a.isCompressed() ||
      !b.isCompressed())
    return false;
  return std::equal(a.outerIndexPtr(), a.outerIndexPtr() + a.outerSize() + 1, b.outerIndexPtr()) &&
         std::equal(a.innerIndexPtr(), a.innerIndexPtr() + a.nonZeros(), b.innerIndexPtr());
}

/// Same pattern and the same values, bit for bit.
inline bool same_matrix(const Eigen::SparseMatrix<double>& a, const Eigen::SparseMatrix<double>& b) {
  return same_pattern(a, b) && std::equal(a.valuePtr(), a.valuePtr() + a.nonZeros(), b.valuePtr());
}

}  // namespace fieldsense::filter::detail
