// The exact dense covariance-form Kalman filter (the paper's Eq. 7): the
// yardstick of the sparse one.
#pragma once

#include "fieldsense/filter/belief.h"

namespace fieldsense::filter {
/// The exact dense covariance-form Kalman filter (Sehr et al. Eq. 7). The
/// prediction solves with one sparse LU of M for all columns at once; the
/// update is one Cholesky of the m × m innovation covariance and a rank-m
/// symmetric downdate, O(n² m), equal to the Joseph form to rounding and
/// symmetric exactly. Memory n² doubles: for n up to a few thousand.
class DenseKalmanFilter final : public Filter {
 public:
  int size() const override { return static_cast<int>(x_.size()); }
  const Eigen::VectorXd& mean() const override { return x_; }
  void add_variables(const Eigen::VectorXd& mean, const Eigen::VectorXd& variance) override;
  void remove_variables(const std::vector<int>& indices) override;
  /// Exact: the rows and columns of P zeroed, the variances set.
  void reset_variables(const std::vector<int>& indices, const Eigen::VectorXd& mean, const Eigen::VectorXd& variance) override;
  void predict(const Eigen::SparseMatrix<double>& M, const Eigen::VectorXd& W, const Eigen::VectorXd& mean) override;
  void update(const Eigen::SparseMatrix<double>& C, const Eigen::VectorXd& V, const Eigen::VectorXd& z) override;
  Eigen::VectorXd marginal_variances() const override { return P_.diagonal(); }
  Eigen::MatrixXd covariance_block(const std::vector<int>& indices) const override;
  double log_det_information() const override;
  double nees(const Eigen::VectorXd& x_true) const override;
  Eigen::MatrixXd covariance_times(const Eigen::MatrixXd& R) const override;
  void shift_mean(const Eigen::VectorXd& delta) override;
  std::unique_ptr<Filter> clone() const override { return std::make_unique<DenseKalmanFilter>(*this); }
  const Eigen::MatrixXd& covariance() const { return P_; }
  /// Kind "dense": the mean and P.
  FilterState checkpoint() const override;
  void restore(const FilterState& state) override;
  /// Sets the belief to N(mean, P); P symmetric n × n, finite. Throws
  /// InputError naming what does not fit.
  void restore(const Eigen::VectorXd& mean, const Eigen::MatrixXd& P);

 private:
  Eigen::VectorXd x_;
  Eigen::MatrixXd P_;
};

}  // namespace fieldsense::filter
