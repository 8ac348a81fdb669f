// The congruence Mᵀ S M of the sparse filter's prediction, assembled in
// its factor's ordering, and the maps between factor layouts: internal to
// core/src/filter.
#pragma once

#include <Eigen/SparseCore>
#include <algorithm>
#include <string>
#include <utility>
#include <vector>

#include "cholmod_cholesky.h"

namespace fieldsense::filter::detail {

using SpMat = Eigen::SparseMatrix<double>;

// Mᵀ with its rows relabeled (row i to inv[i]; none: kept), each column's
// rows descending, and where each entry's value is in M's arrays (src):
// built once per pattern, its values gathered per prediction.
struct RelabeledTranspose {
  std::vector<int> ptr, row, src;
  std::vector<double> val;
  RelabeledTranspose() = default;
  RelabeledTranspose(const SpMat& M, const std::vector<int>* inv) {
    const auto n = static_cast<size_t>(M.rows());
    ptr.assign(n + 1, 0);
    for (Eigen::Index q = 0; q < M.nonZeros(); ++q) ++ptr[static_cast<size_t>(M.innerIndexPtr()[q]) + 1];
    for (size_t a = 0; a < n; ++a) ptr[a + 1] += ptr[a];
    row.resize(static_cast<size_t>(M.nonZeros()));
    src.resize(row.size());
    std::vector<int> next(ptr.begin(), ptr.end() - 1);
    for (Eigen::Index i = 0; i < M.outerSize(); ++i)
      for (int q = M.outerIndexPtr()[i]; q < M.outerIndexPtr()[i + 1]; ++q) {
        const auto a = static_cast<size_t>(M.innerIndexPtr()[q]);
        const auto r = static_cast<size_t>(next[a]++);
        row[r] = inv ? (*inv)[static_cast<size_t>(i)] : static_cast<int>(i);
        src[r] = q;
      }
    std::vector<std::pair<int, int>> col;
    for (size_t a = 0; a < n; ++a) {
      col.clear();
      for (int r = ptr[a]; r < ptr[a + 1]; ++r) col.emplace_back(row[static_cast<size_t>(r)], src[static_cast<size_t>(r)]);
      std::sort(col.begin(), col.end(), [](const auto& x, const auto& y) { return x.first > y.first; });
      for (size_t b = 0; b < col.size(); ++b)
        row[static_cast<size_t>(ptr[a]) + b] = col[b].first, src[static_cast<size_t>(ptr[a]) + b] = col[b].second;
    }
    val.assign(row.size(), 0.0);
    gather(M);
  }
  void gather(const SpMat& M) {
    for (size_t r = 0; r < src.size(); ++r) val[r] = M.valuePtr()[src[r]];
  }
};

// The lower triangle of Π Mᵀ S M Πᵀ (S symmetric, both triangles stored,
// M and S in the original ordering; Π the permutation with row k of the
// result row perm[k] of Mᵀ S M, inv its inverse; none: the identity),
// column by column with dense accumulators: t = S M(:,j), j = perm[k], then
// the rows of Mᵀ t that land at or below k (Mt = Mᵀ relabeled by inv, its
// rows descending: each column is read until its rows fall above). `form`:
// kValues overwrites `out`'s values on its pattern (from a build with the
// same patterns of M and S and the same permutation); kPattern makes `out`'s
// pattern — the structural pattern with `extra`'s (original ordering)
// added — with zero values, kPatternAndValues both. A few flops per entry of the result — CHOLMOD
// assembling the Gram matrix X Xᵀ (X = Mᵀ Ĝ) inside its factorization had
// been 40 % of a prediction at 1k; given in its factor's ordering, lower
// triangle, CHOLMOD factors the result as it is (analyze_permuted).
enum class Form { kValues, kPattern, kPatternAndValues };
void congruence_lower(const SpMat& M, const RelabeledTranspose& Mt, const SpMat& S, const SpMat* extra, SpMat& out, Form form,
                      const std::vector<int>* perm = nullptr, const std::vector<int>* inv = nullptr);

// Where each entry p of F's layout lies in Z's layout (both lower
// triangles, each in its own ordering): F's entries bucketed by Z's
// column, each column of Z scattered once — no search per entry.
std::vector<int> positions_in(const detail::SelectedInverse& Z, const detail::SelectedInverse& F, const std::string& what);

// A matrix with A's values on pattern(A) ∪ pattern(P) (explicit zeros elsewhere).
SpMat padded(const SpMat& A, const SpMat& P);

}  // namespace fieldsense::filter::detail
