// The localized ensemble filter against independent references: the exact
// dense Kalman filter on the same model and measurements (its covariance
// the limit of the ensemble's as N grows, at the Monte Carlo rate N^-½),
// and the taper written out densely from brute-force hop distances.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <vector>

#include <Eigen/Eigenvalues>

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

// M = I + L on a side × side grid (5-point stencil): the graph of a plate.
SpMat grid_step(int side) {
  std::vector<Eigen::Triplet<double>> t;
  const int n = side * side;
  for (int i = 0; i < n; ++i) {
    double d = 1.05;
    for (int j : {i - 1, i + 1, i - side, i + side}) {
      const bool row_neighbour = (j == i - 1 && i % side != 0) || (j == i + 1 && (i + 1) % side != 0);
      if (j < 0 || j >= n || (!row_neighbour && std::abs(j - i) == 1)) continue;
      t.emplace_back(i, j, -0.25), d += 0.25;
    }
    t.emplace_back(i, i, d);
  }
  SpMat M(n, n);
  M.setFromTriplets(t.begin(), t.end());
  return M;
}

// All-pairs hop distances by breadth-first search (the brute force).
Eigen::MatrixXd hops(const SpMat& M) {
  const int n = static_cast<int>(M.rows());
  Eigen::MatrixXd D = Eigen::MatrixXd::Constant(n, n, 1e9);
  for (int s = 0; s < n; ++s) {
    std::vector<int> frontier{s};
    D(s, s) = 0;
    for (int d = 1; !frontier.empty(); ++d) {
      std::vector<int> next;
      for (int v : frontier)
        for (SpMat::InnerIterator it(M, v); it; ++it)
          if (D(s, it.row()) > d) D(s, it.row()) = d, next.push_back(static_cast<int>(it.row()));
      frontier.swap(next);
    }
  }
  return D;
}

// The taper on a 12 × 12 grid, written out densely from the hop distances:
// ρ = D^-½ B Bᵀ D^-½, B = max(0, 1 − d / c). The filter's covariance is the
// sample covariance times it (to rounding); ρ is 1 on the diagonal, zero
// from 2c on, positive semi-definite — and Gaspari & Cohn's formula of the
// same distances is not (the reason for the construction).
TEST(EnsembleKalmanFilter, TaperIsASelfConvolutionPositiveSemidefiniteAndLocal) {
  const int side = 12, n = side * side;
  const SpMat M = grid_step(side);
  EnsembleOptions o;
  o.members = 30, o.radius = 3;
  EnsembleKalmanFilter f(o);
  f.add_variables(Eigen::VectorXd::Constant(n, 1000), Eigen::VectorXd::Constant(n, 100));
  f.predict(M, Eigen::VectorXd::Constant(n, 1.0), f.mean());
  const Eigen::MatrixXd D = hops(M);
  const Eigen::MatrixXd B = (1.0 - D.array() / o.radius).max(0.0).matrix();
  Eigen::MatrixXd rho = B * B.transpose();
  const Eigen::VectorXd s = rho.diagonal().cwiseSqrt().cwiseInverse();
  rho = s.asDiagonal() * rho * s.asDiagonal();
  const Eigen::MatrixXd& A = f.anomalies();
  const Eigen::MatrixXd expected = (A * A.transpose() / (o.members - 1)).cwiseProduct(rho);
  std::vector<int> all(n);
  for (int i = 0; i < n; ++i) all[static_cast<size_t>(i)] = i;
  EXPECT_LT((f.covariance_block(all) - expected).cwiseAbs().maxCoeff(), 1e-12 * expected.cwiseAbs().maxCoeff());
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      if (i == j) {
        EXPECT_NEAR(rho(i, j), 1.0, 1e-15);
      }
      if (D(i, j) >= 2 * o.radius) {
        EXPECT_EQ(rho(i, j), 0.0);
      }
    }
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(rho).eigenvalues().minCoeff(), -1e-12);
  const Eigen::MatrixXd gc_rho = D.unaryExpr([&](double d) { return gc(d / o.radius); });
  EXPECT_LT(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(gc_rho).eigenvalues().minCoeff(), -1e-3);
  EXPECT_NEAR(gc(1.0), 5.0 / 24, 1e-15);  // the published value at r = 1
  // The tapered covariance factors (the NEES and log det need it).
  EXPECT_TRUE(std::isfinite(f.log_det_information()));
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
