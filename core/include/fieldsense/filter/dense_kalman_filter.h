// The exact dense covariance-form Kalman filter (the paper's Eq. 7): the
// yardstick of the sparse one.
#pragma once

#include <memory>

#include "fieldsense/filter/belief.h"

namespace fieldsense::filter {
namespace detail {
class BlockTridiagonalLu;
}

/// The exact dense covariance-form Kalman filter (Sehr et al. Eq. 7).
///
/// Prediction P ← M⁻¹ (P + W) M⁻ᵀ: M is ordered by the breadth-first levels
/// of its graph, which makes it block tridiagonal, and factored once per
/// pattern and value change (a block LU kept as dense blocks); the two
/// solves with all n columns are then GEMMs (BLAS-3, OpenMP over column
/// chunks), ≈ 12·n²·b flops for blocks of b rows. An M that the block LU
/// refuses (a singular diagonal block without pivoting) is solved by a
/// pivoting sparse LU instead.
///
/// Update: one Cholesky of the m × m innovation covariance and a rank-m
/// symmetric downdate (SYRK), O(n² m), equal to the Joseph form to rounding
/// and symmetric exactly. Memory: a few n² doubles.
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
  Eigen::MatrixXd cross_covariance(const std::vector<int>& rows, const std::vector<int>& cols) const override;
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
  /// The last prediction's factor of M: its blocks' count and largest size
  /// and the flops of one prediction with it (all 0 before a prediction or
  /// when the sparse LU solved it).
  struct StepFactor {
    int blocks = 0, largest = 0;
    double prediction_flops = 0;
  };
  StepFactor step_factor() const;

 private:
  Eigen::VectorXd x_;
  Eigen::MatrixXd P_;
  // The factor of the last M (shared by clones; replaced, never changed).
  std::shared_ptr<const detail::BlockTridiagonalLu> step_;
  // The prediction's n × n buffer: kept between steps, not copied by clones.
  struct Workspace {
    Eigen::MatrixXd buffer;
    Workspace() = default;
    Workspace(const Workspace&) {}
    Workspace& operator=(const Workspace&) { return *this; }
  } work_;
};

}  // namespace fieldsense::filter
