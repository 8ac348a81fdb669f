#include "fieldsense/filter/noise_adaptation.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "fieldsense/error.h"

namespace fieldsense::filter {

double gated_chi_squared_mean(double gate) {
  if (!(gate > 0)) throw InputError("gated_chi_squared_mean: gate = " + std::to_string(gate) + " must be > 0");
  if (!std::isfinite(gate)) return 1;
  // t f₁(t) = f₃(t) for the χ² densities, so E[t; t < a] = F₃(a), with
  // F₁(a) = erf(√(a/2)) and F₃(a) = F₁(a) − √(2a/π) e^(−a/2).
  const double a = gate * gate, F1 = std::erf(std::sqrt(0.5 * a));
  return (F1 - std::sqrt(2 * a / std::numbers::pi) * std::exp(-0.5 * a)) / F1;
}

void NoiseAdaptationOptions::validate() const {
  check_fields("model", *this);
  if (!(min_scale > 0 && min_scale <= 1))
    throw InputError("adaptive min_scale = " + number_text(min_scale) + ": must be in (0, 1]");
  if (!(max_scale >= 1 && max_scale < kInf)) throw InputError("adaptive max_scale = " + number_text(max_scale) + ": must be finite and ≥ 1");
  if (!(gate == 0 || gate >= 1))
    throw InputError("model.adaptive_gate = " + number_text(gate) + ": must be 0 (no gate) or ≥ 1 (standard deviations)");
  // What only the learning uses: refused rather than ignored when nothing is learned.
  const NoiseAdaptationOptions defaults;
  const auto learning_only = [&](const char* key, bool differs, const std::string& value) {
    if (!enabled && differs)
      throw InputError(std::string("model.") + key + " = " + value + ": applies with model.adaptive = true only (nothing is learned)");
  };
  learning_only("adaptive_forgetting", forgetting != defaults.forgetting, number_text(forgetting));
  learning_only("adaptive_max_change", max_change != defaults.max_change, number_text(max_change));
  learning_only("adaptive_measurement", measurement != defaults.measurement, measurement ? "true" : "false");
  learning_only("adaptive_gate", gate != defaults.gate, number_text(gate));
}

NoiseAdaptation::NoiseAdaptation(const NoiseAdaptationOptions& options, int components) : options_(options) {
  options_.validate();
  if (components < 1) throw InputError("NoiseAdaptation: " + std::to_string(components) + " noise components; at least 1");
  log_scale_.assign(static_cast<size_t>(components), 0.0);
  J_.assign(static_cast<size_t>(components), 0.0);
  r_ = options_.initial_measurement;
  gated_mean_ = options_.gate > 0 ? gated_chi_squared_mean(options_.gate) : 1.0;
}

namespace {

void check_fits(const Innovation& in, const char* who) {
  const Eigen::Index m = in.nu.size();
  if (in.D.rows() != m || in.D.cols() != m || in.V.size() != m)
    throw InputError(std::string(who) + ": the innovation's D (" + std::to_string(in.D.rows()) + " × " + std::to_string(in.D.cols()) +
                     ") and V (" + std::to_string(in.V.size()) + ") do not fit its " + std::to_string(m) + " measurements");
}

}  // namespace

std::vector<int> NoiseAdaptation::within_gate(const Innovation& in, const std::vector<int>& idx) const {
  if (!(options_.gate > 0)) return idx;
  const double a = options_.gate * options_.gate;
  std::vector<int> kept;
  for (int i : idx)
    if (in.nu[i] * in.nu[i] < a * (in.D(i, i) + in.V[i])) kept.push_back(i);
  return kept;
}

Eigen::VectorXd NoiseAdaptation::noise(const Eigen::MatrixXd& W) const {
  if (W.cols() != components())
    throw InputError("NoiseAdaptation::noise: " + std::to_string(W.cols()) + " noise components, expected " + std::to_string(components()));
  Eigen::VectorXd a(components());
  for (int j = 0; j < components(); ++j) a[j] = scale(j);
  return W * a;
}

void NoiseAdaptation::observe(const Innovation& in, const std::vector<int>& group) {
  const Eigen::Index m = in.nu.size();
  if (static_cast<Eigen::Index>(group.size()) != m)
    throw InputError("NoiseAdaptation::observe: " + std::to_string(group.size()) + " groups for " + std::to_string(m) + " measurements");
  ++captures_;
  if (m == 0 || !options_.enabled) return;
  check_fits(in, "NoiseAdaptation::observe");
  for (int j = 0; j < components(); ++j) {
    std::vector<int> idx;
    for (Eigen::Index i = 0; i < m; ++i)
      if (group[static_cast<size_t>(i)] == j) idx.push_back(static_cast<int>(i));
    idx = within_gate(in, idx);
    if (idx.empty()) continue;
    const Eigen::MatrixXd D = in.D(idx, idx);
    Eigen::MatrixXd S = D;
    S.diagonal() += in.V(idx);
    const Eigen::LLT<Eigen::MatrixXd> llt(S);
    if (llt.info() != Eigen::Success) throw NumericalError("NoiseAdaptation: S is not positive definite");
    // Within the gate a Gaussian innovation's νᵢ²/Sᵢᵢ has mean gated_mean_:
    // ν / √gated_mean_ keeps the true α a fixed point.
    const Eigen::VectorXd u = llt.solve(Eigen::VectorXd(in.nu(idx) / std::sqrt(gated_mean_)));
    const Eigen::MatrixXd SiD = llt.solve(D);
    const double I = 0.5 * SiD.cwiseProduct(SiD.transpose()).sum();  // ½ tr(S⁻¹D S⁻¹D)
    const double g = 0.5 * (u.dot(D * u) - SiD.trace());
    if (!(I > 0) || !std::isfinite(g)) continue;
    double& J = J_[static_cast<size_t>(j)];
    J = options_.forgetting * J + I;
    const double limit = std::log(options_.max_change);
    double& ls = log_scale_[static_cast<size_t>(j)];
    ls = std::clamp(ls + std::clamp(g / J, -limit, limit), std::log(options_.min_scale), std::log(options_.max_scale));
  }
}

void NoiseAdaptation::observe_measurement(const Innovation& in, const Eigen::VectorXd& r_factor) {
  const Eigen::Index m = in.nu.size();
  if (m == 0 || !options_.enabled || !options_.measurement) return;
  check_fits(in, "NoiseAdaptation::observe_measurement");
  if (r_factor.size() != 0 && (r_factor.size() != m || !r_factor.allFinite() || !(r_factor.minCoeff() >= 1)))
    throw InputError("NoiseAdaptation::observe_measurement: " + std::to_string(r_factor.size()) + " factors on r for " +
                     std::to_string(m) + " measurements (each finite and ≥ 1)");
  std::vector<int> all(static_cast<size_t>(m));
  for (Eigen::Index i = 0; i < m; ++i) all[static_cast<size_t>(i)] = static_cast<int>(i);
  const std::vector<int> idx = within_gate(in, all);
  if (idx.empty()) return;
  // The kept measurements' own update: residual e = V ∘ S⁻¹ν on them alone,
  // so a gated-out one's innovation does not reach the others' through S.
  Eigen::MatrixXd S = in.D(idx, idx);
  S.diagonal() += in.V(idx);
  const Eigen::LLT<Eigen::MatrixXd> llt(S);
  if (llt.info() != Eigen::Success) throw NumericalError("NoiseAdaptation::observe_measurement: S is not positive definite");
  const Eigen::VectorXd nu = in.nu(idx), V = in.V(idx);
  const Eigen::VectorXd e = V.cwiseProduct(llt.solve(nu));
  const double n = static_cast<double>(idx.size());
  const double f = r_factor.size() ? r_factor(idx).mean() : 1.0;
  const double r_k = (e.dot(nu) / n / gated_mean_ - (V.mean() - r_ * f)) / f;
  if (!std::isfinite(r_k)) return;
  const double w = options_.forgetting * r_weight_;
  r_weight_ = w + n;
  r_ = std::max(0.0, (w * r_ + n * r_k) / r_weight_);
}

Eigen::VectorXd NoiseAdaptation::state() const {
  const int K = components();
  Eigen::VectorXd s(2 * K + 3);
  for (int j = 0; j < K; ++j) s[j] = log_scale_[static_cast<size_t>(j)], s[K + j] = J_[static_cast<size_t>(j)];
  s[2 * K] = r_, s[2 * K + 1] = r_weight_, s[2 * K + 2] = static_cast<double>(captures_);
  return s;
}

void NoiseAdaptation::restore(const Eigen::VectorXd& s) {
  const int K = components();
  if (s.size() != 2 * K + 3 || !s.allFinite() || s[2 * K] < 0 || s[2 * K + 1] < 0 || s[2 * K + 2] < 0)
    throw InputError("NoiseAdaptation::restore: the state (" + std::to_string(s.size()) + " entries) does not fit " + std::to_string(K) +
                     " noise components");
  for (int j = 0; j < K; ++j) log_scale_[static_cast<size_t>(j)] = s[j], J_[static_cast<size_t>(j)] = s[K + j];
  r_ = s[2 * K], r_weight_ = s[2 * K + 1], captures_ = static_cast<long>(s[2 * K + 2]);
}

}  // namespace fieldsense::filter
