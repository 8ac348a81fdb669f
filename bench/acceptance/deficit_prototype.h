// A prototype of the low-rank deficit filter on a time-invariant model:
// the belief is P = P* − U diag(s) Uᵀ, with P* the stationary covariance of
// x⁺ = M⁻¹(x + w), w ~ N(0, w̄ C⁻¹), for M = I + dt C⁻¹ K (C the lumped
// capacities, read off M: C·M is symmetric; K symmetric positive definite).
// Its precision is exactly sparse, Y* = C (M² − I)/w̄, and in partial
// fractions P* = (w̄/2dt) K⁻¹ − (w̄/2) (2C + dt K)⁻¹, so P* is applied and
// its diagonal taken with two factors of one-ring matrices. Then
//   prediction  U ← M⁻¹ U = (C + dt K)⁻¹ C U     (r solves, no fill beyond M's),
//   update      the exact rank-m correction appended, P Cᵀ = P* Cᵀ − U s UᵀCᵀ,
//               then recompressed to at most r columns (thin QR, the r
//               eigenpairs of largest magnitude of the core).
// Exact but for the recompression when the model's noise is w̄ C⁻¹; what a
// time-varying model adds is measured by deficit_study on the AM replay.
// Shared by deficit_study (accuracy against the dense filter) and
// filter_bench (cost per simulated second).
#pragma once

#include <Eigen/Dense>
#include <Eigen/Sparse>

#include <algorithm>
#include <string>
#include <vector>

#include "filter/cholmod_cholesky.h"
#include "fieldsense/error.h"

namespace fieldsense::acceptance {

class DeficitPrototype {
 public:
  using SpMat = Eigen::SparseMatrix<double>;

  /// M: the step matrix (its pattern symmetric, C·M symmetric for a
  /// diagonal C > 0, connected); W: the model's per-step noise (the
  /// reference's w̄ is the median of W_i C_i); rank: the deficit's
  /// columns kept after an update.
  DeficitPrototype(const SpMat& M, const Eigen::VectorXd& W, double dt, int rank) : rank_(rank), dt_(dt) {
    const int n = static_cast<int>(M.rows());
    C_ = capacities(M);
    std::vector<double> wc(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) wc[static_cast<size_t>(i)] = W[i] * C_[i];
    std::nth_element(wc.begin(), wc.begin() + n / 2, wc.end());
    w_ = wc[static_cast<size_t>(n / 2)];
    const SpMat Cd = diagonal(C_);
    const SpMat B = SpMat(Cd * M).triangularView<Eigen::Lower>();  // C + dt K
    const SpMat K = SpMat((B - Cd) / dt).triangularView<Eigen::Lower>();
    const SpMat G = SpMat(B + Cd).triangularView<Eigen::Lower>();  // 2C + dt K
    step_.factorize(B, "the deficit prototype's step C + dt K");
    k_.factorize(K, "the deficit prototype's conductance K");
    g_.factorize(G, "the deficit prototype's 2C + dt K");
    stationary_var_ = (w_ / (2 * dt)) * selected_diagonal(k_) - (w_ / 2) * selected_diagonal(g_);
    U_.resize(n, 0);
    s_.resize(0);
    x_ = Eigen::VectorXd::Zero(n);
    Wstar_ = w_ * C_.cwiseInverse();
  }

  int size() const { return static_cast<int>(C_.size()); }
  int columns() const { return static_cast<int>(U_.cols()); }
  /// The reference's noise w̄ C⁻¹ (the prototype is exact for it).
  const Eigen::VectorXd& reference_noise() const { return Wstar_; }
  const Eigen::VectorXd& mean() const { return x_; }
  void set_mean(const Eigen::VectorXd& x) { x_ = x; }

