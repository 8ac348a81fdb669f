// Can the belief be held as a stationary prior minus a low-rank deficit,
// P = P* − D, rank D ≤ r, on the AM scenario's own model? A dense study
// (exact arithmetic on everything but the truncation) on the AM replay
// (bench/acceptance/am_replay.h): the reference is the exact dense filter;
// the candidate is the same dense filter whose covariance, after every
// prediction, is projected onto "P*_k minus a symmetric rank-r deficit"
// (the r eigenpairs of D = P*_k − P of largest magnitude kept). P*_k is the
// stationary covariance of the step's own M_k under the noise
// W* = w/C (C the lumped capacities read off M: C·M is symmetric), whose
// precision is exactly sparse, Y* = C (M² − I) / w (M's 2-ring), with w
// the median of W_i·C_i (the white noise where the capacities are
// uniform). A deficit method's per-step cost is that of r solves with M and
// a rank-r recompression; the study measures the r that keeps the
// accuracy bars, and how far the real model is from the identity that makes
// P* sparse:
//   * identity residual  max |M P* Mᵀ − P* − W*| / max W*  (should be ≈ 1e-12),
//   * noise mismatch     max |W − W*| / max W             (torch noise, capacities),
//   * increment rank     the numerical rank (1e-8 of the largest) of what the
//     model adds to D in one step beyond M⁻¹ D M⁻ᵀ: P*_{k+1} − M⁻¹(P*_k + W)M⁻ᵀ,
//     steps whose state size did not change (what an exact deficit
//     filter would have to append every step),
//   * the deficit's spectrum at each capture: how many |λ| exceed 1e-2, 1e-4
//     and 1e-6 of the largest; its most negative eigenvalue relative to the
//     largest (D ⪰ 0 would make truncation conservative).
//
// With --lattice N: the low-rank filter itself, its deficit capped at r
// columns, against the dense filter on a time-invariant lattice (below).
//
//   deficit_study [--small] [--cycles N] [--interval S] [--footprint L W] [--layers L] [--ranks 50,100,200,400]
//   deficit_study --lattice N [--steps K] [--q Q] [--cycles N] [--ranks …]
#include <Eigen/Dense>
#include <Eigen/SparseLU>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "acceptance/am_replay.h"
#include "support/lattice_step.h"
#include "fieldsense/blas.h"
#include "fieldsense/error.h"
#include "fieldsense/filter/belief.h"
#include "fieldsense/filter/dense_kalman_filter.h"
#include "fieldsense/filter/statistics.h"

