// RAII wrapper of a CHOLMOD Cholesky factorization of a sparse symmetric
// positive definite matrix given as an Eigen matrix (lower triangle used).
// Private to core: CHOLMOD types never reach the public headers.
#pragma once

#include <cholmod.h>

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <string>
#include <vector>

namespace fieldsense::filter::detail {

/// One cholmod_common; each thread that calls CHOLMOD needs its own.
class CholmodCommon {
 public:
  CholmodCommon();
  ~CholmodCommon();
  CholmodCommon(const CholmodCommon&) = delete;
  CholmodCommon& operator=(const CholmodCommon&) = delete;
  cholmod_common* get() { return &c_; }

 private:
  cholmod_common c_;
};

/// Entries of A⁻¹ on the pattern of the Cholesky factor (selected inversion).
struct SelectedInverse {
  std::vector<int> colptr, rowind;  ///< the factor's lower pattern, permuted ordering
  std::vector<double> values;       ///< Z = (P A Pᵀ)⁻¹ on that pattern
  std::vector<int> perm, inv_perm;  ///< row k of P A Pᵀ is row perm[k] of A
  /// (A⁻¹)_ij if (i, j) lies on the pattern; NaN otherwise.
  double at(int i, int j) const;
  /// The index into `values` of (A⁻¹)_ij (either triangle); −1 if off the pattern.
  int position(int i, int j) const;
};

/// Takahashi recurrences: Z = (L Lᵀ)⁻¹ on the pattern of a lower-triangular
/// factor L given column-wise on z's layout (`z.colptr`, `z.rowind`,
/// diagonal first in each column, values `Lx`); z.values receives Z.
void takahashi(SelectedInverse& z, const double* Lx);

/// Which triangle of a symmetric matrix CHOLMOD reads (the other is
/// ignored). For a matrix with both stored, kUpper saves one of the two
/// transpositions CHOLMOD's supernodal factorization makes of a permuted
/// lower triangle (cholmod_factorize: tril(PAP') from triu(A) in one pass).
enum class Triangle { kLower, kUpper };

class SparseCholesky {
 public:
  SparseCholesky();
  ~SparseCholesky();
  /// A copy with its own cholmod_common (the analysis and the numeric
  /// factor copied: the copy factors matrices of the same pattern without a
  /// new analysis).
  SparseCholesky(const SparseCholesky& other);
  SparseCholesky& operator=(const SparseCholesky&) = delete;

