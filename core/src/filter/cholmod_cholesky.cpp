#include "cholmod_cholesky.h"

#include <algorithm>
#include <cmath>
#include <limits>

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

void SparseCholesky::analyze(const Eigen::SparseMatrix<double>& A) {
  if (!A.isCompressed()) throw InternalError("SparseCholesky::analyze: matrix not compressed");
  if (L_) cholmod_free_factor(&L_, common_.get());
  cholmod_sparse s = view(A, -1);
  L_ = cholmod_analyze(&s, common_.get());
  if (!L_ || common_.get()->status < CHOLMOD_OK)
    throw NumericalError("cholmod_analyze failed with status " + std::to_string(common_.get()->status));
  n_ = static_cast<int>(A.rows());
  pattern_p_.assign(A.outerIndexPtr(), A.outerIndexPtr() + A.cols() + 1);
  pattern_i_.assign(A.innerIndexPtr(), A.innerIndexPtr() + A.nonZeros());
}

void SparseCholesky::factorize(const Eigen::SparseMatrix<double>& A, const std::string& what) {
  const bool same = L_ && A.rows() == n_ &&
                    std::equal(pattern_p_.begin(), pattern_p_.end(), A.outerIndexPtr()) &&
                    static_cast<Eigen::Index>(pattern_i_.size()) == A.nonZeros() &&
                    std::equal(pattern_i_.begin(), pattern_i_.end(), A.innerIndexPtr());
  if (!same) analyze(A);
  cholmod_sparse s = view(A, -1);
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

Eigen::MatrixXd SparseCholesky::solve(const Eigen::MatrixXd& B) const {
  cholmod_dense d{};
  d.nrow = static_cast<size_t>(B.rows());
  d.ncol = static_cast<size_t>(B.cols());
  d.nzmax = d.nrow * d.ncol;
  d.d = d.nrow;
  d.x = const_cast<double*>(B.data());
  d.xtype = CHOLMOD_REAL;
  d.dtype = CHOLMOD_DOUBLE;
  cholmod_dense* x = cholmod_solve(CHOLMOD_A, L_, &d, common_.get());
  if (!x) throw NumericalError("cholmod_solve failed with status " + std::to_string(common_.get()->status));
  Eigen::MatrixXd out = Eigen::Map<Eigen::MatrixXd>(static_cast<double*>(x->x), B.rows(), B.cols());
  cholmod_free_dense(&x, common_.get());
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

double SelectedInverse::at(int i, int j) const {
  int a = inv_perm[static_cast<size_t>(i)], b = inv_perm[static_cast<size_t>(j)];
  if (a < b) std::swap(a, b);  // lower: row a in column b
  const auto first = rowind.begin() + colptr[static_cast<size_t>(b)], last = rowind.begin() + colptr[static_cast<size_t>(b) + 1];
  const auto it = std::lower_bound(first, last, a);
  if (it == last || *it != a) return std::numeric_limits<double>::quiet_NaN();
  return values[static_cast<size_t>(it - rowind.begin())];
}

SelectedInverse SparseCholesky::selected_inverse() const {
  // A simplicial, packed LLᵀ copy of the factor (the stored one stays as is).
  cholmod_factor* F = cholmod_copy_factor(L_, common_.get());
  if (!F || !cholmod_change_factor(CHOLMOD_REAL, 1, 0, 1, 1, F, common_.get()))
    throw NumericalError("selected inversion: cholmod_change_factor failed with status " +
                         std::to_string(common_.get()->status));
  const int n = static_cast<int>(F->n);
  const auto* Lp = static_cast<const int*>(F->p);
  const auto* Li = static_cast<const int*>(F->i);
  const auto* Lx = static_cast<const double*>(F->x);
  SelectedInverse z;
  z.colptr.assign(Lp, Lp + n + 1);
  z.rowind.assign(Li, Li + Lp[n]);
  z.values.assign(static_cast<size_t>(Lp[n]), 0.0);
  z.perm.resize(static_cast<size_t>(n));
  z.inv_perm.resize(static_cast<size_t>(n));
  const auto* P = static_cast<const int*>(F->Perm);
  for (int k = 0; k < n; ++k) {
    z.perm[static_cast<size_t>(k)] = P ? P[k] : k;
    z.inv_perm[static_cast<size_t>(z.perm[static_cast<size_t>(k)])] = k;
  }
  // Takahashi: for j = n-1 … 0, with I = struct(L_{:,j}) \ {j}:
  //   Z_Ij = −Z_II L_Ij / L_jj,   Z_jj = 1/L_jj² − L_Ijᵀ Z_Ij / L_jj.
  // Z_II lies on the factor's pattern (the rows of a column form a clique of
  // the filled graph); a merge-walk down each column of I finds it.
  std::vector<double> zIj;
  std::vector<int> pos(static_cast<size_t>(n), -1);  // row → position in I
  for (int j = n - 1; j >= 0; --j) {
    const int s = Lp[j], e = Lp[j + 1];
    const double ljj = Lx[s];
    const int m = e - s - 1;
    zIj.assign(static_cast<size_t>(m), 0.0);
    for (int a = 0; a < m; ++a) pos[static_cast<size_t>(Li[s + 1 + a])] = a;
    for (int a = 0; a < m; ++a) {
      const int r = Li[s + 1 + a];
      const double lr = Lx[s + 1 + a];
      // Column r holds Z(r, r) (first) and Z(q, r) for q > r.
      for (int p = Lp[r]; p < Lp[r + 1]; ++p) {
        const int q = Li[p];
        const int b = pos[static_cast<size_t>(q)];
        if (b < 0) continue;
        const double zqr = z.values[static_cast<size_t>(p)];
        zIj[static_cast<size_t>(a)] += zqr * Lx[s + 1 + b];
        if (q != r) zIj[static_cast<size_t>(b)] += zqr * lr;
      }
    }
    double diag = 1.0 / (ljj * ljj);
    for (int a = 0; a < m; ++a) {
      zIj[static_cast<size_t>(a)] = -zIj[static_cast<size_t>(a)] / ljj;
      diag -= Lx[s + 1 + a] * zIj[static_cast<size_t>(a)] / ljj;
      z.values[static_cast<size_t>(s + 1 + a)] = zIj[static_cast<size_t>(a)];
    }
    z.values[static_cast<size_t>(s)] = diag;
    for (int a = 0; a < m; ++a) pos[static_cast<size_t>(Li[s + 1 + a])] = -1;
  }
  cholmod_free_factor(&F, common_.get());
  return z;
}

}  // namespace fieldsense::filter::detail