namespace {

using namespace fieldsense;
using Eigen::MatrixXd;
using Eigen::VectorXd;

struct Stats {
  double identity_residual = 0, noise_mismatch = 0;
  int increment_rank_max = 0;
  double increment_rank_sum = 0, increment_loose_sum = 0;
  int increment_steps = 0;
  int above_2 = 0, above_4 = 0, above_6 = 0;  // worst capture
  double most_negative = 0;                   // min λ / max |λ|, worst
  double dropped_rel = 0;                     // worst max |dropped diag| / P_ii after projection
};

// The stationary covariance of x⁺ = M⁻¹(x + w), w ~ N(0, w/C), for the
// rows M couples; rows that are identity (points held, uncoupled) get
// `held` on the diagonal. Returns P* and W*.
std::pair<MatrixXd, VectorXd> stationary(const MatrixXd& M, const VectorXd& W, const VectorXd& held) {
  const Eigen::Index n = M.rows();
  VectorXd C = VectorXd::Constant(n, -1);
  std::vector<int> component(static_cast<size_t>(n), -1);
  int components = 0;
  for (Eigen::Index s = 0; s < n; ++s) {
    if (C[s] > 0) continue;
    C[s] = 1;
    component[static_cast<size_t>(s)] = components;
    std::vector<Eigen::Index> stack{s};
    while (!stack.empty()) {
      const Eigen::Index i = stack.back();
      stack.pop_back();
      for (Eigen::Index j = 0; j < n; ++j)
        if (j != i && M(i, j) != 0 && C[j] < 0) {
          C[j] = C[i] * M(i, j) / M(j, i);
          component[static_cast<size_t>(j)] = components;
          stack.push_back(j);
        }
    }
    ++components;
  }
  std::vector<char> coupled(static_cast<size_t>(n), 0);
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < n; ++j)
      if ((i == j && std::abs(M(i, i) - 1) > 1e-14) || (i != j && M(i, j) != 0)) coupled[static_cast<size_t>(i)] = 1;
  // w per component: the median of W_i C_i over its coupled rows.
  VectorXd w = VectorXd::Zero(components);
  for (int c = 0; c < components; ++c) {
    std::vector<double> v;
    for (Eigen::Index i = 0; i < n; ++i)
      if (component[static_cast<size_t>(i)] == c && coupled[static_cast<size_t>(i)]) v.push_back(W[i] * C[i]);
    if (v.empty()) continue;
    std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
    w[c] = v[v.size() / 2];
  }
  std::vector<Eigen::Index> on;
  for (Eigen::Index i = 0; i < n; ++i)
    if (coupled[static_cast<size_t>(i)]) on.push_back(i);
  const auto m = static_cast<Eigen::Index>(on.size());
  MatrixXd Mc(m, m), Y(m, m);
  for (Eigen::Index a = 0; a < m; ++a)
    for (Eigen::Index b = 0; b < m; ++b) Mc(a, b) = M(on[static_cast<size_t>(a)], on[static_cast<size_t>(b)]);
  const MatrixXd M2 = Mc * Mc - MatrixXd::Identity(m, m);
  for (Eigen::Index a = 0; a < m; ++a) {
    const Eigen::Index i = on[static_cast<size_t>(a)];
    Y.row(a) = C[i] * M2.row(a) / w[component[static_cast<size_t>(i)]];
  }
  Y = 0.5 * (Y + Y.transpose()).eval();
  Eigen::LLT<MatrixXd> llt(Y);
  if (llt.info() != Eigen::Success) throw NumericalError("deficit_study: Y* = C(M² − I)/w is not positive definite");
  const MatrixXd Pc = llt.solve(MatrixXd::Identity(m, m));
  MatrixXd P = MatrixXd::Zero(n, n);
  VectorXd Wref = VectorXd::Zero(n);
  for (Eigen::Index a = 0; a < m; ++a) {
    const Eigen::Index i = on[static_cast<size_t>(a)];
    Wref[i] = w[component[static_cast<size_t>(i)]] / C[i];
    for (Eigen::Index b = 0; b < m; ++b) P(i, on[static_cast<size_t>(b)]) = Pc(a, b);
  }
  for (Eigen::Index i = 0; i < n; ++i)
    if (!coupled[static_cast<size_t>(i)]) P(i, i) = held[i];
  return {P, Wref};
}

