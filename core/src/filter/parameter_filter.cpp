#include "fieldsense/filter/parameter_filter.h"

#include <Eigen/Cholesky>
#include <Eigen/IterativeLinearSolvers>
#include <Eigen/LU>
#include <cmath>
#include <string>

#include "fieldsense/error.h"

namespace fieldsense::filter {
namespace {

using SpMat = Eigen::SparseMatrix<double>;

void check_rows(const Eigen::MatrixXd& S, Eigen::Index rows, int p, const char* what) {
  if (S.size() == 0) return;
  if (S.rows() != rows || S.cols() != p)
    throw InputError(std::string("ParameterFilter: ") + what + " is " + std::to_string(S.rows()) + " × " + std::to_string(S.cols()) +
                     ", expected " + std::to_string(rows) + " × " + std::to_string(p));
  if (!S.allFinite()) throw InputError(std::string("ParameterFilter: ") + what + " has a non-finite entry");
}

Eigen::MatrixXd spd_inverse(const Eigen::MatrixXd& A, const char* what) {
  const Eigen::LLT<Eigen::MatrixXd> llt(A);
  if (llt.info() != Eigen::Success) throw NumericalError(std::string("ParameterFilter: ") + what + " is not positive definite");
  return llt.solve(Eigen::MatrixXd::Identity(A.rows(), A.cols()));
}

class ParameterSnapshot final : public BeliefSnapshot {
 public:
  ParameterSnapshot(std::unique_ptr<const BeliefSnapshot> inner, Eigen::MatrixXd U, Eigen::MatrixXd P_theta)
      : inner_(std::move(inner)), U_(std::move(U)), P_theta_(std::move(P_theta)) {}
  const Eigen::VectorXd& mean() const override { return inner_->mean(); }
  Eigen::VectorXd marginal_variances() const override {
    return inner_->marginal_variances() + (U_ * P_theta_).cwiseProduct(U_).rowwise().sum();
  }
  double nees(const Eigen::VectorXd& x_true) const override {
    return augmented_nees([this](const Eigen::VectorXd& x) { return inner_->nees(x); }, x_true, U_, P_theta_);
  }

