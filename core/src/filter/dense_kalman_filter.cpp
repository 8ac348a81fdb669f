#include <Eigen/Cholesky>
#include <Eigen/SparseLU>
#include <algorithm>
#include <cmath>

#include "block_tridiagonal_lu.h"
#include "dense_blas.h"
#include "fieldsense/error.h"
#include "fieldsense/filter/dense_kalman_filter.h"

namespace fieldsense::filter {
namespace {

// B(a, b) = A(p[a], p[b]), column by column (each a gather within one
// column of A, which stays in cache). B is sized n × n by the caller.
void permute_into(const Eigen::MatrixXd& A, const std::vector<int>& p, Eigen::MatrixXd& B) {
  const auto n = static_cast<Eigen::Index>(p.size());
#pragma omp parallel for schedule(static)
  for (Eigen::Index b = 0; b < n; ++b) {
    const double* src = A.col(p[static_cast<size_t>(b)]).data();
    double* dst = B.col(b).data();
    for (Eigen::Index a = 0; a < n; ++a) dst[a] = src[p[static_cast<size_t>(a)]];
  }
}

// A ← (A + Aᵀ) / 2 in place, in tiles that stay in cache.
void symmetrize(Eigen::MatrixXd& A) {
  constexpr Eigen::Index kTile = 64;
  const Eigen::Index n = A.rows(), tiles = (n + kTile - 1) / kTile;
#pragma omp parallel for schedule(dynamic)
  for (Eigen::Index I = 0; I < tiles; ++I)
    for (Eigen::Index J = 0; J <= I; ++J)
      for (Eigen::Index b = J * kTile; b < std::min(n, (J + 1) * kTile); ++b)
        for (Eigen::Index a = std::max(b + 1, I * kTile); a < std::min(n, (I + 1) * kTile); ++a) {
          const double v = 0.5 * (A(a, b) + A(b, a));
          A(a, b) = v;
          A(b, a) = v;
        }
}

}  // namespace

Eigen::MatrixXd DenseKalmanFilter::covariance_times(const Eigen::MatrixXd& R) const {
  if (R.rows() != size()) throw InputError("covariance_times: R has " + std::to_string(R.rows()) + " rows, the state " + std::to_string(size()));
  return P_ * R;
}

void DenseKalmanFilter::shift_mean(const Eigen::VectorXd& delta) {
  if (delta.size() != size()) throw InputError("shift_mean: delta has " + std::to_string(delta.size()) + " entries, the state " + std::to_string(size()));
  x_ += delta;
}

void DenseKalmanFilter::restore(const Eigen::VectorXd& mean, const Eigen::MatrixXd& P) {
  if (P.rows() != mean.size() || P.cols() != mean.size())
    throw InputError("DenseKalmanFilter::restore: P is " + std::to_string(P.rows()) + " × " + std::to_string(P.cols()) +
                     ", the mean has " + std::to_string(mean.size()) + " entries");
  if (!mean.allFinite() || !P.allFinite()) throw InputError("DenseKalmanFilter::restore: the mean or P is not finite");
  x_ = mean;
  P_ = P;
}

FilterState DenseKalmanFilter::checkpoint() const {
  FilterState s;
  s.kind = "dense";
  s.mean = x_;
  s.covariance = P_;
  return s;
}

void DenseKalmanFilter::restore(const FilterState& state) {
  if (state.kind != "dense") throw InputError("DenseKalmanFilter::restore: the state is of a " + state.kind + " filter");
  restore(state.mean, state.covariance);
}


void DenseKalmanFilter::reset_variables(const std::vector<int>& indices, const Eigen::VectorXd& mean, const Eigen::VectorXd& variance) {
  check_reset(indices, mean, variance, size());
  for (size_t a = 0; a < indices.size(); ++a) {
    const int i = indices[a];
    P_.row(i).setZero();
    P_.col(i).setZero();
    P_(i, i) = variance[static_cast<Eigen::Index>(a)];
    x_[i] = mean[static_cast<Eigen::Index>(a)];
  }
}

void DenseKalmanFilter::add_variables(const Eigen::VectorXd& mean, const Eigen::VectorXd& variance) {
  const Eigen::Index n = x_.size(), m = mean.size();
  if (variance.size() != m || !(variance.array() > 0).all())
    throw InputError("add_variables: variances must be > 0, one per mean");
  x_.conservativeResize(n + m);
  x_.tail(m) = mean;
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(n + m, n + m);
  P.topLeftCorner(n, n) = P_;
  P.bottomRightCorner(m, m) = variance.asDiagonal();
  P_ = std::move(P);
}

void DenseKalmanFilter::remove_variables(const std::vector<int>& indices) {
  if (indices.empty()) return;
  const std::vector<int> keep = kept_entries(indices, size());
  // The marginal of a Gaussian: the kept rows and columns of P.
  Eigen::VectorXd x(static_cast<Eigen::Index>(keep.size()));
  Eigen::MatrixXd P(x.size(), x.size());
  for (size_t a = 0; a < keep.size(); ++a) {
    x[static_cast<Eigen::Index>(a)] = x_[keep[a]];
    for (size_t b = 0; b < keep.size(); ++b) P(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(b)) = P_(keep[a], keep[b]);
  }
  x_ = std::move(x);
  P_ = std::move(P);
}

DenseKalmanFilter::StepFactor DenseKalmanFilter::step_factor() const {
  if (!step_ || !step_->valid()) return {};
  return {step_->blocks(), step_->largest_block(), 2 * step_->solve_flops(size())};
}

void DenseKalmanFilter::predict(const Eigen::SparseMatrix<double>& M, const Eigen::VectorXd& W, const Eigen::VectorXd& mean) {
  if (M.rows() != size() || M.cols() != size() || W.size() != size() || mean.size() != size())
    throw InputError("predict: M, W and the mean must match the state size " + std::to_string(size()));
  if (!step_ || !step_->is_of(M)) {
    auto lu = std::make_shared<detail::BlockTridiagonalLu>();
    lu->factor(M);
    step_ = std::move(lu);
  }
  if (step_->valid()) {
    // P̃ = T⁻¹ (T⁻¹ Q̃)ᵀ in the factor's order (Q̃ = Π (P + W) Πᵀ), then back.
    const std::vector<int>& order = step_->order();
    // In a buffer kept between predictions: a fresh n × n allocation costs
    // its page faults every step (as much as a solve at n = 4k).
    Eigen::MatrixXd& Q = work_.buffer;
    Q.resize(size(), size());
    permute_into(P_, order, Q);
    for (int a = 0; a < size(); ++a) Q(a, a) += W[order[static_cast<size_t>(a)]];
    step_->solve_in_place(Q);
    Q.transposeInPlace();
    step_->solve_in_place(Q);
    symmetrize(Q);
    std::vector<int> back(order.size());
    for (size_t a = 0; a < order.size(); ++a) back[static_cast<size_t>(order[a])] = static_cast<int>(a);
    permute_into(Q, back, P_);
  } else {
    Eigen::SparseLU<Eigen::SparseMatrix<double>> lu(M);
    if (lu.info() != Eigen::Success) throw NumericalError("dense filter predict: LU of M failed");
    Eigen::MatrixXd PW = P_;
    PW.diagonal() += W;
    const Eigen::MatrixXd X = lu.solve(PW);                      // M⁻¹ (P + W)
    Eigen::MatrixXd P = lu.solve(Eigen::MatrixXd(X.transpose()));  // M⁻¹ (M⁻¹ (P + W))ᵀ
    P_ = 0.5 * (P + P.transpose());
  }
  x_ = mean;
}

void DenseKalmanFilter::update(const Eigen::SparseMatrix<double>& C, const Eigen::VectorXd& V, const Eigen::VectorXd& z) {
  check_measurement(C, V, z, size());
  if (C.rows() == 0) return;
  // One Cholesky of the m × m innovation covariance S = C P Cᵀ + V and one
  // rank-m symmetric downdate: with B = P Cᵀ L⁻ᵀ (S = L Lᵀ) the optimal
  // gain's covariance is P − B Bᵀ, which is the Joseph form (paper Eq. 7)
  // in exact arithmetic at O(n² m) instead of O(n³); formed on the lower
  // triangle (SYRK) and mirrored, so it is symmetric exactly.
  const Eigen::SparseMatrix<double> Ct = C.transpose();
  const Eigen::MatrixXd PCt = P_ * Ct;  // n × m
  Eigen::MatrixXd S = C * PCt;
  S.diagonal() += V;
  S = 0.5 * (S + S.transpose()).eval();
  const Eigen::LLT<Eigen::MatrixXd> llt(S);
  if (llt.info() != Eigen::Success) throw NumericalError("dense filter update: innovation covariance not positive definite");
  // Bᵀ = L⁻¹ (P Cᵀ)ᵀ (TRSM)
  const Eigen::MatrixXd L = llt.matrixL();
  Eigen::MatrixXd Bt = PCt.transpose();
  detail::blas::trsm_lower('L', 'N', 1.0, L, Bt);
  const Eigen::VectorXd w = llt.matrixL().solve(z - C * x_);  // L⁻¹ (z − C x̂)
  x_.noalias() += Bt.transpose() * w;                          // x̂ + P Cᵀ S⁻¹ (z − C x̂)
  detail::blas::syrk_lower_transposed(-1.0, Bt, 1.0, P_);      // P − B Bᵀ, lower triangle
  P_.triangularView<Eigen::StrictlyUpper>() = P_.transpose();
}

Eigen::MatrixXd DenseKalmanFilter::covariance_block(const std::vector<int>& idx) const {
  Eigen::MatrixXd B(static_cast<Eigen::Index>(idx.size()), static_cast<Eigen::Index>(idx.size()));
  for (size_t a = 0; a < idx.size(); ++a)
    for (size_t b = 0; b < idx.size(); ++b) B(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(b)) = P_(idx[a], idx[b]);
  return B;
}

Eigen::MatrixXd DenseKalmanFilter::cross_covariance(const std::vector<int>& rows, const std::vector<int>& cols) const {
  check_indices(rows, size(), "cross_covariance");
  check_indices(cols, size(), "cross_covariance");
  return P_(rows, cols);
}

double DenseKalmanFilter::log_det_information() const {
  const Eigen::LLT<Eigen::MatrixXd> llt(P_);
  if (llt.info() != Eigen::Success) throw NumericalError("dense filter: covariance not positive definite");
  return -2.0 * llt.matrixL().toDenseMatrix().diagonal().array().log().sum();
}

double DenseKalmanFilter::nees(const Eigen::VectorXd& x_true) const {
  const std::vector<int> known = known_entries(x_true, size());
  if (static_cast<int>(known.size()) == size()) {
    const Eigen::VectorXd e = x_true - x_;
    return e.dot(P_.llt().solve(e));
  }
  // The marginal of the known entries: their block of P.
  const Eigen::VectorXd e = x_true(known) - x_(known);
  const Eigen::MatrixXd Pk = P_(known, known);
  return e.dot(Pk.llt().solve(e));
}

}  // namespace fieldsense::filter
