// The noise learned online from the innovations alone: one scale α_j for
// each component of the model's process noise (the white part, the
// torch's: W = Σ α_j W_j) and a measurement variance r added to the
// sensor's own (what the sensor model leaves out: the surface a pixel sees
// is not the control point it is mapped to, the pixel's footprint over a
// steep gradient). α by one Fisher-scoring step of the innovation
// likelihood per capture, with exponential forgetting of the past captures'
// information — recursive maximum likelihood in the spirit of Mehra's
// innovation-based adaptive estimation (Mehra, IEEE TAC 1972) and of
// adaptive inflation in data assimilation (Li, Kalnay & Miyoshi, QJRMS
// 2009); r by Desroziers' diagnostic (Desroziers et al., QJRMS 2005).
// docs/model.md "Adaptive noise" has the derivation and the measurements
// that chose it.
#pragma once

#include <vector>

#include "fieldsense/filter/innovation.h"
#include "fieldsense/options.h"

namespace fieldsense::filter {

struct NoiseAdaptationOptions {
  bool enabled = true;            ///< false: α and r stay at their initial values
  bool measurement = true;        ///< also learn r (false: r stays at its initial value)
  double forgetting = 0.9;        ///< per capture: the weight of the past captures' information, (0, 1]
  double max_change = 2;          ///< the largest factor by which one capture moves an α, > 1
  double min_scale = 1e-3;        ///< bounds of each α, 0 < min ≤ 1 ≤ max
  double max_scale = 1e4;
  double initial_measurement = 0; ///< r at the start, K²
  /// > 0: each capture's measurement variances by variational Bayes
  /// (robust_measurement_variances) with this many degrees of freedom about
  /// their nominal values; 0: the nominal values.
  double robust_dof = 0;
  /// > 0: a measurement whose innovation is beyond this many standard
  /// deviations of its own (|νᵢ| ≥ gate √Sᵢᵢ, S = D + V nominal) is left out
  /// of the α and r estimates; 0: every measurement counts.
  double gate = 8;
  /// The config keys (in the model section), with their ranges.
  template <typename V, typename O>
  static void fields(V& v, O& o) {
    v.field("adaptive", o.enabled);
    v.field("adaptive_forgetting", o.forgetting, 0.0, 1.0, true);
    v.field("adaptive_max_change", o.max_change, 1.0, 1e3, true);
    v.field("adaptive_measurement", o.measurement);
    v.field("adaptive_measurement_variance", o.initial_measurement, 0.0, 1e8);
    v.field("robust_dof", o.robust_dof, 0.0, 1e6);
    v.field("adaptive_gate", o.gate, 0.0, 1e3);
  }
  /// The keys' ranges ("model.adaptive_forgetting = 0: must be finite and
  /// in (0, 1]"), then the scale bounds; without `enabled`, a forgetting,
  /// max_change or measurement other than the default is refused (only the
  /// learning uses them).
  void validate() const;
};

/// α_j: the measurements are grouped by the noise component that dominates
/// their prior (the runner accumulates each component's W per point since
/// the last capture); for group j, with S(β) = e^β D_jj + V_j on its own
/// innovations, the score at β = 0 is g = ½ (uᵀ D u − tr S⁻¹D), u = S⁻¹ν,
/// its Fisher information I = ½ tr(S⁻¹D S⁻¹D), and log α_j moves by g / J_j
/// (J_j the forgetting sum of the I's). Each group's marginal likelihood is
/// a valid estimating equation: the true α_j is a fixed point (E g = 0 when
/// its innovations are consistent) whatever share of P the noise makes;
/// where the prior's own variance dominates D the step is smaller than a
/// Newton step, which only slows it. r: Desroziers' diagnostic of the
/// nominal update (observe_measurement) — the innovation's likelihood alone
/// barely separates r from α when D ≫ r.
/// Both are scored on the nominal innovation (V without the robust
/// update's inflation, which would absorb what a too-small α leaves out of
/// D and let α drift to its floor) within a gate: measurements with
/// νᵢ² ≥ gate² Sᵢᵢ are left out, and the kept ones' squares divided by
/// their mean under the gate (gated_chi_squared_mean), so the true α and r
/// stay a fixed point for Gaussian innovations while an outlier counts
/// nothing. Below the truth the gated mean still exceeds the calibration
/// (E[t | t < a] → a/3 as the scale shrinks), so a too-small α cannot be
/// locked out by its own gate.
class NoiseAdaptation {
 public:
  explicit NoiseAdaptation(const NoiseAdaptationOptions& options = {}, int components = 2);
  int components() const { return static_cast<int>(log_scale_.size()); }
  /// α_j.
  double scale(int j) const { return std::exp(log_scale_[static_cast<size_t>(j)]); }
  /// Σ_j α_j W.col(j) (W: m × components()).
  Eigen::VectorXd noise(const Eigen::MatrixXd& W_components) const;
  /// r, the learned measurement variance (K²) to add to the sensor's.
  double measurement_variance() const { return r_; }
  /// Moves the α's by one capture's innovation (computed with the nominal V,
  /// including the current r), before the update; `group[i]` is the component that
  /// dominates measurement i's prior.
  void observe(const Innovation& in, const std::vector<int>& group);
  /// Moves r by the same capture's innovation (nominal V, with the current
  /// r): Desroziers' E[eᵢ νᵢ] = Vᵢ for the residual after the nominal
  /// update, e = z − C x̂⁺ = V ∘ S⁻¹ν, here of the measurements within the
  /// gate alone (S their block); r_k = mean(e ∘ ν) / gated mean − mean(V − r),
  /// averaged over the captures with their point counts as weights and the
  /// same forgetting. With `r_factor` (one per measurement, empty: all 1) Vᵢ
  /// holds r · r_factorᵢ (a persistent error's inflation,
  /// sensing::NoiseModel::persistence): r_k = (mean(e ∘ ν) / gated mean −
  /// mean(V − r · r_factor)) / mean(r_factor). It needs no update: the
  /// robust update's own residual (robust variances σ² rising with |ν|)
  /// would make E[eᵢνᵢ] < Vᵢ and r too small.
  void observe_measurement(const Innovation& in, const Eigen::VectorXd& r_factor = {});
  /// The estimator's state (for a checkpoint): log α, their J, r, r's
  /// weight, captures, as one vector.
  Eigen::VectorXd state() const;
  void restore(const Eigen::VectorXd& s);
  const NoiseAdaptationOptions& options() const { return options_; }

 private:
  NoiseAdaptationOptions options_;
  std::vector<double> log_scale_, J_;
  double r_ = 0, r_weight_ = 0;
  long captures_ = 0;
  double gated_mean_ = 1;
  std::vector<int> within_gate(const Innovation& in, const std::vector<int>& idx) const;
};

/// E[t | t < g²] for t ~ χ²₁: the mean square of a standard Gaussian within
/// g standard deviations (1 for g = ∞); InputError unless g > 0.
double gated_chi_squared_mean(double gate);

}  // namespace fieldsense::filter
