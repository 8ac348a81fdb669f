// The belief over the state and a few constant model parameters θ (an
// entry-temperature offset, a heat-input efficiency: docs/model.md
// "Parameters"), kept over any Filter as Friedland's two-stage
// decomposition (Friedland, IEEE TAC 1969, "Treatment of bias in recursive
// filtering"; Ignagni, IEEE TAC 1981): x = x̂ + U (θ − θ̂) + e, e ~ N(0, P̄)
// independent of θ ~ N(θ̂, Pθ), so P = P̄ + U Pθ Uᵀ. The inner filter holds
// x̂ and P̄ (any filter kind, unchanged), U is n × p dense. Exact for
// the linear-Gaussian model with θ constant: it equals the joint Kalman
// filter over [x; θ] (test: ParameterFilter.EqualsTheAugmentedDenseFilter).
#pragma once

#include <Eigen/Core>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "fieldsense/filter/belief.h"

namespace fieldsense::filter {

class ParameterFilter final : public Filter {
 public:
  /// `inner` holds the state (any size; U starts at zero: the state is
  /// independent of θ), θ ~ N(theta, P_theta) with P_theta p × p symmetric
  /// positive definite. p = 0 gives a filter that is `inner`.
  ParameterFilter(std::unique_ptr<Filter> inner, const Eigen::VectorXd& theta, const Eigen::MatrixXd& P_theta);
  ParameterFilter(const ParameterFilter& o);

  int num_parameters() const { return static_cast<int>(theta_.size()); }
  const Eigen::VectorXd& parameters() const { return theta_; }
  const Eigen::MatrixXd& parameter_covariance() const { return P_theta_; }
  /// U = ∂x̂/∂θ (n × p).
  const Eigen::MatrixXd& sensitivity() const { return U_; }
  const Filter& inner() const { return *inner_; }
  Filter& inner() { return *inner_; }

  // With the state's sensitivity to θ (rows as the variables, p columns;
  // an empty matrix: zeros).
  /// New variables whose mean depends on θ: x_new = mean + S (θ − θ̂) + ε.
  void add_variables(const Eigen::VectorXd& mean, const Eigen::VectorXd& variance, const Eigen::MatrixXd& S);
  void reset_variables(const std::vector<int>& indices, const Eigen::VectorXd& mean, const Eigen::VectorXd& variance,
                       const Eigen::MatrixXd& S);
  /// M x_{k+1} = x_k + w + dt·b + B (θ − θ̂): U ← M⁻¹ (U + B) (B: n × p, the
  /// step's right-hand side per unit of each parameter; the mean at θ̂ is
  /// the model's). M⁻¹ by BiCGSTAB (M is row diagonally dominant), warm
  /// started from U.
  void predict(const Eigen::SparseMatrix<double>& M, const Eigen::VectorXd& W, const Eigen::VectorXd& mean, const Eigen::MatrixXd& B);
  /// Sets the state and the parameters (a checkpoint): inner's belief must
  /// already be restored; U n × p, P_theta p × p.
  void restore_parameters(const Eigen::VectorXd& theta, const Eigen::MatrixXd& P_theta, const Eigen::MatrixXd& U);

  // Filter: every query is of the full belief (P = P̄ + U Pθ Uᵀ).
  int size() const override { return inner_->size(); }
  const Eigen::VectorXd& mean() const override { return inner_->mean(); }
  void add_variables(const Eigen::VectorXd& mean, const Eigen::VectorXd& variance) override;
  void remove_variables(const std::vector<int>& indices) override;
  void reset_variables(const std::vector<int>& indices, const Eigen::VectorXd& mean, const Eigen::VectorXd& variance) override;
  void predict(const Eigen::SparseMatrix<double>& M, const Eigen::VectorXd& W, const Eigen::VectorXd& mean) override;
  /// The joint update: the inner filter's (x̂ + K̄ν, P̄⁺), U ← U − K̄ C U,
  /// θ̂ and Pθ from the bias-free residual, then x̂ moved by U Δθ̂.
  /// With an inner filter whose update is not exact (update_is_exact), K̄
  /// from the prior covariance instead: K̄ = P̄ Cᵀ S̄⁻¹, S̄ = C P̄ Cᵀ + V.
  void update(const Eigen::SparseMatrix<double>& C, const Eigen::VectorXd& V, const Eigen::VectorXd& z) override;
  bool update_is_exact() const override { return inner_->update_is_exact(); }
  Eigen::VectorXd marginal_variances() const override;
  Eigen::MatrixXd covariance_block(const std::vector<int>& indices) const override;
  Eigen::MatrixXd cross_covariance(const std::vector<int>& rows, const std::vector<int>& cols) const override;
  double log_det_information() const override;
  double nees(const Eigen::VectorXd& x_true) const override;
  Eigen::MatrixXd covariance_times(const Eigen::MatrixXd& R) const override;
  void shift_mean(const Eigen::VectorXd& delta) override;
  std::unique_ptr<Filter> clone() const override;
  std::unique_ptr<const BeliefSnapshot> snapshot() const override;
  /// The inner filter's state with θ̂, Pθ and U beside it.
  FilterState checkpoint() const override;
  void restore(const FilterState& state) override;

 private:
  std::unique_ptr<Filter> inner_;
  Eigen::VectorXd theta_;
  Eigen::MatrixXd P_theta_;
  Eigen::MatrixXd U_;
  void update_covariance_form(const Eigen::SparseMatrix<double>& C, const Eigen::VectorXd& V, const Eigen::VectorXd& z,
                              const Eigen::VectorXd& nu, const Eigen::MatrixXd& H);
  // θ̂, Pθ, U and x̂ from H = C U, S̄⁻¹ν, S̄⁻¹H and K̄H, after the inner update.
  void correct_parameters(const Eigen::MatrixXd& H, const Eigen::VectorXd& Sn, const Eigen::MatrixXd& SH, const Eigen::MatrixXd& KH);
};

/// eᵀ (P̄ + U Pθ Uᵀ)⁻¹ e on the finite entries of x_true, from a function
/// that gives the quadratic form of P̄ (NaN entries marginalized) at any
/// true state: the form is quadratic in ζ along U, so 1 + 2p + p(p−1)/2
/// evaluations fix it, and min_ζ [(e − Uζ)ᵀ P̄⁻¹ (e − Uζ) + ζᵀ Pθ⁻¹ ζ] is
/// the answer (Woodbury).
double augmented_nees(const std::function<double(const Eigen::VectorXd&)>& inner_nees, const Eigen::VectorXd& x_true,
                      const Eigen::MatrixXd& U, const Eigen::MatrixXd& P_theta);

}  // namespace fieldsense::filter