// The dense filter with its covariance projected onto P* − (rank-r deficit)
// after every prediction.
class DeficitProjection final : public filter::Filter {
 public:
  DeficitProjection(int rank, std::shared_ptr<Stats> stats) : rank_(rank), stats_(std::move(stats)) {}
  int size() const override { return base_.size(); }
  const VectorXd& mean() const override { return base_.mean(); }
  // The reference follows the state's changes as the covariance does (rows
  // dropped; entering and reset points independent at their prior), so
  // that the increment below is what the model adds in one step.
  void add_variables(const VectorXd& m, const VectorXd& v) override {
    base_.add_variables(m, v);
    const Eigen::Index n = last_ref_.rows(), k = v.size();
    MatrixXd R = MatrixXd::Zero(n + k, n + k);
    R.topLeftCorner(n, n) = last_ref_;
    R.bottomRightCorner(k, k) = v.asDiagonal();
    last_ref_ = R;
  }
  void remove_variables(const std::vector<int>& idx) override {
    base_.remove_variables(idx);
    if (idx.empty()) return;
    const std::vector<int> keep = filter::kept_entries(idx, static_cast<int>(last_ref_.rows()));
    MatrixXd R(keep.size(), keep.size());
    for (size_t a = 0; a < keep.size(); ++a)
      for (size_t b = 0; b < keep.size(); ++b) R(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(b)) = last_ref_(keep[a], keep[b]);
    last_ref_ = R;
  }
  void reset_variables(const std::vector<int>& idx, const VectorXd& m, const VectorXd& v) override {
    base_.reset_variables(idx, m, v);
    for (size_t a = 0; a < idx.size(); ++a) {
      last_ref_.row(idx[a]).setZero(), last_ref_.col(idx[a]).setZero();
      last_ref_(idx[a], idx[a]) = v[static_cast<Eigen::Index>(a)];
    }
  }
  void predict(const Eigen::SparseMatrix<double>& M, const VectorXd& W, const VectorXd& mean) override {
    base_.predict(M, W, mean);
    const MatrixXd Md(M);
    const MatrixXd& P = base_.covariance();
    auto [Ps, Ws] = stationary(Md, W, P.diagonal());
    const Eigen::Index n = P.rows();
    const Eigen::PartialPivLU<MatrixXd> lu(Md);
    // The identity and the noise mismatch.
    const MatrixXd res = Md * Ps * Md.transpose() - Ps - MatrixXd(Ws.asDiagonal());
    double res_held = 0;  // identity rows: P* there is the held variance, not stationary
    for (Eigen::Index i = 0; i < n; ++i)
      if (Ws[i] == 0) res_held = std::max(res_held, res.row(i).cwiseAbs().maxCoeff());
    if (Ws.maxCoeff() > 0) {
      double r = 0;
      for (Eigen::Index i = 0; i < n; ++i)
        for (Eigen::Index j = 0; j < n; ++j)
          if (Ws[i] > 0 && Ws[j] > 0) r = std::max(r, std::abs(res(i, j)));
      stats_->identity_residual = std::max(stats_->identity_residual, r / Ws.maxCoeff());
      double mis = 0;
      for (Eigen::Index i = 0; i < n; ++i)
        if (Ws[i] > 0) mis = std::max(mis, std::abs(W[i] - Ws[i]));
      stats_->noise_mismatch = std::max(stats_->noise_mismatch, mis / W.maxCoeff());
    }
    // What one step adds to an exact deficit beyond M⁻¹ D M⁻ᵀ.
    if (last_ref_.rows() == n && n > 0) {
      const MatrixXd Mi = lu.inverse();
      const MatrixXd E = Ps - Mi * (last_ref_ + MatrixXd(W.asDiagonal())) * Mi.transpose();
      const Eigen::SelfAdjointEigenSolver<MatrixXd> es(0.5 * (E + E.transpose()), Eigen::EigenvaluesOnly);
      const double top = es.eigenvalues().cwiseAbs().maxCoeff();
      const int rank = static_cast<int>((es.eigenvalues().array().abs() > 1e-8 * top).count());
      const int loose = static_cast<int>((es.eigenvalues().array().abs() > 1e-4 * top).count());
      stats_->increment_rank_max = std::max(stats_->increment_rank_max, rank);
      stats_->increment_rank_sum += rank;
      stats_->increment_loose_sum += loose;
      ++stats_->increment_steps;
    }
    last_ref_ = Ps;
    // The projection: P* minus the r largest-magnitude eigenpairs of D.
    const MatrixXd D = Ps - P;
    const Eigen::SelfAdjointEigenSolver<MatrixXd> es(0.5 * (D + D.transpose()));
    const VectorXd& lambda = es.eigenvalues();
    std::vector<Eigen::Index> order(static_cast<size_t>(n));
    for (Eigen::Index i = 0; i < n; ++i) order[static_cast<size_t>(i)] = i;
    std::sort(order.begin(), order.end(), [&](Eigen::Index a, Eigen::Index b) { return std::abs(lambda[a]) > std::abs(lambda[b]); });
    const auto keep = std::min<Eigen::Index>(rank_, n);
    MatrixXd U(n, keep);
    VectorXd s(keep);
    for (Eigen::Index a = 0; a < keep; ++a) U.col(a) = es.eigenvectors().col(order[static_cast<size_t>(a)]), s[a] = lambda[order[static_cast<size_t>(a)]];
    const MatrixXd Pr = Ps - U * s.asDiagonal() * U.transpose();
    for (Eigen::Index i = 0; i < n; ++i)
      stats_->dropped_rel = std::max(stats_->dropped_rel, std::abs(Pr(i, i) - P(i, i)) / P(i, i));
    Eigen::LLT<MatrixXd> llt(Pr);
    if (llt.info() != Eigen::Success) throw NumericalError("deficit_study: the rank-" + std::to_string(rank_) + " projection is not positive definite");
    base_.restore(base_.mean(), Pr);
    spectrum_ = lambda;
  }
  void update(const Eigen::SparseMatrix<double>& C, const VectorXd& V, const VectorXd& z) override {
    // The deficit's spectrum just before the capture.
    if (spectrum_.size() > 0) {
      const double top = spectrum_.cwiseAbs().maxCoeff();
      stats_->above_2 = std::max(stats_->above_2, static_cast<int>((spectrum_.array().abs() > 1e-2 * top).count()));
      stats_->above_4 = std::max(stats_->above_4, static_cast<int>((spectrum_.array().abs() > 1e-4 * top).count()));
      stats_->above_6 = std::max(stats_->above_6, static_cast<int>((spectrum_.array().abs() > 1e-6 * top).count()));
      stats_->most_negative = std::min(stats_->most_negative, spectrum_.minCoeff() / top);
    }
    base_.update(C, V, z);
  }
  VectorXd marginal_variances() const override { return base_.marginal_variances(); }
  MatrixXd covariance_block(const std::vector<int>& i) const override { return base_.covariance_block(i); }
  double log_det_information() const override { return base_.log_det_information(); }
  double nees(const VectorXd& x) const override { return base_.nees(x); }
  MatrixXd covariance_times(const MatrixXd& R) const override { return base_.covariance_times(R); }
  void shift_mean(const VectorXd& d) override { base_.shift_mean(d); }
  std::unique_ptr<filter::Filter> clone() const override { return std::make_unique<DeficitProjection>(*this); }
  filter::FilterState checkpoint() const override { return base_.checkpoint(); }
  void restore(const filter::FilterState& s) override { base_.restore(s); }

