#include <Eigen/Cholesky>
#include <Eigen/SparseLU>
#include <algorithm>
#include <cmath>

#include "fieldsense/error.h"
#include "fieldsense/filter/filter.h"

namespace fieldsense::filter {

double normal_quantile(double p) {
  if (!(p > 0 && p < 1)) throw InputError("normal_quantile: p = " + std::to_string(p) + " must be in (0, 1)");
  static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02, -2.759285104469687e+02,
                             1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
  static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                             6.680131188771972e+01,  -1.328068155288572e+01};
  static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                             -2.549732539343734e+00, 4.374664141464968e+00,  2.938163982698783e+00};
  static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00, 3.754408661907416e+00};
  const double pl = 0.02425;
  double x;
  if (p < pl) {
    const double q = std::sqrt(-2 * std::log(p));
    x = (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) / ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  } else if (p <= 1 - pl) {
    const double q = p - 0.5, r = q * q;
    x = (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
        (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
  } else {
    const double q = std::sqrt(-2 * std::log(1 - p));
    x = -(((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) / ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  }
  // One Halley step on Φ(x) − p.
  const double e = 0.5 * std::erfc(-x / std::sqrt(2.0)) - p;
  const double u = e * std::sqrt(2 * M_PI) * std::exp(x * x / 2);
  return x - u / (1 + x * u / 2);
}

double chi_squared_quantile(int dof, double p) {
  if (dof < 1) throw InputError("chi_squared_quantile: dof = " + std::to_string(dof) + " must be ≥ 1");
  const double k = dof, z = normal_quantile(p), h = 2.0 / (9.0 * k);
  const double t = std::max(0.0, 1 - h + z * std::sqrt(h));  // the approximation's lower tail goes below 0 for dof ≤ 2
  return k * t * t * t;
}

void check_measurement(const Eigen::SparseMatrix<double>& C, const Eigen::VectorXd& V, const Eigen::VectorXd& z, int n) {
  if (C.cols() != n)
    throw InputError("measurement: C has " + std::to_string(C.cols()) + " columns, the state " + std::to_string(n));
  if (C.rows() != z.size() || C.rows() != V.size())
    throw InputError("measurement: C has " + std::to_string(C.rows()) + " rows, z " + std::to_string(z.size()) + ", V " +
                     std::to_string(V.size()));
  for (Eigen::Index i = 0; i < z.size(); ++i) {
    if (!std::isfinite(z[i]))
      throw InputError("measurement " + std::to_string(i) + ": z = " + std::to_string(z[i]) + " is not finite");
    if (!(std::isfinite(V[i]) && V[i] > 0))
      throw InputError("measurement " + std::to_string(i) + ": variance V = " + std::to_string(V[i]) +
                       " must be finite and > 0");
  }
}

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

namespace {
// A snapshot that is a copy of the whole filter.
class CloneSnapshot final : public BeliefSnapshot {
 public:
  explicit CloneSnapshot(std::unique_ptr<Filter> f) : f_(std::move(f)) {}
  const Eigen::VectorXd& mean() const override { return f_->mean(); }
  Eigen::VectorXd marginal_variances() const override { return f_->marginal_variances(); }
  double nees(const Eigen::VectorXd& x_true) const override { return f_->nees(x_true); }

 private:
  std::unique_ptr<Filter> f_;
};
}  // namespace

std::unique_ptr<const BeliefSnapshot> Filter::snapshot() const { return std::make_unique<CloneSnapshot>(clone()); }

std::vector<int> known_entries(const Eigen::VectorXd& x_true, int n) {
  if (x_true.size() != n)
    throw InputError("nees: the true state has " + std::to_string(x_true.size()) + " entries, the state " + std::to_string(n));
  std::vector<int> known;
  known.reserve(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i)
    if (std::isfinite(x_true[i])) known.push_back(i);
  if (known.empty() && n > 0) throw InputError("nees: no entry of the true state is finite");
  return known;
}

void check_reset(const std::vector<int>& indices, const Eigen::VectorXd& mean, const Eigen::VectorXd& variance, int n) {
  if (mean.size() != static_cast<Eigen::Index>(indices.size()) || variance.size() != mean.size())
    throw InputError("reset_variables: " + std::to_string(indices.size()) + " indices, " + std::to_string(mean.size()) + " means, " +
                     std::to_string(variance.size()) + " variances; expected one mean and one variance per index");
  std::vector<char> seen(static_cast<size_t>(std::max(n, 0)), 0);
  for (size_t a = 0; a < indices.size(); ++a) {
    const int i = indices[a];
    const auto ea = static_cast<Eigen::Index>(a);
    if (i < 0 || i >= n)
      throw InputError("reset_variables: index " + std::to_string(i) + " (entry " + std::to_string(a) + ") outside the state of " +
                       std::to_string(n));
    if (seen[static_cast<size_t>(i)]++) throw InputError("reset_variables: index " + std::to_string(i) + " given twice");
    if (!std::isfinite(mean[ea]) || !(std::isfinite(variance[ea]) && variance[ea] > 0))
      throw InputError("reset_variables: variable " + std::to_string(i) + " has mean " + std::to_string(mean[ea]) + " and variance " +
                       std::to_string(variance[ea]) + "; expected finite values, variance > 0");
  }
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
  std::vector<char> drop(static_cast<size_t>(size()), 0);
  for (int i : indices) drop.at(static_cast<size_t>(i)) = 1;
  std::vector<int> keep;
  for (int i = 0; i < size(); ++i)
    if (!drop[static_cast<size_t>(i)]) keep.push_back(i);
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

void DenseKalmanFilter::predict(const Eigen::SparseMatrix<double>& M, const Eigen::VectorXd& W, const Eigen::VectorXd& mean) {
  if (M.rows() != size() || W.size() != size() || mean.size() != size())
    throw InputError("predict: M, W and the mean must match the state size " + std::to_string(size()));
  Eigen::SparseLU<Eigen::SparseMatrix<double>> lu(M);
  if (lu.info() != Eigen::Success) throw NumericalError("dense filter predict: LU of M failed");
  Eigen::MatrixXd PW = P_;
  PW.diagonal() += W;
  const Eigen::MatrixXd X = lu.solve(PW);                      // M⁻¹ (P + W)
  Eigen::MatrixXd P = lu.solve(Eigen::MatrixXd(X.transpose()));  // M⁻¹ (M⁻¹ (P + W))ᵀ
  P_ = 0.5 * (P + P.transpose());
  x_ = mean;
}

void DenseKalmanFilter::update(const Eigen::SparseMatrix<double>& C, const Eigen::VectorXd& V, const Eigen::VectorXd& z) {
  check_measurement(C, V, z, size());
  if (C.rows() == 0) return;
  const Eigen::MatrixXd Cd(C);
  const Eigen::MatrixXd PCt = P_ * Cd.transpose();
  Eigen::MatrixXd Sm = Cd * PCt;
  Sm.diagonal() += V;
  const Eigen::LLT<Eigen::MatrixXd> llt(Sm);
  if (llt.info() != Eigen::Success) throw NumericalError("dense filter update: innovation covariance not positive definite");
  const Eigen::MatrixXd K = llt.solve(PCt.transpose()).transpose();
  // Joseph form (paper Eq. 7).
  Eigen::MatrixXd IKC = -K * Cd;
  IKC.diagonal().array() += 1.0;
  Eigen::MatrixXd P = IKC * P_ * IKC.transpose() + K * V.asDiagonal() * K.transpose();
  P_ = 0.5 * (P + P.transpose());
  x_ += K * (z - Cd * x_);
}

Eigen::MatrixXd DenseKalmanFilter::covariance_block(const std::vector<int>& idx) const {
  Eigen::MatrixXd B(static_cast<Eigen::Index>(idx.size()), static_cast<Eigen::Index>(idx.size()));
  for (size_t a = 0; a < idx.size(); ++a)
    for (size_t b = 0; b < idx.size(); ++b) B(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(b)) = P_(idx[a], idx[b]);
  return B;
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
