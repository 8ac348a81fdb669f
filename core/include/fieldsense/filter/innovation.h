// The innovation of a measurement against a belief, before the update: the
// residual ν = z − C x̂ and its predicted covariance S = C P Cᵀ + V, whose
// normalized square (NIS) is χ²(m) when the belief is consistent — the
// consistency check that needs no ground truth (Bar-Shalom, Li & Kirubarajan,
// "Estimation with Applications to Tracking and Navigation", §5.4).
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "fieldsense/filter/belief.h"

namespace fieldsense::filter {

struct Innovation {
  Eigen::VectorXd nu;  ///< z − C x̂, K
  Eigen::MatrixXd D;   ///< C P Cᵀ, K² (the belief's part of S)
  Eigen::VectorXd V;   ///< the measurement variances, K² (S = D + diag V)
  double nis = 0;      ///< νᵀ S⁻¹ ν
  double log_det_S = 0;
  int dof() const { return static_cast<int>(nu.size()); }
  /// log N(ν; 0, S).
  double log_likelihood() const;
  /// S⁻¹ ν.
  Eigen::VectorXd whitened;
};

/// The innovation of z = C x + v, v ~ N(0, diag V), against `belief` (the
/// prior at the measurement). C P Cᵀ comes from one covariance block over
/// the state indices C touches. Throws InputError (check_measurement) on
/// bad z or V, NumericalError when S is not positive definite.
Innovation innovation(const Filter& belief, const Eigen::SparseMatrix<double>& C, const Eigen::VectorXd& V, const Eigen::VectorXd& z);

/// Per-measurement variances for one capture by variational Bayes
/// (Särkkä & Nummenmaa, IEEE TAC 2009): each measurement's variance σᵢ² is
/// inverse-gamma with `dof` degrees of freedom about its nominal value in.V,
/// and the fixed point of x̂⁺(σ²) ↔ σ²(x̂⁺) is iterated in the measurement
/// space (D = C P Cᵀ is all it needs): σᵢ² = (dof·Vᵢ + eᵢ² + pᵢ) / (dof + 1),
/// e = z − C x̂⁺, p = diag(C P⁺ Cᵀ). A consistent measurement keeps about its
/// nominal variance (E[e² + p] = V); one far from what the belief and the
/// sensor expect (a pixel over a steep gradient at the torch) gets a larger
/// one instead of dragging the state. dof → ∞ gives in.V.
Eigen::VectorXd robust_measurement_variances(const Innovation& in, double dof, int iterations = 5);

/// The two-sided band of NIS (or NEES) for `dof` degrees of freedom at
/// probability `p` (e.g. 0.95): [χ²_{(1−p)/2}, χ²_{(1+p)/2}].
std::pair<double, double> chi_squared_band(int dof, double p);

}  // namespace fieldsense::filter
