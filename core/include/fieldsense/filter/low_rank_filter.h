// The low-rank deficit filter: the belief as a stationary prior minus a
// low-rank deficit, P = P* − U diag(s) Uᵀ, whose prediction costs solves
// with one-ring factors instead of a factorization with fill.
#pragma once

#include <memory>
#include <vector>

#include "fieldsense/filter/belief.h"
#include "fieldsense/options.h"

namespace fieldsense::filter {

struct LowRankOptions {
  /// Truncation tolerance in the belief's correlation scale (P scaled to a
  /// unit diagonal): the deficit's eigenvalues and the per-step increment's
  /// range below it are dropped.
  double tolerance = 1e-4;
  /// The deficit's most columns (a cap; the tolerance decides below it).
  int max_rank = 2000;
  /// Seed of the increment's random probes (each prediction reseeds from
  /// it and the prediction's count, so a resumed run repeats them).
  int seed = 1;
  /// The config keys under filter, with their ranges.
  template <typename V, typename O>
  static void fields(V& v, O& o) {
    v.field("lowrank_tolerance", o.tolerance, 1e-12, 0.1);
    v.field("lowrank_max_rank", o.max_rank, 1, 1000000);
    v.field("lowrank_seed", o.seed, 0, 2147483647);
  }
  void validate() const { check_fields("filter", *this); }
};

/// What the last steps cost the deficit.
struct LowRankSummary {
  int rank = 0;                    ///< the deficit's columns now
  int last_increment = 0;          ///< columns the last prediction's increment added
  int largest_increment = 0;       ///< over the filter's life
  long increment_columns = 0;      ///< summed over the predictions
  long predictions = 0;
  double increment_seconds = 0;    ///< in the increments' probes
  double recompress_seconds = 0;   ///< in the recompressions
};

/// The belief N(x̂, P) with P = P_ref − U diag(s) Uᵀ.
///
/// P_ref, the reference, is the stationary covariance of the last step
/// x⁺ = M⁻¹(x + w) under the noise w ~ N(0, ω C⁻¹) (C the lumped
/// capacities, read off M as the diagonal with C·M symmetric; ω the median
/// of W_i C_i per connected part of M): with B = C·M,
///     P* = (ω/2) [(B − C)⁻¹ − (B + C)⁻¹],   (P*)⁻¹ = (B C⁻¹ B − C)/ω,
/// which M P* Mᵀ = P* + ω C⁻¹ makes exact for any M = I + dt C⁻¹ K, K
/// symmetric positive definite (conduction and losses). Points M leaves
/// uncoupled (identity rows: points held before they are laid) and points
/// added since are independent in the reference, with their own variance.
///
/// * Prediction: U ← M⁻¹ U (r solves with the factor of B, M's own
///   pattern), plus the increment P*_new − M⁻¹ (P_ref + W) M⁻ᵀ — what
///   the model's change over the step (the linearized radiation, new
///   points, a retired layer) and W − ω C⁻¹ (the noise near the torch) add
///   to the deficit — found by a randomized range finder on the scaled
///   increment to the tolerance, then the deficit recompressed.
/// * Update: exact, the rank-m correction P Cᵀ S⁻¹ C P appended to the
///   deficit, then recompressed.
/// * Recompression: the eigenpairs of the deficit scaled by diag(P)^-½ whose
///   magnitude exceeds the tolerance (Gram matrix and small
///   eigenproblems through BLAS, O(n r²)), at most max_rank.
/// Queries: variances from the two factors' selected inverses and U;
/// blocks and P R by solves; NEES and log det through the sparse
/// (P*)⁻¹ and Woodbury's identity, the dropped and unknown entries
/// marginalized with a sparse factor of their block.
class LowRankFilter final : public Filter {
 public:
  explicit LowRankFilter(const LowRankOptions& options = {});
  ~LowRankFilter() override;
  LowRankFilter(const LowRankFilter& other);
  LowRankFilter& operator=(const LowRankFilter&) = delete;

