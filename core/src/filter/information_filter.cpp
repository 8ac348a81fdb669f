#include <Eigen/Cholesky>
#include <algorithm>
#include <chrono>
#include <cmath>

#include "cholmod_cholesky.h"
#include "fieldsense/error.h"
#include "fieldsense/filter/filter.h"

namespace fieldsense::filter {
namespace {

using SpMat = Eigen::SparseMatrix<double>;

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The pattern of A as a matrix of ones.
SpMat ones_like(const SpMat& A) {
  SpMat P = A;
  for (int k = 0; k < P.outerSize(); ++k)
    for (SpMat::InnerIterator it(P, k); it; ++it) it.valueRef() = 1.0;
  return P;
}

SpMat identity(int n) {
  SpMat I(n, n);
  I.setIdentity();
  return I;
}

}  // namespace

SpMat ring_pattern(const SpMat& graph, int k) {
  const int n = static_cast<int>(graph.rows());
  SpMat B = ones_like(SpMat(ones_like(graph) + SpMat(ones_like(graph).transpose()) + identity(n)));
  SpMat R = B;
  for (int r = 1; r < k; ++r) R = ones_like(SpMat(R * B));
  R.makeCompressed();
  return R;
}

void InformationFilterOptions::validate() const {
  if (pattern_rings < 1)
    throw InputError("filter.pattern_rings = " + std::to_string(pattern_rings) + ": must be ≥ 1");
  if (padding_rings < 0)
    throw InputError("filter.padding_rings = " + std::to_string(padding_rings) + ": must be ≥ 0");
}

struct InformationFilter::Factor {
  detail::SparseCholesky chol;
};

InformationFilter::InformationFilter(const InformationFilterOptions& options) : options_(options) {
  options_.validate();
  summary_.pattern_rings_used = options_.pattern_rings;
}
InformationFilter::~InformationFilter() = default;
InformationFilter::InformationFilter(InformationFilter&&) noexcept = default;
InformationFilter& InformationFilter::operator=(InformationFilter&&) noexcept = default;

const InformationFilter::Factor& InformationFilter::factor() const {
  if (!factor_) factor_ = std::make_unique<Factor>();
  if (!factor_valid_) {
    factor_->chol.factorize(Y_, "information filter: factorization of Y");
    factor_valid_ = true;
  }
  return *factor_;
}

void InformationFilter::add_variables(const Eigen::VectorXd& mean, const Eigen::VectorXd& variance) {
  const Eigen::Index n = x_.size(), m = mean.size();
  if (variance.size() != m) throw InputError("add_variables: one variance per mean");
  for (Eigen::Index i = 0; i < m; ++i)
    if (!(std::isfinite(variance[i]) && variance[i] > 0) || !std::isfinite(mean[i]))
      throw InputError("add_variables: variable " + std::to_string(i) + " has mean " + std::to_string(mean[i]) +
                       " and variance " + std::to_string(variance[i]) + "; expected finite values, variance > 0");
  x_.conservativeResize(n + m);
  x_.tail(m) = mean;
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(static_cast<size_t>(Y_.nonZeros() + m));
  for (int k = 0; k < Y_.outerSize(); ++k)
    for (SpMat::InnerIterator it(Y_, k); it; ++it) t.emplace_back(static_cast<int>(it.row()), static_cast<int>(it.col()), it.value());
  for (Eigen::Index i = 0; i < m; ++i) t.emplace_back(static_cast<int>(n + i), static_cast<int>(n + i), 1.0 / variance[i]);
  SpMat Y(n + m, n + m);
  Y.setFromTriplets(t.begin(), t.end());
  Y_ = std::move(Y);
  factor_valid_ = false;
}

void InformationFilter::remove_variables(const std::vector<int>& indices) {
  if (indices.empty()) return;
  const int n = size();
  std::vector<int> where(static_cast<size_t>(n), 0);  // ≥ 0: kept position, < 0: −(removed position) − 1
  std::vector<char> drop(static_cast<size_t>(n), 0);
  for (int i : indices) {
    if (i < 0 || i >= n) throw InputError("remove_variables: index " + std::to_string(i) + " outside the state");
    drop[static_cast<size_t>(i)] = 1;
  }
  int nk = 0, nl = 0;
  for (int i = 0; i < n; ++i) where[static_cast<size_t>(i)] = drop[static_cast<size_t>(i)] ? -(++nl) : nk++;
  std::vector<Eigen::Triplet<double>> tk, tl, tlk;
  for (int c = 0; c < n; ++c)
    for (SpMat::InnerIterator it(Y_, c); it; ++it) {
      const int r = static_cast<int>(it.row());
      const int wr = where[static_cast<size_t>(r)], wc = where[static_cast<size_t>(c)];
      if (wr >= 0 && wc >= 0) tk.emplace_back(wr, wc, it.value());
      else if (wr < 0 && wc < 0) tl.emplace_back(-wr - 1, -wc - 1, it.value());
      else if (wr < 0) tlk.emplace_back(-wr - 1, wc, it.value());
    }
  SpMat Ykk(nk, nk), Yll(nl, nl), Ylk(nl, nk);
  Ykk.setFromTriplets(tk.begin(), tk.end());
  Yll.setFromTriplets(tl.begin(), tl.end());
  Ylk.setFromTriplets(tlk.begin(), tlk.end());
  // Exact marginal precision Ykk − Ykl Yll⁻¹ Ylk; its fill couples the kept
  // points bordering the removed set densely, so it is kept on Ykk's
  // pattern only (docs/filter.md).
  std::vector<int> border;
  for (int c = 0; c < nk; ++c)
    if (Ylk.col(c).nonZeros() > 0) border.push_back(c);
  if (!border.empty()) {
    detail::SparseCholesky chol;
    chol.factorize(Yll, "information filter: marginalization (factor of the removed block)");
    Eigen::MatrixXd B(nl, static_cast<Eigen::Index>(border.size()));
    for (size_t b = 0; b < border.size(); ++b) B.col(static_cast<Eigen::Index>(b)) = Eigen::VectorXd(Ylk.col(border[b]));
    const Eigen::MatrixXd X = chol.solve(B);
    const Eigen::MatrixXd D = B.transpose() * X;  // Ykl Yll⁻¹ Ylk on the border
    std::vector<int> pos(static_cast<size_t>(nk), -1);
    for (size_t b = 0; b < border.size(); ++b) pos[static_cast<size_t>(border[b])] = static_cast<int>(b);
    for (int c = 0; c < nk; ++c) {
      if (pos[static_cast<size_t>(c)] < 0) continue;
      for (SpMat::InnerIterator it(Ykk, c); it; ++it) {
        const int r = pos[static_cast<size_t>(it.row())];
        if (r >= 0) it.valueRef() -= D(r, pos[static_cast<size_t>(c)]);
      }
    }
  }
  Eigen::VectorXd x(nk);
  for (int i = 0; i < n; ++i)
    if (where[static_cast<size_t>(i)] >= 0) x[where[static_cast<size_t>(i)]] = x_[i];
  x_ = std::move(x);
  Y_ = std::move(Ykk);
  Y_.makeCompressed();
  factor_valid_ = false;
}

void InformationFilter::predict(const SpMat& M, const Eigen::VectorXd& W, const Eigen::VectorXd& mean) {
  const auto t0 = std::chrono::steady_clock::now();
  const int n = size();
  if (M.rows() != n || M.cols() != n || W.size() != n || mean.size() != n)
    throw InputError("predict: M, W and the mean must match the state size " + std::to_string(n));
  if (!(W.array() > 0).all()) throw InputError("predict: process noise W must be > 0 for the information prediction");
  if (options_.prediction == SparsePrediction::kMaxDet) predict_maxdet(M, W);
  else predict_truncate(M, W);
  factor_valid_ = false;
  x_ = mean;
  summary_.size = n;
  summary_.information_nonzeros = static_cast<long>(Y_.nonZeros());
  summary_.predict_seconds = seconds_since(t0);
}

namespace {

// Maximum-determinant completion on a chordal pattern (Dempster's covariance
// selection; the closed form for chordal patterns, e.g. Vandenberghe &
// Andersen, "Chordal Graphs and Semidefinite Optimization", §10): given the
// entries of a covariance Q on the pattern F of a Cholesky factor (columns
// in elimination order, rows below the diagonal I_j), the inverse of the
// completion with the largest determinant is
//   Y = Σ_j d_j v_j v_jᵀ,  v_j = e_j − Σ_{i∈I_j} u_i e_i,
//   Q_II u = Q_Ij,  d_j = 1 / (Q_jj − Q_jI u),
// supported on F, positive definite whenever every Q_{jI,jI} is, and with
// (Y⁻¹)_ij = Q_ij on F: the sparse Gaussian closest to Q in KL divergence.
template <typename Lookup>
SpMat maxdet_inverse(const detail::SelectedInverse& F, const Lookup& q, const std::string& what) {
  const int n = static_cast<int>(F.perm.size());
  // Q on F once, aligned with F's (permuted, lower) storage: nnz(F) lookups
  // instead of Σ |I_j|² inside the columns.
  std::vector<double> QF(F.rowind.size());
#pragma omp parallel for schedule(dynamic, 64)
  for (int j = 0; j < n; ++j)
    for (int p = F.colptr[static_cast<size_t>(j)]; p < F.colptr[static_cast<size_t>(j) + 1]; ++p)
      QF[static_cast<size_t>(p)] = q(F.perm[static_cast<size_t>(F.rowind[static_cast<size_t>(p)])], F.perm[static_cast<size_t>(j)]);
  std::vector<std::vector<Eigen::Triplet<double>>> cols(static_cast<size_t>(n));
  Eigen::VectorXd d(n);
  bool failed = false;
  int failed_col = -1;
#pragma omp parallel
  {
    std::vector<int> pos(static_cast<size_t>(n), -1);  // row → position in I (per thread)
#pragma omp for schedule(dynamic, 16)
    for (int j = 0; j < n; ++j) {
      const int s = F.colptr[static_cast<size_t>(j)] + 1, e = F.colptr[static_cast<size_t>(j) + 1];
      const int m = e - s;
      const int oj = F.perm[static_cast<size_t>(j)];
      Eigen::MatrixXd QII(m, m);
      Eigen::VectorXd QIj(m);
      for (int a = 0; a < m; ++a) pos[static_cast<size_t>(F.rowind[static_cast<size_t>(s + a)])] = a;
      for (int a = 0; a < m; ++a) {
        QIj[a] = QF[static_cast<size_t>(s + a)];
        // Column I[a] of F holds every I[b] ≥ I[a] (the rows of a column
        // form a clique of the chordal pattern).
        const int r = F.rowind[static_cast<size_t>(s + a)];
        for (int p = F.colptr[static_cast<size_t>(r)]; p < F.colptr[static_cast<size_t>(r) + 1]; ++p) {
          const int b = pos[static_cast<size_t>(F.rowind[static_cast<size_t>(p)])];
          if (b >= 0) QII(a, b) = QII(b, a) = QF[static_cast<size_t>(p)];
        }
      }
      for (int a = 0; a < m; ++a) pos[static_cast<size_t>(F.rowind[static_cast<size_t>(s + a)])] = -1;
      Eigen::VectorXd u;
      double schur = QF[static_cast<size_t>(s - 1)];
      bool ok = true;
      if (m > 0) {
        const Eigen::LLT<Eigen::MatrixXd> llt(QII);
        ok = llt.info() == Eigen::Success;
        if (ok) {
          u = llt.solve(QIj);
          schur -= QIj.dot(u);
        }
      }
      if (!ok || !(schur > 0)) {
#pragma omp critical
        failed = true, failed_col = j;
        continue;
      }
      d[j] = 1.0 / schur;
      auto& c = cols[static_cast<size_t>(j)];
      c.emplace_back(oj, j, 1.0);
      for (int a = 0; a < m; ++a) c.emplace_back(F.perm[static_cast<size_t>(F.rowind[static_cast<size_t>(s + a)])], j, -u[a]);
    }
  }
  if (failed)
    throw NumericalError(what + ": the covariance block of column " + std::to_string(failed_col) +
                         " is not positive definite (max-det completion)");
  std::vector<Eigen::Triplet<double>> t;
  for (const auto& c : cols) t.insert(t.end(), c.begin(), c.end());
  SpMat V(n, n);
  V.setFromTriplets(t.begin(), t.end());
  SpMat Y = V * d.asDiagonal() * SpMat(V.transpose());
  Y.makeCompressed();
  return Y;
}

// A matrix with A's values on pattern(A) ∪ pattern(P) (explicit zeros elsewhere).
SpMat padded(const SpMat& A, const SpMat& P) {
  SpMat B = A + 0.0 * P;
  B.makeCompressed();
  return B;
}

}  // namespace

void InformationFilter::predict_maxdet(const SpMat& M, const Eigen::VectorXd& W) {
  const int n = size();
  // The chordal pattern F: the filled pattern of the k-ring of the model graph.
  const SpMat Pk = ring_pattern(M, options_.pattern_rings);
  detail::SparseCholesky pattern_chol;
  {
    SpMat A = Pk;  // a diagonally dominant matrix on the k-ring: only its factor's pattern matters
    for (int c = 0; c < n; ++c)
      for (SpMat::InnerIterator it(A, c); it; ++it) it.valueRef() = it.row() == c ? 2.0 * Pk.col(c).nonZeros() : -1.0;
    pattern_chol.factorize(A, "information filter predict: chordal pattern");
  }
  const detail::SelectedInverse F = pattern_chol.selected_inverse();  // its pattern and ordering
  SpMat Fpattern(n, n);
  {
    std::vector<Eigen::Triplet<double>> t;
    for (int j = 0; j < n; ++j)
      for (int p = F.colptr[static_cast<size_t>(j)]; p < F.colptr[static_cast<size_t>(j) + 1]; ++p) {
        const int a = F.perm[static_cast<size_t>(F.rowind[static_cast<size_t>(p)])], b = F.perm[static_cast<size_t>(j)];
        t.emplace_back(a, b, 1.0);
        if (a != b) t.emplace_back(b, a, 1.0);
      }
    Fpattern.setFromTriplets(t.begin(), t.end());
  }
  // 1. P on F, exactly, from the current Y (selected inversion).
  if (!factor_) factor_ = std::make_unique<Factor>();
  factor_->chol.factorize(padded(Y_, Fpattern), "information filter predict: factorization of Y");
  const detail::SelectedInverse Py = factor_->chol.selected_inverse();
  // 2. Ŝ ≈ (P + W)⁻¹: the max-det completion of P + W on F.
  const SpMat S = maxdet_inverse(
      F, [&](int i, int j) { return Py.at(i, j) + (i == j ? W[i] : 0.0); }, "information filter predict (P + W)");
  // 3. The exact prediction of that Gaussian: Mᵀ Ŝ M (F widened by two rings).
  const SpMat Yb = padded(SpMat(SpMat(M.transpose()) * (S * M)), Fpattern);
  factor_->chol.factorize(Yb, "information filter predict: factorization of Mᵀ S M");
  summary_.factor_flops = factor_->chol.flops();
  const detail::SelectedInverse Pb = factor_->chol.selected_inverse();
  summary_.factor_nonzeros = static_cast<long>(Pb.values.size());
  // 4. Back to F: the max-det completion of the predicted covariance on F.
  Y_ = maxdet_inverse(F, [&](int i, int j) { return Pb.at(i, j); }, "information filter predict (P⁻)");
}

void InformationFilter::predict_truncate(const SpMat& M, const Eigen::VectorXd& W) {
  const int n = size();
  const int k = options_.pattern_rings, pad = options_.padding_rings;
  const SpMat Pk = ring_pattern(M, k);
  const SpMat Ppad = pad > 0 ? ring_pattern(M, k + pad) : Pk;
  const Eigen::VectorXd Winv = W.cwiseInverse();
  // A = Y + W⁻¹ on the padded pattern (explicit zeros kept for the analysis).
  SpMat A = Y_ + SpMat(Winv.asDiagonal()) + 0.0 * Ppad;
  A.makeCompressed();
  if (!factor_) factor_ = std::make_unique<Factor>();
  factor_->chol.factorize(A, "information filter predict: factorization of Y + W⁻¹");
  summary_.factor_flops = factor_->chol.flops();
  const detail::SelectedInverse Z = factor_->chol.selected_inverse();
  summary_.factor_nonzeros = static_cast<long>(Z.values.size());
  // S = W⁻¹ − W⁻¹ Z W⁻¹ on the padded pattern (Woodbury).
  SpMat S = Ppad;
  for (int c = 0; c < n; ++c)
    for (SpMat::InnerIterator it(S, c); it; ++it) {
      const int r = static_cast<int>(it.row());
      const double z = Z.at(r, c);
      FIELDSENSE_DEMAND(std::isfinite(z));
      it.valueRef() = (r == c ? Winv[r] : 0.0) - Winv[r] * z * Winv[c];
    }
  // Y⁻ = Mᵀ S M, exact on the k-ring, truncated there.
  SpMat Yfull = SpMat(M.transpose()) * (S * M);
  SpMat Ynew = Yfull.cwiseProduct(Pk);
  if (options_.compensate) {
    // Conservative truncation: the dropped entries E (beyond the k-ring) are
    // replaced by diag(Σ_j |E_ij|), so that Y_exact − Y_new = E + R ⪰ 0
    // (diagonally dominant): less information than exact, never more.
    Eigen::VectorXd r = Eigen::VectorXd::Zero(n);
    const SpMat E = Yfull - Ynew;
    for (int c = 0; c < n; ++c)
      for (SpMat::InnerIterator it(E, c); it; ++it)
        if (it.row() != c) r[c] += std::abs(it.value());
    Ynew -= SpMat(r.asDiagonal());
  }
  Y_ = 0.5 * (Ynew + SpMat(Ynew.transpose()));
  Y_.makeCompressed();
}

void InformationFilter::update(const SpMat& C, const Eigen::VectorXd& V, const Eigen::VectorXd& z) {
  const auto t0 = std::chrono::steady_clock::now();
  check_measurement(C, V, z, size());
  if (C.rows() == 0) return;
  const SpMat CtVinv = SpMat(C.transpose()) * SpMat(V.cwiseInverse().asDiagonal());
  Y_ = Y_ + CtVinv * C;
  Y_.makeCompressed();
  factor_valid_ = false;
  const Eigen::VectorXd innovation = z - C * x_;
  x_ += factor().chol.solve(Eigen::VectorXd(CtVinv * innovation));
  summary_.update_seconds = seconds_since(t0);
}

Eigen::VectorXd InformationFilter::marginal_variances() const {
  const detail::SelectedInverse Z = factor().chol.selected_inverse();
  Eigen::VectorXd d(size());
  for (int i = 0; i < size(); ++i) d[i] = Z.at(i, i);
  return d;
}

Eigen::MatrixXd InformationFilter::covariance_block(const std::vector<int>& idx) const {
  Eigen::MatrixXd E = Eigen::MatrixXd::Zero(size(), static_cast<Eigen::Index>(idx.size()));
  for (size_t a = 0; a < idx.size(); ++a) E(idx[a], static_cast<Eigen::Index>(a)) = 1.0;
  const Eigen::MatrixXd X = factor().chol.solve(E);
  Eigen::MatrixXd B(static_cast<Eigen::Index>(idx.size()), static_cast<Eigen::Index>(idx.size()));
  for (size_t a = 0; a < idx.size(); ++a) B.row(static_cast<Eigen::Index>(a)) = X.row(idx[a]);
  return 0.5 * (B + B.transpose());
}

double InformationFilter::log_det_information() const { return factor().chol.log_det(); }

double InformationFilter::nees(const Eigen::VectorXd& x_true) const {
  const Eigen::VectorXd e = x_true - x_;
  return e.dot(Y_ * e);
}

}  // namespace fieldsense::filter
