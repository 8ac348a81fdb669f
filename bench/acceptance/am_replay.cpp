#include "am_replay.h"

#include <Eigen/SparseLU>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <random>

#include "fieldsense/error.h"
#include "fieldsense/estimator.h"
#include "fieldsense/filter/innovation.h"
#include "fieldsense/filter/noise_adaptation.h"

namespace fieldsense::acceptance {
namespace {

using SpMat = Eigen::SparseMatrix<double>;
using Clock = std::chrono::steady_clock;

double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

Eigen::VectorXd remove_entries(const Eigen::VectorXd& x, const std::vector<int>& leaving) {
  std::vector<char> drop(static_cast<size_t>(x.size()), 0);
  for (int i : leaving) drop[static_cast<size_t>(i)] = 1;
  Eigen::VectorXd y(x.size() - static_cast<Eigen::Index>(leaving.size()));
  Eigen::Index k = 0;
  for (Eigen::Index i = 0; i < x.size(); ++i)
    if (!drop[static_cast<size_t>(i)]) y[k++] = x[i];
  return y;
}

Eigen::VectorXd append(const Eigen::VectorXd& x, const Eigen::VectorXd& tail) {
  Eigen::VectorXd y(x.size() + tail.size());
  y << x, tail;
  return y;
}

}  // namespace

AmReplayResult run_am_replay(const AmReplayOptions& o) {
  auto part = std::make_shared<const geometry::AmPart>(geometry::make_am_part(o.part));
  model::DepositionHeatModel model(part, o.model);
  const std::unique_ptr<filter::Filter> cand =
      o.candidate ? o.candidate() : std::make_unique<filter::InformationFilter>(o.sparse);
  const std::unique_ptr<filter::Filter> ref = o.reference ? o.reference() : std::make_unique<filter::DenseKalmanFilter>();
  std::mt19937_64 rng(o.seed);
  std::normal_distribution<double> normal;
  const double dt = o.model.dt;
  const int steps_per_capture = std::max(1, static_cast<int>(std::lround(o.capture_interval / dt)));
  const int total_steps = steps_per_capture * o.cycles;
  Eigen::VectorXd nominal(0), truth(0);  // the model's own trajectory (linearization point), the truth
  AmReplayResult r;
  double t = 0;
  filter::NoiseAdaptation adaptation(filter::NoiseAdaptationOptions{}, 2);
  Eigen::MatrixXd noise_since = Eigen::MatrixXd::Zero(part->points.size(), 2);
  for (int k = 1; k <= total_steps; ++k) {
    model::ModelStep s = model.step(t, t + dt, nominal);
    t += dt;
    // Leave and enter, identically for the nominal, the truth and both filters.
    nominal = append(remove_entries(nominal, s.leaving), s.entering_mean);
    Eigen::VectorXd entering_truth = s.entering_mean;
    for (Eigen::Index i = 0; i < entering_truth.size(); ++i) entering_truth[i] += std::sqrt(s.entering_var[i]) * normal(rng);
    truth = append(remove_entries(truth, s.leaving), entering_truth);
    // Points held in the state before they were laid, laid now: a fresh
    // draw from their prior (model.entering = bead).
    for (size_t a = 0; a < s.reset.size(); ++a) {
      const auto ea = static_cast<Eigen::Index>(a);
      nominal[s.reset[a]] = s.reset_mean[ea];
      truth[s.reset[a]] = s.reset_mean[ea] + std::sqrt(s.reset_var[ea]) * normal(rng);
    }
    const auto t0 = Clock::now();
    cand->remove_variables(s.leaving);
    cand->add_variables(s.entering_mean, s.entering_var);
    cand->reset_variables(s.reset, s.reset_mean, s.reset_var);
    const double ts = since(t0);
    double td = 0;
    if (o.run_reference) {
      const auto t1 = Clock::now();
      ref->remove_variables(s.leaving);
      ref->add_variables(s.entering_mean, s.entering_var);
      ref->reset_variables(s.reset, s.reset_mean, s.reset_var);
      td = since(t1);
    }
    const int n = static_cast<int>(nominal.size());
    if (n == 0) {
      nominal = s.mean;
      continue;
    }
    // The LTV system through the nominal: M x⁺ = x + u + w, u = M x̄⁺ − x̄.
    Eigen::SparseLU<SpMat> lu(s.M);
    if (lu.info() != Eigen::Success) throw NumericalError("acceptance: LU of the step matrix failed at step " + std::to_string(k));
    const Eigen::VectorXd u = s.M * s.mean - nominal;
    nominal = s.mean;
    Eigen::VectorXd w(n);
    for (int i = 0; i < n; ++i) {
      const double var = o.adaptive ? o.true_white * s.W_components(i, 0) + o.true_torch * s.W_components(i, 1) : s.W[i];
      w[i] = std::sqrt(var) * normal(rng);
    }
    truth = lu.solve(Eigen::VectorXd(truth + u + w)).eval();
    // The filters' noise: the model's, or the same learned sequence for both.
    const Eigen::VectorXd W = o.adaptive ? step_noise(s, &adaptation) : s.W;
    if (o.adaptive)
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < 2; ++j) noise_since(model.active()[static_cast<size_t>(i)], j) += adaptation.scale(j) * s.W_components(i, j);
    const auto t2 = Clock::now();
    cand->predict(s.M, W, lu.solve(Eigen::VectorXd(cand->mean() + u)).eval());
    const double tsp = since(t2);
    r.candidate_predict_seconds += tsp;
    r.candidate_seconds += ts + tsp;
    if (o.run_reference) {
      const auto t3 = Clock::now();
      ref->predict(s.M, W, lu.solve(Eigen::VectorXd(ref->mean() + u)).eval());
      td += since(t3);
    }
    r.max_n = std::max(r.max_n, n);
    if (k % steps_per_capture == 0) {
      // The view: the exterior point the reference is least sure of (the
      // paper's max-uncertainty rule); every exterior point within the
      // view radius of it is observed.
      // Only laid points count: with model.entering = bead the state also
      // holds points of the current bead not laid yet (uncoupled, in both
      // filters alike), left out of the view and of every comparison.
      const std::vector<int>& ids = model.active();
      std::vector<int> laid;
      for (int i = 0; i < n; ++i)
        if (part->deposited(ids[static_cast<size_t>(i)], t)) laid.push_back(i);
      const auto on_laid = [&](const Eigen::VectorXd& v) {
        Eigen::VectorXd out(static_cast<Eigen::Index>(laid.size()));
        for (size_t a = 0; a < laid.size(); ++a) out[static_cast<Eigen::Index>(a)] = v[laid[a]];
        return out;
      };
      const auto exterior = [&](int i) { return part->exterior(ids[static_cast<size_t>(i)], t); };
      const Eigen::VectorXd var = o.run_reference ? ref->marginal_variances() : cand->marginal_variances();
      int target = -1;
      for (int i = 0; i < n; ++i)
        if (exterior(i) && (target < 0 || var[i] > var[target])) target = i;
      std::vector<Eigen::Triplet<double>> c;
      if (target >= 0) {
        const Eigen::Vector3d pt = part->points.p_WP.row(ids[static_cast<size_t>(target)]).transpose();
        for (int i = 0; i < n; ++i) {
          const int id = ids[static_cast<size_t>(i)];
          if (exterior(i) && (part->points.p_WP.row(id).transpose() - pt).norm() <= o.view_radius)
            c.emplace_back(static_cast<int>(c.size()), i, 1.0);
        }
      }
      SpMat C(static_cast<Eigen::Index>(c.size()), n);
      C.setFromTriplets(c.begin(), c.end());
      const Eigen::VectorXd V = Eigen::VectorXd::Constant(C.rows(), o.noise_std * o.noise_std + (o.adaptive ? adaptation.measurement_variance() : 0.0));
      Eigen::VectorXd z = C * truth;
      for (Eigen::Index i = 0; i < z.size(); ++i) z[i] += o.noise_std * normal(rng);
      // The adaptation learns from the reference filter's innovation.
      filter::Innovation innov;
      const filter::Filter& reference = o.run_reference ? *ref : *cand;
      if (o.adaptive && C.rows() > 0) {
        innov = filter::innovation(reference, C, V, z);
        std::vector<int> group(static_cast<size_t>(C.rows()));
        for (int k2 = 0; k2 < C.outerSize(); ++k2)
          for (SpMat::InnerIterator it(C, k2); it; ++it) noise_since.row(ids[static_cast<size_t>(k2)]).maxCoeff(&group[static_cast<size_t>(it.row())]);
        adaptation.observe(innov, group);
        noise_since.setZero();
      }
      const auto t4 = Clock::now();
      cand->update(C, V, z);
      const double tsu = since(t4);
      r.candidate_update_seconds += tsu;
      r.candidate_seconds += tsu;
      CycleRecord rec;
      rec.time = t;
      const int nl = static_cast<int>(laid.size());
      rec.n = nl;
      rec.observed = static_cast<int>(C.rows());
      // The NEES over the laid points: the points held for later are
      // independent of them in both filters, so the full NEES with their
      // truth set to the filter's mean is the laid points' own.
      const auto laid_truth = [&](const filter::Filter& f) {
        Eigen::VectorXd x = f.mean();
        for (int i : laid) x[i] = truth[i];
        return x;
      };
      rec.nees_candidate = cand->nees(laid_truth(*cand));
      rec.nees_lo = filter::chi_squared_quantile(nl, 0.025);
      rec.nees_hi = filter::chi_squared_quantile(nl, 0.975);
      if (o.run_reference) {
        const auto t5 = Clock::now();
        ref->update(C, V, z);
        td += since(t5);
        const Eigen::VectorXd ss = on_laid(cand->marginal_variances()).cwiseSqrt(), se = on_laid(ref->marginal_variances()).cwiseSqrt();
        const Eigen::ArrayXd ratio = ss.array() / se.array();
        rec.mean_rel = (ratio - 1).abs().mean();
        rec.max_rel = (ratio - 1).abs().maxCoeff();
        rec.min_ratio = ratio.minCoeff();
        rec.mean_err = ((on_laid(cand->mean()) - on_laid(ref->mean())).array().abs() / se.array()).mean();
        rec.nees_reference = ref->nees(laid_truth(*ref));
        r.worst_mean_rel = std::max(r.worst_mean_rel, rec.mean_rel);
        r.worst_max_rel = std::max(r.worst_max_rel, rec.max_rel);
        r.worst_min_ratio = std::min(r.worst_min_ratio, rec.min_ratio);
        r.worst_mean_err = std::max(r.worst_mean_err, rec.mean_err);
        if (o.compare_covariance) {
          const Eigen::MatrixXd Pr = ref->covariance_block(laid), Pc = cand->covariance_block(laid);
          r.worst_covariance_rel = std::max(r.worst_covariance_rel, (Pc - Pr).cwiseAbs().maxCoeff() / Pr.cwiseAbs().maxCoeff());
          r.worst_mean_diff = std::max(r.worst_mean_diff, (on_laid(cand->mean()) - on_laid(ref->mean())).cwiseAbs().maxCoeff() /
                                                              on_laid(ref->mean()).cwiseAbs().maxCoeff());
        }
        r.nees_in_band_reference += rec.nees_reference >= rec.nees_lo && rec.nees_reference <= rec.nees_hi;
      }
      r.nees_in_band_candidate += rec.nees_candidate >= rec.nees_lo && rec.nees_candidate <= rec.nees_hi;
      if (o.adaptive && innov.dof() > 0) adaptation.observe_measurement(innov);
      r.cycles.push_back(rec);
    }
    r.reference_seconds += td;
  }
  r.steps = total_steps;
  r.simulated_seconds = t;
  if (const auto* sparse = dynamic_cast<const filter::InformationFilter*>(cand.get())) r.sparse_summary = sparse->summary();
  r.learned_white = adaptation.scale(0), r.learned_torch = adaptation.scale(1);
  if (o.inspect_candidate) o.inspect_candidate(*cand);
  return r;
}

}  // namespace fieldsense::acceptance
