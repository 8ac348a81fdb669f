// The belief over the active control points and its two implementations:
// the sparse information filter (the estimator) and the exact dense
// covariance-form Kalman filter (the paper's Eq. 7, the yardstick).
// docs/filter.md states the approximation and its measured accuracy.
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
/// the covariance (dense) or the information matrix as stored (sparse);
/// the parameters' part only for a ParameterFilter (else empty).
struct FilterState {
  std::string kind;  ///< "dense" | "sparse"
  Eigen::VectorXd mean;
  Eigen::MatrixXd covariance;               ///< dense: P
  Eigen::SparseMatrix<double> information;  ///< sparse: Y, stored entries included
  Eigen::VectorXd parameters;               ///< θ̂ (p)
  Eigen::MatrixXd parameter_covariance;     ///< Pθ (p × p)
  Eigen::MatrixXd sensitivity;              ///< U = ∂x̂/∂θ (n × p)
};

/// Interface shared by both filters (SUNDIALS' op-table idea): a runner can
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

  /// diag P.
  virtual Eigen::VectorXd marginal_variances() const = 0;
  /// P restricted to `indices` (in that order).
  virtual Eigen::MatrixXd covariance_block(const std::vector<int>& indices) const = 0;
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
/// Checks the arguments of reset_variables against a state of n variables.
void check_reset(const std::vector<int>& indices, const Eigen::VectorXd& mean, const Eigen::VectorXd& variance, int n);

/// The exact dense covariance-form Kalman filter with the Joseph update
/// (Sehr et al. Eq. 7): O(n³) per step, for n up to a few thousand.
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

/// How the information prediction returns to a sparse pattern.
enum class SparsePrediction {
  /// Maximum-determinant (covariance-selection) projection on a chordal
  /// pattern: positive definite by construction (docs/filter.md).
  kMaxDet,
  /// Y⁻ = Mᵀ S M truncated to the k-ring (the recipe): loses
  /// definiteness from diffuse priors; kept for comparison.
  kTruncate,
};

struct InformationFilterOptions {
  /// The information matrix is kept on the k-ring of the model's graph
  /// (the pattern of M): k = pattern_rings. Larger k: more accurate,
  /// costlier (docs/filter.md has the measurements).
  int pattern_rings = 3;
  /// Extra rings on which the intermediate S = (P + W)⁻¹ is computed before
  /// the one truncation; 2 makes Mᵀ S M exact on the k-ring.
  int padding_rings = 2;
  /// Replace the entries dropped by the truncation with their absolute row
  /// sums on the diagonal (conservative: never more information than exact).
  bool compensate = false;
  /// The projection; kMaxDet by default.
  SparsePrediction prediction = SparsePrediction::kMaxDet;
  void validate() const;  ///< "filter.pattern_rings = 0: must be ≥ 1"
};

/// Summary of the last operation, Ceres-style: what was asked and what ran.
struct InformationFilterSummary {
  int pattern_rings_used = 0;
  int size = 0;
  long information_nonzeros = 0;  ///< stored entries of Y
  long factor_nonzeros = 0;       ///< of the last factor used by a prediction
  double factor_flops = 0;        ///< CHOLMOD's count for that factorization
  double predict_seconds = 0, update_seconds = 0;
  /// Predictions so far that had to rebuild the chordal pattern and the
  /// symbolic analyses (the model's pattern changed), and their time in it, s.
  long pattern_rebuilds = 0;
  double pattern_seconds = 0;
};

/// The sparse information filter: Y = P⁻¹ sparse (CHOLMOD), the mean kept
/// beside it. Exact update; approximate prediction, by default (max-det)
/// Y⁻ = the maximum-determinant projection of the exact prediction of the
/// max-det Gaussian on the chordal fill F of the k-ring (docs/filter.md);
/// `SparsePrediction::kTruncate` is the truncation recipe.
class InformationFilter final : public Filter {
 public:
  explicit InformationFilter(const InformationFilterOptions& options = {});
  ~InformationFilter() override;
  InformationFilter(InformationFilter&&) noexcept;
  InformationFilter& operator=(InformationFilter&&) noexcept;

