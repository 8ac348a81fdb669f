#include "cholmod_cholesky.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "dense_blas.h"
#include "fieldsense/error.h"

namespace fieldsense::filter::detail {

CholmodCommon::CholmodCommon() {
  cholmod_start(&c_);
  c_.print = 0;         // errors come back as exceptions, not as prints
  c_.error_handler = nullptr;
  // Supernodal LLᵀ always: an indefinite matrix then fails with
  // CHOLMOD_NOT_POSDEF instead of passing as an LDLᵀ with negative D.
  c_.supernodal = CHOLMOD_SUPERNODAL;
  c_.final_ll = 1;
}
CholmodCommon::~CholmodCommon() { cholmod_finish(&c_); }

cholmod_sparse view(const Eigen::SparseMatrix<double>& A, int stype) {
  cholmod_sparse s{};
  s.nrow = static_cast<size_t>(A.rows());
  s.ncol = static_cast<size_t>(A.cols());
  s.nzmax = static_cast<size_t>(A.nonZeros());
  s.p = const_cast<int*>(A.outerIndexPtr());
  s.i = const_cast<int*>(A.innerIndexPtr());
  s.nz = nullptr;
  s.x = const_cast<double*>(A.valuePtr());
  s.z = nullptr;
  s.stype = stype;
  s.itype = CHOLMOD_INT;
  s.xtype = CHOLMOD_REAL;
  s.dtype = CHOLMOD_DOUBLE;
  s.sorted = 1;
  s.packed = 1;
  return s;
}

SparseCholesky::SparseCholesky() = default;
SparseCholesky::~SparseCholesky() {
  if (L_) cholmod_free_factor(&L_, common_.get());
}

namespace {
int stype_of(Triangle t) { return t == Triangle::kUpper ? 1 : -1; }
}  // namespace

void SparseCholesky::analyze(const Eigen::SparseMatrix<double>& A, const std::vector<int>* ordering, Triangle triangle) {
  analyze_as(A, ordering, false, triangle);
}

void SparseCholesky::analyze_as(const Eigen::SparseMatrix<double>& A, const std::vector<int>* ordering, bool gram,
                                Triangle triangle, const Eigen::SparseMatrix<double>* sym, Triangle sym_triangle) {
  if (!A.isCompressed()) throw InternalError("SparseCholesky::analyze: matrix not compressed");
  if (ordering && static_cast<Eigen::Index>(ordering->size()) != A.rows())
    throw InternalError("SparseCholesky::analyze: the ordering has " + std::to_string(ordering->size()) +
                        " entries for a matrix of " + std::to_string(A.rows()) + " rows");
  if (L_) cholmod_free_factor(&L_, common_.get());
  cholmod_sparse s = view(A, gram ? 0 : stype_of(triangle));
  cholmod_common* c = common_.get();
  if (ordering) {
    const int nmethods = c->nmethods, method0 = c->method[0].ordering, postorder = c->postorder;
    c->nmethods = 1;
    c->method[0].ordering = CHOLMOD_GIVEN;
    c->postorder = 0;  // keep the given ordering as it is (its layout is shared)
    L_ = cholmod_analyze_p(&s, const_cast<int*>(ordering->data()), nullptr, 0, c);
    c->nmethods = nmethods;
    c->method[0].ordering = method0;
    c->postorder = postorder;
    ordering_ = *ordering;
  } else {
    if (gram) {
      if (sym && (!sym->isCompressed() || sym->rows() != A.rows() || sym->cols() != A.rows()))
        throw InternalError("SparseCholesky::analyze_gram: the Gram matrix's triangle must be a compressed " +
                            std::to_string(A.rows()) + " × " + std::to_string(A.rows()) + " matrix");
      cholmod_sparse t = sym ? view(*sym, stype_of(sym_triangle)) : cholmod_sparse{};
      order_gram(s, sym ? &t : nullptr);
    } else {
      L_ = cholmod_analyze(&s, c);
    }
    ordering_.clear();
  }
  labels_.clear();
  if (!L_ || c->status < CHOLMOD_OK)
    throw NumericalError("cholmod_analyze failed with status " + std::to_string(c->status));
  n_ = static_cast<int>(A.rows());
  gram_ = gram;
  triangle_ = triangle;
  layout_ = false;
  pattern_p_.assign(A.outerIndexPtr(), A.outerIndexPtr() + A.cols() + 1);
  pattern_i_.assign(A.innerIndexPtr(), A.innerIndexPtr() + A.nonZeros());
}

// A Gram matrix X Xᵀ: of COLAMD on X (which needs no pattern of X Xᵀ),
// METIS and CHOLMOD's nested dissection (NESDIS) on `sym` — a triangle of
// the symmetric matrix on that pattern, when given — and METIS on X where
// COLAMD's factorization is heavy (≥ 500 flops per entry, the test of
// CHOLMOD's default strategy; CHOLMOD forms the pattern of X Xᵀ for it),
// the ordering with the fewest factorization flops is kept (the selected
// inversion that follows costs about as much again). Without `sym`, METIS
// and NESDIS order X. (NESDIS on X as well added 40 s to the analysis of
// the bunny's 9.5k-point prediction — 101 against 61 s for the benchmark —
// and no better ordering on the benchmarks' patterns.)
// CHOLMOD's default (AMD on the formed pattern of X Xᵀ, METIS only when
// also lnz/anz ≥ 5) filled the prediction's factor more or as much on every
// pattern measured (filter_bench, factor entries, default → COLAMD or
// METIS): 4-layer lattice 1k 389 k → 311 k, 4k 4.33 M → 2.87 M, 16k
// 15.0 M → 15.0 M; 2-D 4k 1.29 M → 1.18 M, 16k 6.64 M → 5.32 M; the bunny
// at 5.5 mm 8.35 M → 4.81 M (20.4 → 6.1 GFLOP). Until 2026-12-16 only
// COLAMD and, where heavy, METIS on X were tried; on the default run's
// four-layer windows that kept COLAMD's 3.06e8 flops where METIS needs
// 1.37e8 (n = 1,704), 1.90e8 where NESDIS needs 6.1e7 (n = 1,368) — and
// the analyses are rare now (once per model pattern: per bead start). On
// the symmetric matrix the nested dissections take a tenth of the time
// (2–4 against 22–34 ms at n ≈ 500–900: no pattern of X Xᵀ to form) and
// order somewhat differently: on those windows METIS gave the same flops
// either way and NESDIS more; on the thin lattice ring of the test
// (n = 528) METIS 1.28e7 against 1.02e7 on X, NESDIS 1.12e7 against 9.7e6;
// the 4-layer lattice at 4k: 2.44 M factor entries on X, 2.87 M on the
// symmetric matrix.
void SparseCholesky::order_gram(cholmod_sparse& s, cholmod_sparse* sym) {
  cholmod_common* c = common_.get();
  const int nmethods = c->nmethods, method0 = c->method[0].ordering;
  c->nmethods = 1;
  double best_fl = 0, best_lnz = 0;
  const auto candidate = [&](int method, cholmod_sparse* a) {
    c->method[0].ordering = method;
    cholmod_factor* f = cholmod_analyze(a, c);
    if (f && c->status >= CHOLMOD_OK && (!L_ || c->fl < best_fl)) {
      if (L_) cholmod_free_factor(&L_, c);
      L_ = f, f = nullptr, best_fl = c->fl, best_lnz = c->lnz;
    }
    if (f) cholmod_free_factor(&f, c);
    if (L_) c->status = CHOLMOD_OK;  // METIS not installed, or out of memory: the best so far stands
  };
  candidate(CHOLMOD_COLAMD, &s);
  const bool heavy = L_ && best_fl >= 500 * best_lnz;  // COLAMD's: the old rule's candidates stay in
  if (sym) candidate(CHOLMOD_METIS, sym), candidate(CHOLMOD_NESDIS, sym);
  if (!sym || heavy) candidate(CHOLMOD_METIS, &s);
  if (!sym) candidate(CHOLMOD_NESDIS, &s);
  c->fl = best_fl, c->lnz = best_lnz;  // the kept analysis' counts (flops() reports them)
  c->nmethods = nmethods;
  c->method[0].ordering = method0;
}

void SparseCholesky::analyze_gram(const Eigen::SparseMatrix<double>& X, const Eigen::SparseMatrix<double>* gram,
                                  Triangle gram_triangle) {
  analyze_as(X, nullptr, true, Triangle::kLower, gram, gram_triangle);
}

std::vector<int> SparseCholesky::ordering() const {
  if (!L_) throw InternalError("SparseCholesky::ordering: no analysis");
  const auto* P = static_cast<const int*>(L_->Perm);
  std::vector<int> p(L_->n);
  for (size_t k = 0; k < p.size(); ++k) {
    const int q = P ? P[k] : static_cast<int>(k);
    p[k] = labels_.empty() ? q : labels_[static_cast<size_t>(q)];
  }
  return p;
}

void SparseCholesky::analyze_permuted(const Eigen::SparseMatrix<double>& A, const std::vector<int>& perm) {
  if (static_cast<Eigen::Index>(perm.size()) != A.rows())
    throw InternalError("SparseCholesky::analyze_permuted: the permutation has " + std::to_string(perm.size()) +
                        " entries for a matrix of " + std::to_string(A.rows()) + " rows");
  cholmod_common* c = common_.get();
  const int nmethods = c->nmethods, method0 = c->method[0].ordering, postorder = c->postorder;
  c->nmethods = 1;
  c->method[0].ordering = CHOLMOD_NATURAL;
  c->postorder = 0;  // else CHOLMOD postorders the natural ordering (CHOLMOD_POSTORDERED) and permutes again
  const auto restore = [&] { c->nmethods = nmethods, c->method[0].ordering = method0, c->postorder = postorder; };
  try {
    analyze_as(A, nullptr, false, Triangle::kLower);
  } catch (...) {
    restore();
    throw;
  }
  restore();
  if (L_->ordering != CHOLMOD_NATURAL)
    throw InternalError("SparseCholesky::analyze_permuted: CHOLMOD did not keep the natural ordering (ordering " + std::to_string(L_->ordering) + ")");
  labels_ = perm;
}

void SparseCholesky::factorize_analyzed(const Eigen::SparseMatrix<double>& A, const std::string& what, Triangle triangle) {
  if (!L_ || A.rows() != n_ || A.cols() != n_)
    throw InternalError("SparseCholesky::factorize_analyzed: no analysis of a " + std::to_string(A.rows()) + " × " +
                        std::to_string(A.cols()) + " matrix");
  numeric(A, what, triangle);
}

void SparseCholesky::factorize(const Eigen::SparseMatrix<double>& A, const std::string& what,
                               const std::vector<int>* ordering, Triangle triangle) {
  const bool same = L_ && A.rows() == n_ && !gram_ && triangle == triangle_ &&
                    static_cast<Eigen::Index>(pattern_p_.size()) == A.cols() + 1 &&
                    std::equal(pattern_p_.begin(), pattern_p_.end(), A.outerIndexPtr()) &&
                    static_cast<Eigen::Index>(pattern_i_.size()) == A.nonZeros() &&
                    std::equal(pattern_i_.begin(), pattern_i_.end(), A.innerIndexPtr()) &&
                    (ordering ? *ordering == ordering_ : ordering_.empty()) && labels_.empty();
  if (!same) analyze_as(A, ordering, false, triangle);
  numeric(A, what, triangle);
}

void SparseCholesky::numeric(const Eigen::SparseMatrix<double>& A, const std::string& what, Triangle triangle) {
  if (!A.isCompressed()) throw InternalError("SparseCholesky::factorize: matrix not compressed");
  cholmod_sparse s = view(A, stype_of(triangle));
  const int ok = cholmod_factorize(&s, L_, common_.get());
  flops_ = common_.get()->fl;
  const int status = common_.get()->status;
  if (!ok || status == CHOLMOD_NOT_POSDEF || status < CHOLMOD_OK || L_->minor < L_->n)
    throw NumericalError(what + ": cholmod_factorize failed (status " + std::to_string(status) +
                         (status == CHOLMOD_NOT_POSDEF ? ", not positive definite" : "") + ") at column " +
                         std::to_string(L_->minor) + " of " + std::to_string(L_->n));
}

Eigen::VectorXd SparseCholesky::solve(const Eigen::VectorXd& b) const {
  return solve(Eigen::MatrixXd(b)).col(0);
}

Eigen::MatrixXd SparseCholesky::solve(const Eigen::MatrixXd& B) const { return solve(B, common_); }

Eigen::MatrixXd SparseCholesky::solve(const Eigen::MatrixXd& B, CholmodCommon& common) const {
  cholmod_dense d{};
  d.nrow = static_cast<size_t>(B.rows());
  d.ncol = static_cast<size_t>(B.cols());
  d.nzmax = d.nrow * d.ncol;
  d.d = d.nrow;
  Eigen::MatrixXd Bp;  // analyze_permuted: B in the factored matrix's labels
  if (!labels_.empty()) {
    Bp.resize(B.rows(), B.cols());
    for (Eigen::Index k = 0; k < B.rows(); ++k) Bp.row(k) = B.row(labels_[static_cast<size_t>(k)]);
  }
  d.x = const_cast<double*>(labels_.empty() ? B.data() : Bp.data());
  d.xtype = CHOLMOD_REAL;
  d.dtype = CHOLMOD_DOUBLE;
  cholmod_dense* x = cholmod_solve(CHOLMOD_A, L_, &d, common.get());
  if (!x) throw NumericalError("cholmod_solve failed with status " + std::to_string(common.get()->status));
  const Eigen::Map<const Eigen::MatrixXd> xm(static_cast<const double*>(x->x), B.rows(), B.cols());
  Eigen::MatrixXd out(B.rows(), B.cols());
  if (labels_.empty()) out = xm;
  else
    for (Eigen::Index k = 0; k < B.rows(); ++k) out.row(labels_[static_cast<size_t>(k)]) = xm.row(k);
  cholmod_free_dense(&x, common.get());
  return out;
}

double SparseCholesky::log_det() const {
  double ld = 0;
  if (L_->is_super) {
    const auto* super = static_cast<const int*>(L_->super);
    const auto* pi = static_cast<const int*>(L_->pi);
    const auto* px = static_cast<const int*>(L_->px);
    const auto* x = static_cast<const double*>(L_->x);
    for (size_t s = 0; s < L_->nsuper; ++s) {
      const int ncols = super[s + 1] - super[s];
      const int nrows = pi[s + 1] - pi[s];
      for (int c = 0; c < ncols; ++c) ld += 2 * std::log(x[px[s] + c * nrows + c]);
    }
  } else {
    const auto* p = static_cast<const int*>(L_->p);
    const auto* x = static_cast<const double*>(L_->x);
    for (size_t j = 0; j < L_->n; ++j) ld += L_->is_ll ? 2 * std::log(x[p[j]]) : std::log(x[p[j]]);
  }
  return ld;
}

int SelectedInverse::position(int i, int j) const {
  int a = inv_perm[static_cast<size_t>(i)], b = inv_perm[static_cast<size_t>(j)];
  if (a < b) std::swap(a, b);  // lower: row a in column b
  const auto first = rowind.begin() + colptr[static_cast<size_t>(b)], last = rowind.begin() + colptr[static_cast<size_t>(b) + 1];
  const auto it = std::lower_bound(first, last, a);
  return it == last || *it != a ? -1 : static_cast<int>(it - rowind.begin());
}

double SelectedInverse::at(int i, int j) const {
  const int p = position(i, j);
  return p < 0 ? std::numeric_limits<double>::quiet_NaN() : values[static_cast<size_t>(p)];
}

// Column j of a supernode s (columns k1 … k2 − 1, rows Ls[pi[s] …
// pi[s + 1]), values column-major at px[s]) holds the supernode's rows from
// its own diagonal on: the layout CHOLMOD's conversion to a simplicial
// factor produces, without its copies.
void SparseCholesky::build_layout() const {
  if (layout_) return;
  if (!L_ || !L_->is_super)
    throw InternalError("SparseCholesky: the factor is not supernodal (selected inversion needs CHOLMOD's supernodal LLᵀ)");
  const int n = static_cast<int>(L_->n);
  const auto* super = static_cast<const int*>(L_->super);
  const auto* pi = static_cast<const int*>(L_->pi);
  const auto* ls = static_cast<const int*>(L_->s);
  const auto* P = static_cast<const int*>(L_->Perm);
  SelectedInverse& z = inverse_;
  z.colptr.assign(static_cast<size_t>(n) + 1, 0);
  for (size_t s = 0; s < L_->nsuper; ++s) {
    const int nsrow = pi[s + 1] - pi[s];
    for (int j = super[s]; j < super[s + 1]; ++j) z.colptr[static_cast<size_t>(j) + 1] = nsrow - (j - super[s]);
  }
  for (int j = 0; j < n; ++j) z.colptr[static_cast<size_t>(j) + 1] += z.colptr[static_cast<size_t>(j)];
  z.rowind.resize(static_cast<size_t>(z.colptr[static_cast<size_t>(n)]));
  for (size_t s = 0; s < L_->nsuper; ++s)
    for (int j = super[s]; j < super[s + 1]; ++j)
      std::copy(ls + pi[s] + (j - super[s]), ls + pi[s + 1], z.rowind.begin() + z.colptr[static_cast<size_t>(j)]);
  z.perm.resize(static_cast<size_t>(n));
  z.inv_perm.resize(static_cast<size_t>(n));
  for (int k = 0; k < n; ++k) {
    const int q = P ? P[k] : k;
    z.perm[static_cast<size_t>(k)] = labels_.empty() ? q : labels_[static_cast<size_t>(q)];
  }
  for (int k = 0; k < n; ++k) z.inv_perm[static_cast<size_t>(z.perm[static_cast<size_t>(k)])] = k;
  layout_ = true;
}

const SelectedInverse& SparseCholesky::selected_inverse() const {
  build_layout();
  if (L_->xtype != CHOLMOD_REAL || !L_->is_ll) throw InternalError("SparseCholesky::selected_inverse: no numeric LLᵀ factor");
  const auto* super = static_cast<const int*>(L_->super);
  const auto* pi = static_cast<const int*>(L_->pi);
  const auto* px = static_cast<const int*>(L_->px);
  const auto* x = static_cast<const double*>(L_->x);
  const auto& cp = inverse_.colptr;
  lx_.resize(inverse_.rowind.size());
  for (size_t s = 0; s < L_->nsuper; ++s) {
    const int nsrow = pi[s + 1] - pi[s];
    for (int j = super[s]; j < super[s + 1]; ++j) {
      const int t = j - super[s];
      const double* col = x + px[s] + static_cast<size_t>(t) * static_cast<size_t>(nsrow) + t;
      std::copy(col, col + (nsrow - t), lx_.begin() + cp[static_cast<size_t>(j)]);
    }
  }
  takahashi(inverse_, lx_.data());
  return inverse_;
}

SelectedInverse SparseCholesky::factor_pattern() const {
  build_layout();
  SelectedInverse z;
  z.colptr = inverse_.colptr, z.rowind = inverse_.rowind, z.perm = inverse_.perm, z.inv_perm = inverse_.inv_perm;
  return z;
}

SparseCholesky::SparseCholesky(const SparseCholesky& other)
    : n_(other.n_), pattern_p_(other.pattern_p_), pattern_i_(other.pattern_i_), ordering_(other.ordering_),
      labels_(other.labels_), gram_(other.gram_), triangle_(other.triangle_), flops_(other.flops_) {
  if (other.L_) {
    L_ = cholmod_copy_factor(other.L_, common_.get());
    if (!L_) throw NumericalError("cholmod_copy_factor failed with status " + std::to_string(common_.get()->status));
  }
}

void takahashi(SelectedInverse& z, const double* Lx) {
  const int n = static_cast<int>(z.perm.size());
  z.values.resize(z.rowind.size());
  const int* Lp = z.colptr.data();
  const int* Li = z.rowind.data();
  // Supernodal Takahashi recurrences. A supernode is a run of columns J
  // sharing the rows I below them (struct(j) = {j} ∪ struct(j + 1)); with
  // the dense blocks L_JJ, L_IJ and Z_II (Z_II lies on the pattern: I is a
  // clique of the filled graph, and its columns are done already):
  //   Z_IJ = −Z_II L_IJ L_JJ⁻¹,   Z_JJ = L_JJ⁻ᵀ (L_JJ⁻¹ − L_IJᵀ Z_IJ),
  // from Z L = L⁻ᵀ (upper) and Lᵀ Z = L⁻¹ (lower). Dense products instead
  // of one scalar recurrence per entry.
  std::vector<int> super{0};
  for (int j = 0; j + 1 < n; ++j) {
    const int cj = Lp[j + 1] - Lp[j], cn = Lp[j + 2] - Lp[j + 1];
    if (!(cj == cn + 1 && cj > 1 && Li[Lp[j] + 1] == j + 1)) super.push_back(j + 1);
  }
  if (n > 0) super.push_back(n);
  std::vector<int> pos(static_cast<size_t>(n), -1);  // row → position in I
  Eigen::MatrixXd Ljj, Lij, Zii, Zij, Zjj, R;
  for (int sn = static_cast<int>(super.size()) - 2; sn >= 0; --sn) {
    const int j0 = super[static_cast<size_t>(sn)], nj = super[static_cast<size_t>(sn) + 1] - j0;
    const int sz = Lp[j0 + 1] - Lp[j0], ni = sz - nj;
    const int* rows = Li + Lp[j0];
    Ljj.setZero(nj, nj);
    Lij.resize(ni, nj);
    for (int t = 0; t < nj; ++t) {
      const double* x = Lx + Lp[j0 + t];  // rows[t], …, rows[sz − 1]
      for (int a = t; a < nj; ++a) Ljj(a, t) = x[a - t];
      for (int a = 0; a < ni; ++a) Lij(a, t) = x[nj + a - t];
    }
    // R = L_JJ⁻¹ (lower).
    R.setIdentity(nj, nj);
    blas::trsm_lower('L', 'N', 1.0, Ljj, R);
    Zjj = R;  // becomes R − L_IJᵀ Z_IJ, then Rᵀ (…)
    if (ni > 0) {
      for (int a = 0; a < ni; ++a) pos[static_cast<size_t>(rows[nj + a])] = a;
      Zii.resize(ni, ni);  // lower triangle only (read by symm)
      for (int b = 0; b < ni; ++b) {
        const int r = rows[nj + b];
        for (int p = Lp[r]; p < Lp[r + 1]; ++p) {
          const int a = pos[static_cast<size_t>(Li[p])];
          if (a >= 0) Zii(a, b) = z.values[static_cast<size_t>(p)];
        }
      }
      for (int a = 0; a < ni; ++a) pos[static_cast<size_t>(rows[nj + a])] = -1;
      Zij.resize(ni, nj);
      blas::symm_left_lower(-1.0, Zii, Lij, 0.0, Zij);  // −Z_II L_IJ
      blas::trmm_lower('R', 'N', 1.0, R, Zij);         // · L_JJ⁻¹
      blas::gemm('T', 'N', -1.0, Lij, Zij, 1.0, Zjj);
    }
    blas::trmm_lower('L', 'T', 1.0, R, Zjj);
    for (int t = 0; t < nj; ++t) {
      double* zv = z.values.data() + Lp[j0 + t];
      for (int a = t; a < nj; ++a) zv[a - t] = Zjj(a, t);
      for (int a = 0; a < ni; ++a) zv[nj + a - t] = Zij(a, t);
    }
  }
}

}  // namespace fieldsense::filter::detail