 private:
  int rank_;
  std::shared_ptr<Stats> stats_;
  filter::DenseKalmanFilter base_;
  MatrixXd last_ref_;
  VectorXd spectrum_;
};


// The low-rank filter (filter::LowRankFilter, its deficit capped at r
// columns, tolerance 1e-12) on the time-invariant lattice against the
// exact dense filter, both started at the stationary P*, whose noise ω C⁻¹
// is the lattice's white noise (uniform capacities): a 12 × 12 window of the top layer,
// 3 K noise, every `interval` steps at a pseudo-random place; truth drawn
// from the model. Printed per rank: the worst capture's σ errors after 5
// captures, the mean error, NEES in the band (both filters).
void lattice_study(int n_request, const std::vector<int>& ranks, int captures, int interval, double q) {
  const Eigen::SparseMatrix<double> M = bench::lattice_step(n_request, 4);
  const int n = static_cast<int>(M.rows()), side = static_cast<int>(std::lround(std::sqrt(n / 4.0)));
  const double dt = 0.15, V = 9;
  std::printf("lattice %d × %d × 4 (n = %d), q = %.0f K²/s, a 12 × 12 view every %d steps, %d captures\n", side, side, n, q,
              interval, captures);
  std::printf("%6s %10s %10s %9s %10s %8s %8s %12s\n", "rank", "mean|σ-1|", "max|σ-1|", "min σ/σe", "mean|Δx|", "NEES_p",
              "NEES_d", "max columns");
  for (int rank : ranks) {
    const VectorXd W = VectorXd::Constant(n, q * dt);
    filter::LowRankOptions capped;
    capped.tolerance = 1e-12, capped.max_rank = rank;
    filter::LowRankFilter proto(capped);
    filter::FilterState start;  // P = P*: the reference of M and W, no deficit
    start.kind = "lowrank";
    start.mean = VectorXd::Zero(n);
    start.covariance.resize(n + 1, 0);
    start.information = M, start.noise = W;
    start.reference.resize(n, 2);
    for (int i = 0; i < n; ++i) start.reference(i, 0) = i, start.reference(i, 1) = 0;
    start.random_state = "0";
    proto.restore(start);
    std::vector<int> all(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) all[static_cast<size_t>(i)] = i;
    filter::DenseKalmanFilter dense;
    const MatrixXd P0 = proto.covariance_block(all);
    dense.restore(VectorXd::Zero(n), 0.5 * (P0 + P0.transpose()));
    std::mt19937_64 rng(7);
    std::normal_distribution<double> normal;
    const Eigen::LLT<MatrixXd> l0(dense.covariance());
    VectorXd e(n);
    for (int i = 0; i < n; ++i) e[i] = normal(rng);
    VectorXd truth = l0.matrixL() * e;
    Eigen::SparseLU<Eigen::SparseMatrix<double>> lu(M);
    double worst_mean = 0, worst_max = 0, worst_min = 1, worst_err = 0;
    int in_p = 0, in_d = 0, counted = 0, max_cols = 0;
    std::uniform_int_distribution<int> corner(0, side - 12);
    for (int c = 1; c <= captures; ++c) {
      for (int k = 0; k < interval; ++k) {
        for (int i = 0; i < n; ++i) e[i] = std::sqrt(W[i]) * normal(rng);
        truth = lu.solve(VectorXd(truth + e));
        proto.predict(M, W, lu.solve(proto.mean()));
        dense.predict(M, W, lu.solve(dense.mean()));
      }
      const int i0 = corner(rng), j0 = corner(rng);
      std::vector<int> obs;
      for (int j = j0; j < j0 + 12; ++j)
        for (int i = i0; i < i0 + 12; ++i) obs.push_back(i + side * (j + side * 3));
      VectorXd z(static_cast<Eigen::Index>(obs.size()));
      std::vector<Eigen::Triplet<double>> t;
      for (size_t a = 0; a < obs.size(); ++a) {
        z[static_cast<Eigen::Index>(a)] = truth[obs[a]] + 3 * normal(rng);
        t.emplace_back(static_cast<int>(a), obs[a], 1.0);
      }
      Eigen::SparseMatrix<double> Cm(static_cast<Eigen::Index>(obs.size()), n);
      Cm.setFromTriplets(t.begin(), t.end());
      proto.update(Cm, VectorXd::Constant(z.size(), V), z);
      dense.update(Cm, VectorXd::Constant(z.size(), V), z);
      max_cols = std::max(max_cols, proto.rank());
      if (c <= 5) continue;
      const Eigen::ArrayXd ratio = proto.marginal_variances().cwiseSqrt().array() / dense.marginal_variances().cwiseSqrt().array();
      worst_mean = std::max(worst_mean, (ratio - 1).abs().mean());
      worst_max = std::max(worst_max, (ratio - 1).abs().maxCoeff());
      worst_min = std::min(worst_min, ratio.minCoeff());
      worst_err = std::max(worst_err, ((proto.mean() - dense.mean()).array().abs() / dense.marginal_variances().cwiseSqrt().array()).mean());
      const double lo = filter::chi_squared_quantile(n, 0.025), hi = filter::chi_squared_quantile(n, 0.975);
      const double np = proto.nees(truth);
      const double nd = dense.nees(truth);
      in_p += np >= lo && np <= hi, in_d += nd >= lo && nd <= hi, ++counted;
    }
    std::printf("%6d %10.5f %10.5f %9.5f %10.5f %5d/%-2d %5d/%-2d %12d\n", rank, worst_mean, worst_max, worst_min, worst_err, in_p,
                counted, in_d, counted, max_cols);
    std::fflush(stdout);
  }
}

}  // namespace