  int size() const override { return static_cast<int>(x_.size()); }
  const Eigen::VectorXd& mean() const override { return x_; }
  void add_variables(const Eigen::VectorXd& mean, const Eigen::VectorXd& variance) override;
  void remove_variables(const std::vector<int>& indices) override;
  /// A variable already uncorrelated with the rest (the usual case: a point
  /// held in the state, decoupled, before it is laid) only gets its new
  /// prior — no factorization, and the prediction's chordal pattern and
  /// analyses stay. A correlated one: after a prediction (Y held as the
  /// max-det completion of the covariance P on the chordal pattern F) P's
  /// rows and columns are zeroed on F and the completion recomputed, which
  /// is the max-det projection of the exact reset; after an update (Y
  /// itself) the exact marginalization and re-insertion.
  void reset_variables(const std::vector<int>& indices, const Eigen::VectorXd& mean, const Eigen::VectorXd& variance) override;
  void predict(const Eigen::SparseMatrix<double>& M, const Eigen::VectorXd& W, const Eigen::VectorXd& mean) override;
  void update(const Eigen::SparseMatrix<double>& C, const Eigen::VectorXd& V, const Eigen::VectorXd& z) override;
  Eigen::VectorXd marginal_variances() const override;
  Eigen::MatrixXd covariance_block(const std::vector<int>& indices) const override;
  double log_det_information() const override;
  double nees(const Eigen::VectorXd& x_true) const override;
  Eigen::MatrixXd covariance_times(const Eigen::MatrixXd& R) const override;
  void shift_mean(const Eigen::VectorXd& delta) override;
  /// The mean, Y and the options, with the prediction's chordal pattern and
  /// symbolic analyses: a prediction of the copy with the same model pattern
  /// (e.g. the planner's look-ahead) reuses them.
  std::unique_ptr<Filter> clone() const override;
  /// After a max-det prediction the snapshot shares the completion's
  /// covariance on F (no copy of Y or of the analyses), and its NEES
  /// completes G on the thread that asks, once for both: the filter's next
  /// prediction needs only that covariance, so logging a step can overlap
  /// the next prediction. Otherwise a clone.
  std::unique_ptr<const BeliefSnapshot> snapshot() const override;

  /// Y (both triangles stored).
  const Eigen::SparseMatrix<double>& information() const { return Y(); }
  /// Sets the belief to mean x̂ and information Y (e.g. from a checkpoint:
  /// Y exactly as information() returned it, stored entries included, so
  /// that what follows is computed bit for bit as it was). Y square n × n,
  /// finite; positive definiteness is checked at its first factorization.
  void restore(const Eigen::VectorXd& mean, const Eigen::SparseMatrix<double>& Y);
  /// Kind "sparse": the mean and Y exactly as information() returns it.
  FilterState checkpoint() const override;
  void restore(const FilterState& state) override;
  const InformationFilterSummary& summary() const { return summary_; }

 private:
  struct Factor;
  struct MaxDetCache;
  void predict_truncate(const Eigen::SparseMatrix<double>& M, const Eigen::VectorXd& W);
  void predict_maxdet(const Eigen::SparseMatrix<double>& M, const Eigen::VectorXd& W);
  InformationFilterOptions options_;
  Eigen::VectorXd x_;
  // Y, formed on demand: after a max-det prediction it is held as the
  // completion of the covariance P on the chordal pattern (Y = G Gᵀ, G
  // itself computed when first needed) until something needs the matrix —
  // the next prediction needs only P, so steps between captures skip it.
  mutable Eigen::SparseMatrix<double> Y_;
  mutable bool y_pending_ = false;
  const Eigen::SparseMatrix<double>& Y() const;
  mutable std::unique_ptr<Factor> factor_;  // Cholesky of Y, computed on demand
  mutable bool factor_valid_ = false;
  std::unique_ptr<MaxDetCache> maxdet_;
  InformationFilterSummary summary_;
  const Factor& factor() const;
};

/// Quantile of the standard normal distribution (Acklam's rational
/// approximation refined by one Halley step: |error| < 1e-12).
double normal_quantile(double p);
/// Quantile of the χ² distribution with `dof` degrees of freedom
/// (Wilson–Hilferty; relative error < 1e-3 for dof ≥ 30): the NEES band.
double chi_squared_quantile(int dof, double p);

/// The k-ring pattern of a graph given as a sparse matrix's pattern
/// (diagonal included): entry (i, j) iff the graph distance is ≤ k.
Eigen::SparseMatrix<double> ring_pattern(const Eigen::SparseMatrix<double>& graph, int k);

}  // namespace fieldsense::filter
