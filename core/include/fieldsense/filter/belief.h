// The belief over the active control points as an interface (Filter) that
// every filter kind implements, its detached snapshot and its checkpoint
// as data; the argument checks all kinds share.
//
// Thread safety: the const queries of a filter may run concurrently only
// where the implementation says so; mutating calls never.
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <memory>
#include <string>
#include <vector>

namespace fieldsense::filter {

/// The belief at one instant, detached from the filter that held it: its
/// mean, marginal variances and NEES stay those of that instant while the
/// filter moves on, and may be evaluated on another thread meanwhile (e.g.
/// `fieldsense run` logs step k while the filter predicts step k + 1).
/// One snapshot's queries are not for concurrent calls among themselves.
class BeliefSnapshot {
 public:
  virtual ~BeliefSnapshot() = default;
  virtual const Eigen::VectorXd& mean() const = 0;
  /// diag P, as Filter::marginal_variances at the snapshot's instant.
  virtual Eigen::VectorXd marginal_variances() const = 0;
  /// As Filter::nees at the snapshot's instant.
  virtual double nees(const Eigen::VectorXd& x_true) const = 0;
};

/// A filter's belief as data (a checkpoint): `restore` of a filter of the
/// same kind continues from it bit for bit when it was taken after an
/// update, to rounding after a prediction (the max-det filter holds the
/// covariance on its pattern then, the restored one factors Y). The kind's
/// own part is set:
/// the covariance (dense), the information matrix as stored (sparse) or the
/// anomalies, the graph and the generator (ensemble);
/// the parameters' part only for a ParameterFilter (else empty).
struct FilterState {
  std::string kind;  ///< "dense" | "sparse" | "ensemble" | "lowrank"
  Eigen::VectorXd mean;
  Eigen::MatrixXd covariance;               ///< dense: P; ensemble: the anomalies (n × N); lowrank: U over s ((n + 1) × r)
  Eigen::SparseMatrix<double> information;  ///< sparse: Y, stored entries included; ensemble: the graph; lowrank: the last M
  std::string random_state;                 ///< ensemble: the generator's state; lowrank: the prediction count
  Eigen::VectorXd noise;                    ///< lowrank: the last W
  Eigen::MatrixXd reference;                ///< lowrank: per point its place in the reference (−1: independent) and variance there (n × 2)
  Eigen::VectorXd parameters;               ///< θ̂ (p)
  Eigen::MatrixXd parameter_covariance;     ///< Pθ (p × p)
  Eigen::MatrixXd sensitivity;              ///< U = ∂x̂/∂θ (n × p)
};

/// Interface shared by every filter kind (SUNDIALS' op-table idea): a runner can
/// repeat any run with the exact filter to check the sparse one.
class Filter {
 public:
  virtual ~Filter() = default;
  virtual int size() const = 0;
  virtual const Eigen::VectorXd& mean() const = 0;

  /// Appends independent variables with the given prior means and variances.
  virtual void add_variables(const Eigen::VectorXd& mean, const Eigen::VectorXd& variance) = 0;
  /// Marginalizes the variables at `indices` (ascending) out of the belief.
  virtual void remove_variables(const std::vector<int>& indices) = 0;
  /// Replaces the variables at `indices` (distinct, any order) by independent
  /// priors N(mean[a], variance[a]) in place: each is marginalized out and
  /// put back uncorrelated with the rest (e.g. a point held in the state
  /// before it exists, when it is laid). Throws InputError naming the entry
  /// on a bad index, a non-finite mean or a variance ≤ 0.
  virtual void reset_variables(const std::vector<int>& indices, const Eigen::VectorXd& mean, const Eigen::VectorXd& variance) = 0;
  /// Prediction through the implicit step M x_{k+1} = x_k + w + dt·b,
  /// w ~ N(0, diag W): the covariance becomes M⁻¹(P + W)M⁻ᵀ; the mean is
  /// the model's (`mean`, e.g. CVODE through the nonlinear model).
  virtual void predict(const Eigen::SparseMatrix<double>& M, const Eigen::VectorXd& W, const Eigen::VectorXd& mean) = 0;
  /// Measurement z = C x + v, v ~ N(0, diag V) (paper Eq. 6). Non-finite
  /// entries of z or V throw InputError naming the index.
  virtual void update(const Eigen::SparseMatrix<double>& C, const Eigen::VectorXd& V, const Eigen::VectorXd& z) = 0;