 private:
  std::unique_ptr<const BeliefSnapshot> inner_;
  Eigen::MatrixXd U_, P_theta_;
};

}  // namespace

double augmented_nees(const std::function<double(const Eigen::VectorXd&)>& inner_nees, const Eigen::VectorXd& x_true,
                      const Eigen::MatrixXd& U, const Eigen::MatrixXd& P_theta) {
  const int p = static_cast<int>(P_theta.rows());
  const double c = inner_nees(x_true);
  if (p == 0) return c;
  // In ξ = ζ / s (s the parameters' standard deviations): f(ξ) = c − 2 bᵀξ + ξᵀ A ξ.
  const Eigen::VectorXd s = P_theta.diagonal().cwiseSqrt();
  const auto f = [&](const Eigen::VectorXd& xi) { return inner_nees(x_true - U * s.cwiseProduct(xi)); };
  Eigen::VectorXd b(p);
  Eigen::MatrixXd A(p, p);
  for (int i = 0; i < p; ++i) {
    const Eigen::VectorXd ei = Eigen::VectorXd::Unit(p, i);
    const double fp = f(ei), fm = f(-ei);
    A(i, i) = 0.5 * (fp + fm) - c;
    b[i] = 0.25 * (fm - fp);
  }
  for (int i = 0; i < p; ++i)
    for (int j = i + 1; j < p; ++j) {
      const double fij = f(Eigen::VectorXd::Unit(p, i) + Eigen::VectorXd::Unit(p, j));
      A(i, j) = A(j, i) = 0.5 * (fij - c + 2 * (b[i] + b[j]) - A(i, i) - A(j, j));
    }
  const Eigen::MatrixXd Pxi = s.cwiseInverse().asDiagonal() * P_theta * s.cwiseInverse().asDiagonal();
  const Eigen::MatrixXd H = A + spd_inverse(Pxi, "Pθ");
  const Eigen::LLT<Eigen::MatrixXd> llt(H);
  if (llt.info() != Eigen::Success) throw NumericalError("augmented_nees: Uᵀ P̄⁻¹ U + Pθ⁻¹ is not positive definite");
  return c - b.dot(llt.solve(b));
}

ParameterFilter::ParameterFilter(std::unique_ptr<Filter> inner, const Eigen::VectorXd& theta, const Eigen::MatrixXd& P_theta)
    : inner_(std::move(inner)), theta_(theta), P_theta_(P_theta) {
  if (!inner_) throw InputError("ParameterFilter: no inner filter");
  const int p = static_cast<int>(theta.size());
  if (P_theta.rows() != p || P_theta.cols() != p)
    throw InputError("ParameterFilter: P_theta is " + std::to_string(P_theta.rows()) + " × " + std::to_string(P_theta.cols()) +
                     " for " + std::to_string(p) + " parameters");
  if (!theta.allFinite() || !P_theta.allFinite()) throw InputError("ParameterFilter: a non-finite parameter mean or covariance");
  if (p > 0) spd_inverse(P_theta, "the parameters' prior covariance");
  U_ = Eigen::MatrixXd::Zero(inner_->size(), p);
}

ParameterFilter::ParameterFilter(const ParameterFilter& o)
    : inner_(o.inner_->clone()), theta_(o.theta_), P_theta_(o.P_theta_), U_(o.U_) {}

void ParameterFilter::add_variables(const Eigen::VectorXd& mean, const Eigen::VectorXd& variance, const Eigen::MatrixXd& S) {
  check_rows(S, mean.size(), num_parameters(), "the entering sensitivity");
  inner_->add_variables(mean, variance);
  const Eigen::Index n0 = U_.rows();
  U_.conservativeResize(n0 + mean.size(), Eigen::NoChange);
  if (S.size() > 0) U_.bottomRows(mean.size()) = S;
  else U_.bottomRows(mean.size()).setZero();
}

void ParameterFilter::add_variables(const Eigen::VectorXd& mean, const Eigen::VectorXd& variance) {
  add_variables(mean, variance, Eigen::MatrixXd());
}

void ParameterFilter::remove_variables(const std::vector<int>& indices) {
  inner_->remove_variables(indices);
  if (indices.empty()) return;
  Eigen::MatrixXd U(U_.rows() - static_cast<Eigen::Index>(indices.size()), U_.cols());
  size_t r = 0;
  Eigen::Index k = 0;
  for (Eigen::Index i = 0; i < U_.rows(); ++i) {
    if (r < indices.size() && indices[r] == i) {
      ++r;
      continue;
    }
    U.row(k++) = U_.row(i);
  }
  U_ = std::move(U);
}

void ParameterFilter::reset_variables(const std::vector<int>& indices, const Eigen::VectorXd& mean, const Eigen::VectorXd& variance,
                                      const Eigen::MatrixXd& S) {
  check_rows(S, static_cast<Eigen::Index>(indices.size()), num_parameters(), "the reset sensitivity");
  inner_->reset_variables(indices, mean, variance);
  for (size_t a = 0; a < indices.size(); ++a) {
    if (S.size() > 0) U_.row(indices[a]) = S.row(static_cast<Eigen::Index>(a));
    else U_.row(indices[a]).setZero();
  }
}

void ParameterFilter::reset_variables(const std::vector<int>& indices, const Eigen::VectorXd& mean, const Eigen::VectorXd& variance) {
  reset_variables(indices, mean, variance, Eigen::MatrixXd());
}

void ParameterFilter::predict(const SpMat& M, const Eigen::VectorXd& W, const Eigen::VectorXd& mean, const Eigen::MatrixXd& B) {
  check_rows(B, size(), num_parameters(), "the input sensitivity B");
  inner_->predict(M, W, mean);
  if (num_parameters() == 0 || U_.rows() == 0) return;
  Eigen::MatrixXd R = U_;
  if (B.size() > 0) R += B;
  if (R.isZero(0)) {
    U_ = R;
    return;
  }
  Eigen::BiCGSTAB<SpMat, Eigen::DiagonalPreconditioner<double>> solver;
  solver.setTolerance(1e-12);
  solver.setMaxIterations(1000);
  solver.compute(M);
  for (int j = 0; j < num_parameters(); ++j) {
    const Eigen::VectorXd u = solver.solveWithGuess(R.col(j), U_.col(j));
    if (solver.info() != Eigen::Success || !u.allFinite())
      throw NumericalError("ParameterFilter::predict: BiCGSTAB on M did not converge (" + std::to_string(solver.iterations()) +
                           " iterations, error " + std::to_string(solver.error()) + ")");
    U_.col(j) = u;
  }
}

void ParameterFilter::predict(const SpMat& M, const Eigen::VectorXd& W, const Eigen::VectorXd& mean) {
  predict(M, W, mean, Eigen::MatrixXd());
}

void ParameterFilter::update(const SpMat& C, const Eigen::VectorXd& V, const Eigen::VectorXd& z) {
  check_measurement(C, V, z, size());
  if (C.rows() == 0) return;
  const int p = num_parameters();
  const Eigen::VectorXd x0 = inner_->mean();
  const Eigen::VectorXd nu = z - C * x0;
  const Eigen::MatrixXd H = C * U_;  // m × p
  if (p > 0 && !inner_->update_is_exact()) {
    update_covariance_form(C, V, z, nu, H);
    return;
  }
  inner_->update(C, V, z);           // x̂ + K̄ν, P̄⁺
  if (p == 0) return;
  const Eigen::VectorXd Vinv = V.cwiseInverse();
  // K̄ = P̄⁺ Cᵀ V⁻¹ (the information form of the gain).
  const Eigen::MatrixXd KH = inner_->covariance_times(SpMat(C.transpose()) * (Vinv.asDiagonal() * H));
  const Eigen::VectorXd Kn = inner_->mean() - x0;
  // S̄⁻¹ applied to ν and H: V⁻¹(· − C K̄ ·).
  const Eigen::VectorXd Sn = Vinv.cwiseProduct(nu - C * Kn);
  const Eigen::MatrixXd SH = Vinv.asDiagonal() * (H - C * KH);
  correct_parameters(H, Sn, SH, KH);
}

// The same correction with S̄ = C P̄ Cᵀ + V formed from the prior
// covariance (before the inner update): K̄H = P̄ Cᵀ S̄⁻¹ H. For an inner
// filter whose update is not the Bayes update of the covariance it reports.
void ParameterFilter::update_covariance_form(const SpMat& C, const Eigen::VectorXd& V, const Eigen::VectorXd& z,
                                             const Eigen::VectorXd& nu, const Eigen::MatrixXd& H) {
  const Eigen::MatrixXd PCt = inner_->covariance_times(Eigen::MatrixXd(C.transpose()));  // n × m
  Eigen::MatrixXd S = C * PCt;
  S.diagonal() += V;
  const Eigen::LLT<Eigen::MatrixXd> llt(0.5 * (S + S.transpose()));
  if (llt.info() != Eigen::Success) throw NumericalError("ParameterFilter: the innovation covariance is not positive definite");
  const Eigen::VectorXd Sn = llt.solve(nu);
  const Eigen::MatrixXd SH = llt.solve(H);
  const Eigen::MatrixXd KH = PCt * SH;
  inner_->update(C, V, z);
  correct_parameters(H, Sn, SH, KH);
}

void ParameterFilter::correct_parameters(const Eigen::MatrixXd& H, const Eigen::VectorXd& Sn, const Eigen::MatrixXd& SH,
                                         const Eigen::MatrixXd& KH) {
  const Eigen::MatrixXd info = spd_inverse(P_theta_, "Pθ") + H.transpose() * SH;
  P_theta_ = spd_inverse(0.5 * (info + info.transpose()), "the parameters' posterior information");
  const Eigen::VectorXd dtheta = P_theta_ * (H.transpose() * Sn);
  theta_ += dtheta;
  U_ -= KH;
  inner_->shift_mean(U_ * dtheta);
}

Eigen::VectorXd ParameterFilter::marginal_variances() const {
  return inner_->marginal_variances() + (U_ * P_theta_).cwiseProduct(U_).rowwise().sum();
}

Eigen::MatrixXd ParameterFilter::covariance_block(const std::vector<int>& indices) const {
  Eigen::MatrixXd B = inner_->covariance_block(indices);
  if (num_parameters() == 0) return B;
  Eigen::MatrixXd Ui(static_cast<Eigen::Index>(indices.size()), U_.cols());
  for (size_t a = 0; a < indices.size(); ++a) Ui.row(static_cast<Eigen::Index>(a)) = U_.row(indices[a]);
  B += Ui * P_theta_ * Ui.transpose();
  return B;
}

Eigen::MatrixXd ParameterFilter::cross_covariance(const std::vector<int>& rows, const std::vector<int>& cols) const {
  Eigen::MatrixXd B = inner_->cross_covariance(rows, cols);
  if (num_parameters() == 0) return B;
  return B + U_(rows, Eigen::all) * P_theta_ * U_(cols, Eigen::all).transpose();
}

double ParameterFilter::log_det_information() const {
  // log det (P̄ + U Pθ Uᵀ)⁻¹ = log det P̄⁻¹ − log det(I + Pθ Uᵀ P̄⁻¹ U); Uᵀ P̄⁻¹ U from the
  // inner NEES at x̂ − U ζ (a quadratic form in ζ).
  const double inner = inner_->log_det_information();
  const int p = num_parameters();
  if (p == 0 || size() == 0) return inner;
  const Eigen::VectorXd& x = inner_->mean();
  Eigen::MatrixXd A(p, p);
  for (int i = 0; i < p; ++i) A(i, i) = inner_->nees(x + U_.col(i));
  for (int i = 0; i < p; ++i)
    for (int j = i + 1; j < p; ++j) A(i, j) = A(j, i) = 0.5 * (inner_->nees(x + U_.col(i) + U_.col(j)) - A(i, i) - A(j, j));
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(p, p) + P_theta_ * A;
  return inner - std::log(I.determinant());
}

double ParameterFilter::nees(const Eigen::VectorXd& x_true) const {
  return augmented_nees([this](const Eigen::VectorXd& x) { return inner_->nees(x); }, x_true, U_, P_theta_);
}

Eigen::MatrixXd ParameterFilter::covariance_times(const Eigen::MatrixXd& R) const {
  return inner_->covariance_times(R) + U_ * (P_theta_ * (U_.transpose() * R));
}

void ParameterFilter::shift_mean(const Eigen::VectorXd& delta) { inner_->shift_mean(delta); }

std::unique_ptr<Filter> ParameterFilter::clone() const { return std::make_unique<ParameterFilter>(*this); }

std::unique_ptr<const BeliefSnapshot> ParameterFilter::snapshot() const {
  return std::make_unique<ParameterSnapshot>(inner_->snapshot(), U_, P_theta_);
}

void ParameterFilter::restore_parameters(const Eigen::VectorXd& theta, const Eigen::MatrixXd& P_theta, const Eigen::MatrixXd& U) {
  const int p = num_parameters();
  if (theta.size() != p || P_theta.rows() != p || P_theta.cols() != p || U.rows() != size() || U.cols() != p)
    throw InputError("ParameterFilter::restore_parameters: θ (" + std::to_string(theta.size()) + "), Pθ (" +
                     std::to_string(P_theta.rows()) + " × " + std::to_string(P_theta.cols()) + ") or U (" + std::to_string(U.rows()) +
                     " × " + std::to_string(U.cols()) + ") does not fit " + std::to_string(p) + " parameters and " +
                     std::to_string(size()) + " state variables");
  if (!theta.allFinite() || !P_theta.allFinite() || !U.allFinite())
    throw InputError("ParameterFilter::restore_parameters: a non-finite entry");
  theta_ = theta, P_theta_ = P_theta, U_ = U;
}

FilterState ParameterFilter::checkpoint() const {
  FilterState s = inner_->checkpoint();
  s.parameters = theta_, s.parameter_covariance = P_theta_, s.sensitivity = U_;
  return s;
}

void ParameterFilter::restore(const FilterState& state) {
  inner_->restore(state);
  restore_parameters(state.parameters, state.parameter_covariance, state.sensitivity);
}

}  // namespace fieldsense::filter