  int size() const override { return static_cast<int>(x_.size()); }
  const Eigen::VectorXd& mean() const override { return x_; }
  void add_variables(const Eigen::VectorXd& mean, const Eigen::VectorXd& variance) override;
  void remove_variables(const std::vector<int>& indices) override;
  void reset_variables(const std::vector<int>& indices, const Eigen::VectorXd& mean, const Eigen::VectorXd& variance) override;
  void predict(const Eigen::SparseMatrix<double>& M, const Eigen::VectorXd& W, const Eigen::VectorXd& mean) override;
  void update(const Eigen::SparseMatrix<double>& C, const Eigen::VectorXd& V, const Eigen::VectorXd& z) override;
  Eigen::VectorXd marginal_variances() const override;
  Eigen::MatrixXd covariance_block(const std::vector<int>& indices) const override;
  double log_det_information() const override;
  double nees(const Eigen::VectorXd& x_true) const override;
  Eigen::MatrixXd covariance_times(const Eigen::MatrixXd& R) const override;
  void shift_mean(const Eigen::VectorXd& delta) override;
  std::unique_ptr<Filter> clone() const override { return std::make_unique<LowRankFilter>(*this); }
  /// Kind "lowrank": the mean; `covariance` the deficit's columns U with s
  /// as its last row; `information` the last M; `reference` the last W,
  /// each point's place in the reference (−1: independent) and variance
  /// there, and the prediction count.
  FilterState checkpoint() const override;
  void restore(const FilterState& state) override;

  const LowRankOptions& options() const { return options_; }
  LowRankSummary summary() const;
  int rank() const { return static_cast<int>(s_.size()); }
  /// The belief becomes the stationary covariance of the step (M, W) on
  /// the points M couples (the reference a prediction with this step would
  /// build, with no deficit); the points M leaves alone keep their
  /// variance, uncorrelated; the mean stays. For a state whose spread is
  /// the process's own (temperatures known no better than the noise makes
  /// them) and for measuring the filter in steady state: a prediction with
  /// the same step then adds nothing. InputError when M or W does not fit.
  void set_stationary(const Eigen::SparseMatrix<double>& M, const Eigen::VectorXd& W);

 private:
  struct Reference;
  LowRankOptions options_;
  Eigen::VectorXd x_;
  // The reference: the last step's stationary part (coupled points) and
  // the independent points' variances h_ (where map_ is −1).
  std::shared_ptr<Reference> ref_;
  std::vector<int> map_;
  Eigen::VectorXd h_;
  // The deficit.
  Eigen::MatrixXd U_;
  Eigen::VectorXd s_;
  // The last step's M and W (the reference's source, for a checkpoint).
  Eigen::SparseMatrix<double> last_M_;
  Eigen::VectorXd last_W_;
  LowRankSummary summary_;
  // The reference is the last prediction's, the state unchanged since; and
  // the increment of a step whose reference equalled the one before
  // (unscaled columns g∘Q and T), valid while the steps repeat.
  bool reference_current_ = false, steady_valid_ = false;
  Eigen::MatrixXd steady_cols_, steady_T_;
  // A reference kept for its analyses (the next step's, same pattern).
  std::shared_ptr<Reference> spare_;

  Eigen::MatrixXd reference_times(const Eigen::MatrixXd& X) const;
  Eigen::VectorXd reference_variances() const;
  // U diag(w) Uᵀ + A T Aᵀ recompressed in the scale g (the new U, s).
  void recompress(const Eigen::MatrixXd& A, const Eigen::MatrixXd& T, const Eigen::VectorXd& g);
  void rebuild_reference(const Eigen::SparseMatrix<double>& M, const Eigen::VectorXd& W, Reference& into) const;
  // −log det and the NEES share the marginalization of the unknown set.
  double marginal_quadratic(const Eigen::VectorXd& e, const std::vector<char>& unknown, double* log_det_p) const;
};

}  // namespace fieldsense::filter