  /// Whether update() is the exact Bayes update of the belief it holds, so
  /// that its gain is P⁺ Cᵀ V⁻¹ with P⁺ the covariance after it (true for
  /// the dense and the sparse filter; false for the ensemble's localized
  /// serial update). A ParameterFilter uses the information form of the
  /// gain when true, the covariance form otherwise.
  virtual bool update_is_exact() const { return true; }

  /// diag P.
  virtual Eigen::VectorXd marginal_variances() const = 0;
  /// P restricted to `indices` (in that order).
  virtual Eigen::MatrixXd covariance_block(const std::vector<int>& indices) const = 0;
  /// P restricted to `rows` × `cols` (in those orders), e.g. the columns of
  /// a few points read at every point some view sees. By default
  /// covariance_times on the columns' unit vectors; InputError for an
  /// index outside the state.
  virtual Eigen::MatrixXd cross_covariance(const std::vector<int>& rows, const std::vector<int>& cols) const;
  /// log det P⁻¹.
  virtual double log_det_information() const = 0;

  /// (x − x̂)ᵀ P⁻¹ (x − x̂) against a true state. Entries of x_true that
  /// are NaN (no truth there) are marginalized out: the NEES of the
  /// marginal belief of the finite entries, whose count is its degrees of
  /// freedom. Throws InputError on a size mismatch or no finite entry.
  virtual double nees(const Eigen::VectorXd& x_true) const = 0;
  /// P R (n × r): the covariance applied to a few columns (the sparse filter
  /// solves with its information matrix's factor).
  virtual Eigen::MatrixXd covariance_times(const Eigen::MatrixXd& R) const = 0;
  /// Moves the mean by `delta`, the covariance unchanged (e.g. a parameter
  /// estimate's correction along the state's sensitivity).
  virtual void shift_mean(const Eigen::VectorXd& delta) = 0;

  /// An independent copy of the belief (e.g. to predict it to the time a
  /// camera will arrive and score views on it, leaving this one as it is).
  virtual std::unique_ptr<Filter> clone() const = 0;

  /// The belief as it is now, for reading while this filter moves on. By
  /// default a clone; implementations may share what they will not change.
  virtual std::unique_ptr<const BeliefSnapshot> snapshot() const;

  /// The belief as data, for a checkpoint.
  virtual FilterState checkpoint() const = 0;
  /// Sets the belief from `checkpoint()` of a filter of the same kind and
  /// options; throws InputError naming what does not fit (the kind, a size,
  /// a non-finite entry).
  virtual void restore(const FilterState& state) = 0;
};

/// Checks z and V of an update (finite, V > 0, sizes), naming the index.
void check_measurement(const Eigen::SparseMatrix<double>& C, const Eigen::VectorXd& V, const Eigen::VectorXd& z, int n);
/// The indices of the finite entries of a true state of n variables (the
/// NEES marginalizes the rest); throws InputError on a size mismatch or
/// when none is finite.
std::vector<int> known_entries(const Eigen::VectorXd& x_true, int n);
/// Throws InputError naming `what` and the first index outside a state of n variables.
void check_indices(const std::vector<int>& indices, int n, const char* what);
/// The indices of a state of n variables that remove_variables(indices)
/// keeps, ascending; throws InputError naming an index outside the state.
std::vector<int> kept_entries(const std::vector<int>& indices, int n);
/// Checks the arguments of reset_variables against a state of n variables.
void check_reset(const std::vector<int>& indices, const Eigen::VectorXd& mean, const Eigen::VectorXd& variance, int n);

}  // namespace fieldsense::filter
