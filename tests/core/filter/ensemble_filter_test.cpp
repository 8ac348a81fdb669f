// The localized ensemble filter against independent references: the exact
// dense Kalman filter on the same model and measurements (its covariance
// the limit of the ensemble's as N grows, at the Monte Carlo rate N^-½),
// and Gaspari & Cohn's (1999, Eq. 4.10) taper written out here.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <vector>

#include "chain_model.h"
#include "fieldsense/error.h"
#include "fieldsense/filter/filter.h"

namespace fieldsense::filter {
namespace {

using SpMat = Eigen::SparseMatrix<double>;

// A chain of n cells: prior, four predictions, a capture of every third
// cell, four more predictions, a capture of the cells in between.
template <typename F>
void drive(F& f, int n) {
  f.add_variables(Eigen::VectorXd::LinSpaced(n, 800, 1200), Eigen::VectorXd::Constant(n, 400.0));
  const SpMat M = testing::chain_step(n, 0.8, 0.02);
  const Eigen::VectorXd W = Eigen::VectorXd::Constant(n, 9.0);
  for (int capture = 0; capture < 2; ++capture) {
    for (int s = 0; s < 4; ++s) f.predict(M, W, f.mean() * 0.999);
    std::vector<int> seen;
    for (int i = capture; i < n; i += 3) seen.push_back(i);
    const auto m = static_cast<Eigen::Index>(seen.size());
    f.update(testing::selection(seen, n), Eigen::VectorXd::Constant(m, 4.0), Eigen::VectorXd::LinSpaced(m, 950, 1050));
  }
}

// Without localization the ensemble's covariance is a sample covariance:
// its error against the exact filter's falls as N^-½. The relative
// Frobenius error, averaged over 6 seeds, times √N stays within a factor
// 2 from N = 25 to 1,600 (a 64-fold range of N, an 8-fold fall expected).
TEST(EnsembleKalmanFilter, CovarianceConvergesToTheExactOneAsOneOverRootN) {
  const int n = 30;
  DenseKalmanFilter exact;
  drive(exact, n);
  const Eigen::MatrixXd& P = exact.covariance();
  std::vector<double> scaled;
  for (int N : {25, 100, 400, 1600}) {
    double err = 0, sigma_err = 0;
    for (int seed = 1; seed <= 6; ++seed) {
      EnsembleOptions o;
      o.members = N, o.radius = 0, o.seed = seed;
      EnsembleKalmanFilter f(o);
      drive(f, n);
      std::vector<int> all(n);
      for (int i = 0; i < n; ++i) all[static_cast<size_t>(i)] = i;
      err += (f.covariance_block(all) - P).norm() / P.norm() / 6;
      sigma_err += (f.marginal_variances().cwiseSqrt().array() / P.diagonal().cwiseSqrt().array() - 1).abs().mean() / 6;
    }
    scaled.push_back(err * std::sqrt(N));
    std::cout << "N = " << N << ": relative covariance error " << err << ", mean |σ/σ_exact − 1| " << sigma_err << "\n";
  }
  const auto [lo, hi] = std::minmax_element(scaled.begin(), scaled.end());
  EXPECT_LT(*hi / *lo, 2.0);
  EXPECT_LT(scaled.back() / std::sqrt(1600.0), 0.08);  // and small: < 8% at N = 1,600
}

// Gaspari & Cohn (1999), Eq. 4.10, of r = d / c.
double gc(double r) {
  if (r <= 1) return 1 - 5.0 / 3 * r * r + 5.0 / 8 * std::pow(r, 3) + 0.5 * std::pow(r, 4) - 0.25 * std::pow(r, 5);
  if (r < 2) return 4 - 5 * r + 5.0 / 3 * r * r + 5.0 / 8 * std::pow(r, 3) - 0.5 * std::pow(r, 4) + std::pow(r, 5) / 12 - 2 / (3 * r);
  return 0;
}

// The covariance between cells d edges apart on the chain is the sample
// covariance of their anomalies times GC(d / c): 1 at d = 0, 5/24 at d = c
// (the published value), 0 from d = 2c on.
TEST(EnsembleKalmanFilter, TaperIsGaspariCohnOfTheGraphDistance) {
  EXPECT_NEAR(gc(1.0), 5.0 / 24, 1e-15);
  const int n = 40;
  EnsembleOptions o;
  o.members = 30, o.radius = 3;
  EnsembleKalmanFilter f(o);
  f.add_variables(Eigen::VectorXd::Constant(n, 1000), Eigen::VectorXd::Constant(n, 100));
  f.predict(testing::chain_step(n, 0.8, 0.02), Eigen::VectorXd::Constant(n, 1.0), f.mean());
  const Eigen::MatrixXd& A = f.anomalies();
  for (int d = 0; d <= 8; ++d) {
    const Eigen::MatrixXd B = f.covariance_block({10, 10 + d});
    const double sample = A.row(10).dot(A.row(10 + d)) / (o.members - 1);
    EXPECT_NEAR(B(0, 1), sample * gc(d / o.radius), 1e-12 * std::abs(sample)) << "d = " << d;
    EXPECT_EQ(B(0, 1), B(1, 0));
  }
  EXPECT_EQ(f.covariance_block({5, 5 + 6})(0, 1), 0.0);
}

// With few members the taper removes the sample's spurious long-range
// correlations: at N = 20 on a 60-cell chain, the tapered covariance is
// nearer the exact one than the untapered sample covariance, on average
// over seeds, by at least a third.
TEST(EnsembleKalmanFilter, LocalizationHelpsAtFewMembers) {
  const int n = 60;
  DenseKalmanFilter exact;
  drive(exact, n);
  const Eigen::MatrixXd& P = exact.covariance();
  std::vector<int> all(n);
  for (int i = 0; i < n; ++i) all[static_cast<size_t>(i)] = i;
  double tapered = 0, untapered = 0;
  for (int seed = 1; seed <= 5; ++seed)
    for (double radius : {0.0, 4.0}) {
      EnsembleOptions o;
      o.members = 20, o.radius = radius, o.seed = seed;
      EnsembleKalmanFilter f(o);
      drive(f, n);
      (radius > 0 ? tapered : untapered) += (f.covariance_block(all) - P).norm() / P.norm();
    }
  EXPECT_LT(tapered, untapered * 2 / 3);
}

// Options out of range are refused naming the key.
TEST(EnsembleKalmanFilter, BadOptionsNameTheKey) {
  EnsembleOptions o;
  o.members = 1;
  try {
    EnsembleKalmanFilter f(o);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("filter.ensemble_members = 1"), std::string::npos) << e.what();
  }
  o = {};
  o.inflation = 0.9;
  EXPECT_THROW(EnsembleKalmanFilter{o}, InputError);
}

}  // namespace
}  // namespace fieldsense::filter
