// A localized ensemble Kalman filter: the data-assimilation method of the
// nearest peer in AM monitoring (ORNL adamantine), as a Filter, so that a
// run can be repeated with it.
#pragma once

#include <memory>
#include <random>

#include "fieldsense/filter/belief.h"
#include "fieldsense/options.h"

namespace fieldsense::filter {

struct EnsembleOptions {
  /// Members N: the covariance is their anomalies' A Aᵀ / (N − 1).
  int members = 50;
  /// Localization half-width c on the graph distance (edges of the model's
  /// graph, the pattern of M): correlations are multiplied by the taper ρ,
  /// 1 at d = 0, falling with d, zero from d = 2c on. 0: none.
  double radius = 4;
  /// Multiplicative inflation of the forecast anomalies (1: none).
  double inflation = 1.0;
  /// Seed of the members' random draws (priors, process noise).
  int seed = 1;
  /// The config keys under filter, with their ranges.
  template <typename V, typename O>
  static void fields(V& v, O& o) {
    v.field("ensemble_members", o.members, 2, 100000);
    v.field("ensemble_radius", o.radius, 0.0, 1000.0);
    v.field("ensemble_inflation", o.inflation, 1.0, 10.0);
    v.field("ensemble_seed", o.seed, 0, 2147483647);
  }
  void validate() const;
};

/// The localized ensemble square-root Kalman filter (serial EnSRF, Whitaker
/// & Hamill 2002: the ETKF's serial form, no perturbed observations).
///
/// The belief is the mean x̂ and N anomalies A (n × N, zero row means);
/// P ≈ ρ ∘ (A Aᵀ / (N − 1)), ρ a compactly supported taper of the graph
/// distance built as Gaspari & Cohn built theirs (the normalized
/// self-convolution of a bump, here on the graph): positive semi-definite
/// on any graph, which GC's formula of the graph distance is not. Prediction: each member through the same implicit step,
/// A ← λ M⁻¹ (A + W^½ Ξ), Ξ standard normal (one sparse LU of M per
/// pattern and value change, N right-hand sides); the mean is the model's.
/// Update: the rows of C one by one, each gain tapered by ρ to the points
/// it measures; the mean and the anomalies corrected in place (O(n_loc N)
/// per row). Queries (marginal variances, covariance blocks, P R, NEES,
/// log det) use the tapered covariance; NEES and log det factor it
/// (sparse Cholesky; NumericalError if it is singular).
class EnsembleKalmanFilter final : public Filter {
 public:
  explicit EnsembleKalmanFilter(const EnsembleOptions& options = {});
  int size() const override { return static_cast<int>(x_.size()); }
  const Eigen::VectorXd& mean() const override { return x_; }
  void add_variables(const Eigen::VectorXd& mean, const Eigen::VectorXd& variance) override;
  void remove_variables(const std::vector<int>& indices) override;
  void reset_variables(const std::vector<int>& indices, const Eigen::VectorXd& mean, const Eigen::VectorXd& variance) override;
  void predict(const Eigen::SparseMatrix<double>& M, const Eigen::VectorXd& W, const Eigen::VectorXd& mean) override;
  void update(const Eigen::SparseMatrix<double>& C, const Eigen::VectorXd& V, const Eigen::VectorXd& z) override;
  /// False: the serial tapered update is not the Bayes update of ρ ∘ P.
  bool update_is_exact() const override { return false; }
  Eigen::VectorXd marginal_variances() const override;
  Eigen::MatrixXd covariance_block(const std::vector<int>& indices) const override;
  double log_det_information() const override;
  double nees(const Eigen::VectorXd& x_true) const override;
  Eigen::MatrixXd covariance_times(const Eigen::MatrixXd& R) const override;
  void shift_mean(const Eigen::VectorXd& delta) override;
  std::unique_ptr<Filter> clone() const override { return std::make_unique<EnsembleKalmanFilter>(*this); }
  /// Kind "ensemble": the mean, the anomalies (in `covariance`, n × N), the
  /// random generator's state (`random_state`) and the graph (`information`:
  /// the pattern of the last M).
  FilterState checkpoint() const override;
  void restore(const FilterState& state) override;
  const EnsembleOptions& options() const { return options_; }
  const Eigen::MatrixXd& anomalies() const { return A_; }
  /// The tapered covariance ρ ∘ (A Aᵀ / (N − 1)) on the taper's support
  /// (both triangles).
  Eigen::SparseMatrix<double> tapered_covariance() const;

 private:
  EnsembleOptions options_;
  Eigen::VectorXd x_;
  Eigen::MatrixXd A_;           // n × N anomalies, zero row means
  Eigen::SparseMatrix<double> graph_;  // the pattern of the last M (size n)
  std::mt19937_64 rng_;
  struct StepFactor;
  std::shared_ptr<const StepFactor> step_;  // the LU of the last M (shared by clones)
  // rows × N standard normal draws, each row centred (and, with `exact`,
  // scaled to a sample variance of exactly 1).
  Eigen::MatrixXd draw(Eigen::Index rows, bool exact);
  // ρ on its support (both triangles, diagonal 1), built from graph_ when
  // first needed after a change of the graph.
  const Eigen::SparseMatrix<double>& taper() const;
  mutable Eigen::SparseMatrix<double> taper_;
  mutable bool taper_valid_ = false;
};

}  // namespace fieldsense::filter