  /// Symbolic analysis of A's pattern, explicit zeros included: with
  /// CHOLMOD's fill-reducing ordering, or with `ordering` when given
  /// (row k of the permuted matrix is row ordering[k] of A; e.g. a perfect
  /// elimination ordering of a chordal pattern, which then has no fill).
  /// Re-done only when the pattern or the ordering changes.
  void analyze(const Eigen::SparseMatrix<double>& A, const std::vector<int>* ordering = nullptr,
               Triangle triangle = Triangle::kLower);
  /// The symbolic analysis of X Xᵀ (X n × m, any pattern) without forming
  /// the product: of the orderings COLAMD on X's columns (its structural
  /// pattern, exact zeros included), METIS and CHOLMOD's nested dissection,
  /// the one with the fewest factorization flops, for factorize_analyzed to
  /// factor a symmetric matrix on that pattern. With `gram` (a triangle of
  /// a symmetric matrix on the pattern of X Xᵀ, e.g. the matrix to be
  /// factored) the two nested dissections order it, cheaply, and METIS
  /// orders X (forming the pattern of X Xᵀ) only where COLAMD's
  /// factorization is heavy (≥ 500 flops per factor entry).
  void analyze_gram(const Eigen::SparseMatrix<double>& X, const Eigen::SparseMatrix<double>* gram = nullptr,
                    Triangle gram_triangle = Triangle::kLower);
  /// The current analysis' ordering: row k of the factored matrix is row
  /// ordering()[k] of the given one.
  std::vector<int> ordering() const;
  /// Re-analyzes for matrices given already permuted by `perm` (row k of
  /// A is row perm[k] of the matrix meant), lower triangle: CHOLMOD's
  /// natural ordering, with which its factorization reads A as it is
  /// instead of permuting and transposing it — one pass over the matrix
  /// less per factorization. With perm the ordering of an analysis of the
  /// matrix meant (postordered, as CHOLMOD's are), the factor is the same,
  /// entry for entry. selected_inverse() and solve() keep the labels of the
  /// matrix meant; factorize_analyzed takes matrices so permuted, kLower.
  void analyze_permuted(const Eigen::SparseMatrix<double>& A, const std::vector<int>& perm);
  /// Numeric factorization of the symmetric A (the given triangle, original
  /// ordering) under the current analysis, with no new analysis and no
  /// pattern check: A's pattern must lie in the analyzed one (e.g. A is
  /// X Xᵀ, or a matrix on its pattern, after analyze_gram(X)). Errors as
  /// factorize's.
  void factorize_analyzed(const Eigen::SparseMatrix<double>& A, const std::string& what,
                          Triangle triangle = Triangle::kLower);
  /// Numeric factorization; analyzes first if A's pattern (or the ordering,
  /// or the triangle) differs from the analyzed one. Throws NumericalError naming `what`, the
  /// CHOLMOD status and the column where the matrix is not positive definite.
  void factorize(const Eigen::SparseMatrix<double>& A, const std::string& what,
                 const std::vector<int>* ordering = nullptr, Triangle triangle = Triangle::kLower);
  Eigen::VectorXd solve(const Eigen::VectorXd& b) const;
  Eigen::MatrixXd solve(const Eigen::MatrixXd& B) const;
  /// The same solve with the caller's cholmod_common: safe from several
  /// threads at once (cholmod_solve only reads a factor), one common each.
  Eigen::MatrixXd solve(const Eigen::MatrixXd& B, CholmodCommon& common) const;
  /// log det A = 2 Σ log L_jj (LLᵀ) or Σ log D_jj (LDLᵀ).
  double log_det() const;
  /// Floating-point operations of the last numeric factorization (CHOLMOD's count).
  double flops() const { return flops_; }
  /// Z = A⁻¹ on the factor's pattern (Takahashi recurrences on the
  /// supernodal factor's columns). The result lives in this object until
  /// the next factorization or selected_inverse() (its pattern is kept per
  /// analysis, its buffers reused): not for concurrent calls.
  const SelectedInverse& selected_inverse() const;
  /// The factor's pattern and ordering only (values empty).
  SelectedInverse factor_pattern() const;
  int rows() const { return n_; }

 private:
  mutable CholmodCommon common_;
  cholmod_factor* L_ = nullptr;
  int n_ = 0;
  std::vector<int> pattern_p_, pattern_i_;
  std::vector<int> ordering_;  // the given ordering analyzed with; empty: CHOLMOD's
  std::vector<int> labels_;    // analyze_permuted: row k of the inputs is row labels_[k] of the matrix meant
  bool gram_ = false;          // the analysis is of X Xᵀ (stype 0) rather than of a triangle
  Triangle triangle_ = Triangle::kLower;  // the triangle analyzed (not for a Gram analysis)
  void analyze_as(const Eigen::SparseMatrix<double>& A, const std::vector<int>* ordering, bool gram, Triangle triangle,
                  const Eigen::SparseMatrix<double>* sym = nullptr, Triangle sym_triangle = Triangle::kLower);
  void numeric(const Eigen::SparseMatrix<double>& A, const std::string& what, Triangle triangle);
  double flops_ = 0;
  // The factor's columns as a column-compressed lower triangle (the
  // supernodes' rows, explicit zeros included), built once per analysis;
  // the values copied from the supernodes per selected inversion.
  mutable SelectedInverse inverse_;
  mutable std::vector<double> lx_;
  mutable bool layout_ = false;
  void build_layout() const;
  void order_gram(cholmod_sparse& s, cholmod_sparse* sym);
};

/// A non-owning cholmod_sparse view of a compressed Eigen matrix.
cholmod_sparse view(const Eigen::SparseMatrix<double>& A, int stype);

}  // namespace fieldsense::filter::detail