  /// P* B: two solves.
  Eigen::MatrixXd apply_stationary(const Eigen::MatrixXd& B) const {
    return (w_ / (2 * dt_)) * k_.solve(B) - (w_ / 2) * g_.solve(B);
  }
  /// One step: the deficit's columns and the mean through M⁻¹ (b: the
  /// known input, M x⁺ = x + b).
  void predict(const Eigen::VectorXd& b) {
    Eigen::MatrixXd X(size(), columns() + 1);
    X.leftCols(columns()) = C_.asDiagonal() * U_;
    X.col(columns()) = C_.cwiseProduct(x_ + b);
    X = step_.solve(X);
    U_ = X.leftCols(columns());
    x_ = X.col(columns());
  }
  /// Exact update with the observed points (rows of the identity), noise
  /// variance V each, then recompression to `rank` columns.
  void update(const std::vector<int>& observed, double V, const Eigen::VectorXd& z) {
    const int n = size(), m = static_cast<int>(observed.size());
    Eigen::MatrixXd E = Eigen::MatrixXd::Zero(n, m);
    for (int a = 0; a < m; ++a) E(observed[static_cast<size_t>(a)], a) = 1;
    Eigen::MatrixXd F = apply_stationary(E);  // P* Cᵀ
    Eigen::MatrixXd Uo(m, columns());
    for (int a = 0; a < m; ++a) Uo.row(a) = U_.row(observed[static_cast<size_t>(a)]);
    F.noalias() -= U_ * (s_.asDiagonal() * Uo.transpose());  // P Cᵀ
    Eigen::MatrixXd S(m, m);
    for (int a = 0; a < m; ++a) S.row(a) = F.row(observed[static_cast<size_t>(a)]);
    S = 0.5 * (S + S.transpose()).eval();
    S.diagonal().array() += V;
    const Eigen::LLT<Eigen::MatrixXd> llt(S);
    if (llt.info() != Eigen::Success) throw NumericalError("deficit prototype: the innovation covariance is not positive definite");
    Eigen::VectorXd innov(m);
    for (int a = 0; a < m; ++a) innov[a] = z[a] - x_[observed[static_cast<size_t>(a)]];
    x_ += F * llt.solve(innov);
    // D + F S⁻¹ Fᵀ = [U L⁻ᵀ-scaled F] with F L⁻ᵀ (S = L Lᵀ).
    const Eigen::MatrixXd Fl = llt.matrixL().solve(F.transpose()).transpose();
    Eigen::MatrixXd A(n, columns() + m);
    A << U_, Fl;
    Eigen::VectorXd d(columns() + m);
    d << s_, Eigen::VectorXd::Ones(m);
    recompress(A, d);
  }
  /// diag P.
  Eigen::VectorXd variances() const {
    return stationary_var_ - (U_.array().square().matrix() * s_);
  }
  /// The whole P (small n: the study).
  Eigen::MatrixXd covariance() const {
    return apply_stationary(Eigen::MatrixXd::Identity(size(), size())) - U_ * s_.asDiagonal() * U_.transpose();
  }

 private:
  int rank_;
  double dt_, w_ = 0;
  Eigen::VectorXd C_, Wstar_, stationary_var_, x_, s_;
  Eigen::MatrixXd U_;
  filter::detail::SparseCholesky step_, k_, g_;

  static SpMat diagonal(const Eigen::VectorXd& v) {
    SpMat D(v.size(), v.size());
    D.reserve(Eigen::VectorXi::Constant(v.size(), 1));
    for (Eigen::Index i = 0; i < v.size(); ++i) D.insert(i, i) = v[i];
    return D;
  }
  // C with C_i M_ij = C_j M_ji, C_0 = 1 (M connected).
  static Eigen::VectorXd capacities(const SpMat& M) {
    const int n = static_cast<int>(M.rows());
    const SpMat Mt = M.transpose();
    Eigen::VectorXd C = Eigen::VectorXd::Constant(n, -1);
    std::vector<int> stack{0};
    C[0] = 1;
    while (!stack.empty()) {
      const int j = stack.back();
      stack.pop_back();
      // Column j of M holds M_ij; column j of Mᵀ holds M_ji.
      for (SpMat::InnerIterator a(M, j), b(Mt, j); a && b; ++a, ++b) {
        if (a.row() != b.row()) throw InputError("deficit prototype: M's pattern is not symmetric");
        const int i = static_cast<int>(a.row());
        if (i == j || C[i] > 0) continue;
        C[i] = C[j] * b.value() / a.value();  // C_i M_ij = C_j M_ji
        stack.push_back(i);
      }
    }
    if (C.minCoeff() <= 0) throw InputError("deficit prototype: M is not connected");
    return C;
  }
  static Eigen::VectorXd selected_diagonal(const filter::detail::SparseCholesky& f) {
    const filter::detail::SelectedInverse& z = f.selected_inverse();
    Eigen::VectorXd d(f.rows());
    for (int i = 0; i < f.rows(); ++i) d[i] = z.at(i, i);
    return d;
  }
  // U diag(d) Uᵀ with A = Q R: Q (R diag(d) Rᵀ) Qᵀ, the core's r largest |λ|.
  void recompress(const Eigen::MatrixXd& A, const Eigen::VectorXd& d) {
    const Eigen::Index p = A.cols();
    const Eigen::HouseholderQR<Eigen::MatrixXd> qr(A);
    const Eigen::MatrixXd R = qr.matrixQR().topRows(p).triangularView<Eigen::Upper>();
    const Eigen::MatrixXd core = R * d.asDiagonal() * R.transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (core + core.transpose()));
    std::vector<Eigen::Index> order(static_cast<size_t>(p));
    for (Eigen::Index i = 0; i < p; ++i) order[static_cast<size_t>(i)] = i;
    std::sort(order.begin(), order.end(),
              [&](Eigen::Index a, Eigen::Index b) { return std::abs(es.eigenvalues()[a]) > std::abs(es.eigenvalues()[b]); });
    const Eigen::Index keep = std::min<Eigen::Index>(rank_, p);
    Eigen::MatrixXd V(p, keep);
    s_.resize(keep);
    for (Eigen::Index a = 0; a < keep; ++a)
      V.col(a) = es.eigenvectors().col(order[static_cast<size_t>(a)]), s_[a] = es.eigenvalues()[order[static_cast<size_t>(a)]];
    Eigen::MatrixXd QV = Eigen::MatrixXd::Zero(A.rows(), keep);
    QV.topRows(p) = V;
    qr.householderQ().applyThisOnTheLeft(QV);
    U_ = QV;
  }
};

}  // namespace fieldsense::acceptance