int main(int argc, char** argv) {
  acceptance::AmReplayOptions o;
  o.cycles = 20;
  std::vector<int> ranks{50, 100, 200, 400};
  int lattice = 0, interval = 40;
  double q = 1300;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--small") {
      o.part.outer_length = 0.030, o.part.outer_width = 0.020, o.part.beads_per_layer = 1, o.part.layers = 10;
      o.capture_interval = 1.5, o.view_radius = 0.01;
    } else if (a == "--cycles" && i + 1 < argc) {
      o.cycles = std::atoi(argv[++i]);
    } else if (a == "--interval" && i + 1 < argc) {
      o.capture_interval = std::atof(argv[++i]);
    } else if (a == "--footprint" && i + 2 < argc) {
      o.part.outer_length = std::atof(argv[++i]), o.part.outer_width = std::atof(argv[++i]);
    } else if (a == "--layers" && i + 1 < argc) {
      o.part.layers = std::atoi(argv[++i]);
    } else if (a == "--lattice" && i + 1 < argc) {
      lattice = std::atoi(argv[++i]);
    } else if (a == "--steps" && i + 1 < argc) {
      interval = std::atoi(argv[++i]);
    } else if (a == "--q" && i + 1 < argc) {
      q = std::atof(argv[++i]);
    } else if (a == "--ranks" && i + 1 < argc) {
      ranks.clear();
      std::stringstream ss(argv[++i]);
      for (std::string t; std::getline(ss, t, ',');) ranks.push_back(std::stoi(t));
    } else {
      std::fprintf(stderr, "usage: deficit_study [--lattice N [--steps K] [--q Q]] [--small] [--cycles N] [--interval S] [--footprint L W (m)] [--layers L] [--ranks r1,r2,...]\n");
      return 2;
    }
  }
  set_blas_threads(1);
  if (lattice > 0) {
    lattice_study(lattice, ranks, o.cycles, interval, q);
    return 0;
  }
  std::printf("%6s %6s %10s %10s %9s %10s %6s %9s %9s %12s %5s %5s %5s %5s %9s %9s\n", "rank", "max_n", "mean|σ-1|", "max|σ-1|",
              "min σ/σe", "mean|Δx|", "NEES", "identity", "W-W*", "incr e-8", "e-4", "e-2", "e-4", "e-6", "min λ/|λ|", "dropped");
  for (int rank : ranks) {
    auto stats = std::make_shared<Stats>();
    o.candidate = [rank, stats] { return std::make_unique<DeficitProjection>(rank, stats); };
    const acceptance::AmReplayResult r = acceptance::run_am_replay(o);
    std::printf("%6d %6d %10.5f %10.5f %9.5f %10.5f %3d/%-2zu %9.2e %9.2e %4d/%-7.1f %5.1f %5d %5d %5d %9.2e %9.2e\n", rank, r.max_n,
                r.worst_mean_rel, r.worst_max_rel, r.worst_min_ratio, r.worst_mean_err, r.nees_in_band_candidate, r.cycles.size(),
                stats->identity_residual, stats->noise_mismatch, stats->increment_rank_max,
                stats->increment_steps ? stats->increment_rank_sum / stats->increment_steps : 0.0,
                stats->increment_steps ? stats->increment_loose_sum / stats->increment_steps : 0.0, stats->above_2, stats->above_4,
                stats->above_6, stats->most_negative, stats->dropped_rel);
    std::fflush(stdout);
  }
  return 0;
}
