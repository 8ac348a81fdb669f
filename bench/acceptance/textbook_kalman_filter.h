// The covariance-form Kalman filter as a textbook writes it (Sehr et al.
// Eq. 7): the prediction P ← M⁻¹ (P + W) M⁻ᵀ by a pivoted sparse LU of M
// solved column by column, the update in the Joseph form with dense n × n
// products. O(n³) and slow on purpose: the oracle that the dense filter's
// blocked prediction and SYRK update are held to. Marginalization and the
// queries are the dense filter's (exact dense algebra on P).
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/SparseLU>

#include "fieldsense/error.h"
#include "fieldsense/filter/dense_kalman_filter.h"

namespace fieldsense::acceptance {

class TextbookKalmanFilter final : public filter::Filter {
 public:
  /// `exact` is what update_is_exact() reports: false makes a
  /// ParameterFilter take its covariance-form gain over this exact filter.
  explicit TextbookKalmanFilter(bool exact = true) : exact_(exact) {}
  bool update_is_exact() const override { return exact_; }
  int size() const override { return d_.size(); }
  const Eigen::VectorXd& mean() const override { return d_.mean(); }
  void add_variables(const Eigen::VectorXd& m, const Eigen::VectorXd& v) override { d_.add_variables(m, v); }
  void remove_variables(const std::vector<int>& i) override { d_.remove_variables(i); }
  void reset_variables(const std::vector<int>& i, const Eigen::VectorXd& m, const Eigen::VectorXd& v) override {
    d_.reset_variables(i, m, v);
  }
  void predict(const Eigen::SparseMatrix<double>& M, const Eigen::VectorXd& W, const Eigen::VectorXd& mean) override {
    Eigen::SparseLU<Eigen::SparseMatrix<double>> lu(M);
    if (lu.info() != Eigen::Success) throw NumericalError("textbook filter: LU of M failed");
    Eigen::MatrixXd Q = d_.covariance();
    Q.diagonal() += W;
    const Eigen::MatrixXd X = lu.solve(Q);
    const Eigen::MatrixXd P = lu.solve(Eigen::MatrixXd(X.transpose()));
    d_.restore(mean, 0.5 * (P + P.transpose()));
  }
  void update(const Eigen::SparseMatrix<double>& C, const Eigen::VectorXd& V, const Eigen::VectorXd& z) override {
    if (C.rows() == 0) return;
    const Eigen::MatrixXd Cd(C), &P = d_.covariance();
    Eigen::MatrixXd S = Cd * P * Cd.transpose();
    S.diagonal() += V;
    const Eigen::MatrixXd K = Eigen::LLT<Eigen::MatrixXd>(S).solve(Cd * P).transpose();
    Eigen::MatrixXd IKC = -K * Cd;
    IKC.diagonal().array() += 1.0;
    const Eigen::MatrixXd Pn = IKC * P * IKC.transpose() + K * V.asDiagonal() * K.transpose();
    const Eigen::VectorXd x = d_.mean() + K * (z - Cd * d_.mean());
    d_.restore(x, 0.5 * (Pn + Pn.transpose()));
  }
  Eigen::VectorXd marginal_variances() const override { return d_.marginal_variances(); }
  Eigen::MatrixXd covariance_block(const std::vector<int>& i) const override { return d_.covariance_block(i); }
  double log_det_information() const override { return d_.log_det_information(); }
  double nees(const Eigen::VectorXd& x) const override { return d_.nees(x); }
  Eigen::MatrixXd covariance_times(const Eigen::MatrixXd& R) const override { return d_.covariance_times(R); }
  void shift_mean(const Eigen::VectorXd& delta) override { d_.shift_mean(delta); }
  std::unique_ptr<Filter> clone() const override { return std::make_unique<TextbookKalmanFilter>(*this); }
  filter::FilterState checkpoint() const override { return d_.checkpoint(); }
  void restore(const filter::FilterState& s) override { d_.restore(s); }

 private:
  bool exact_;
  filter::DenseKalmanFilter d_;
};

}  // namespace fieldsense::acceptance
