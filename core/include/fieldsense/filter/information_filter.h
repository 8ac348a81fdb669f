// The sparse information filter, the estimator: Y = P⁻¹ sparse (CHOLMOD).
// docs/filter.md states the approximation and its measured accuracy.
#pragma once

#include "fieldsense/filter/belief.h"
#include "fieldsense/options.h"

namespace fieldsense::filter {
/// How the information prediction returns to a sparse pattern.
enum class SparsePrediction {
  /// Maximum-determinant (covariance-selection) projection on a chordal
  /// pattern: positive definite by construction (docs/filter.md).
  kMaxDet,
  /// Y⁻ = Mᵀ S M truncated to the k-ring (the plain truncation recipe): loses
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
  /// The config keys under filter (besides filter.kind), with their ranges.
  template <typename V, typename O>
  static void fields(V& v, O& o) {
    static const EnumNames<SparsePrediction> kPredictions = {{SparsePrediction::kMaxDet, "maxdet"},
                                                             {SparsePrediction::kTruncate, "truncate"}};
    v.field("pattern_rings", o.pattern_rings, 1, 100);
    v.field("padding_rings", o.padding_rings, 0, 100);
    v.field("compensate", o.compensate);
    v.field("prediction", o.prediction, kPredictions);
  }
  /// The keys' ranges ("filter.pattern_rings = 0: must be in [1, 100]"),
  /// then the options max-det would ignore, refused.
  void validate() const;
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
/// `SparsePrediction::kTruncate` is the plain truncation.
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
  /// The columns' solves in chunks shared among the threads (as covariance_block).
  Eigen::MatrixXd cross_covariance(const std::vector<int>& rows, const std::vector<int>& cols) const override;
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

}  // namespace fieldsense::filter
