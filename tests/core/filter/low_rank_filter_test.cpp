// The low-rank deficit filter against the exact dense filter, fed the same
// steps: a time-varying chain whose noise is not ω C⁻¹ (so every step has
// an increment), with points entering, retiring and reset; and the
// reference's identity M P* Mᵀ = P* + ω C⁻¹ on a lattice with unequal
// capacities.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <random>

#include "chain_model.h"
#include "fieldsense/error.h"
#include "fieldsense/filter/filter.h"

namespace fieldsense::filter {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using SpMat = Eigen::SparseMatrix<double>;

// The chain's capacities c_i, unequal.
VectorXd chain_capacities(int n) {
  VectorXd c(n);
  for (int i = 0; i < n; ++i) c[i] = 1.0 + 0.5 * std::sin(0.7 * i);
  return c;
}

// M = I + dt C⁻¹ K for a chain with capacities c_i and losses that change
// with the step (like a linearized radiation), the last `held` cells
// uncoupled (identity rows and columns, explicit zeros kept).
SpMat varying_step(int n, int held, int step) {
  std::vector<Eigen::Triplet<double>> t;
  const int m = n - held;
  const VectorXd c = chain_capacities(n);
  VectorXd d = VectorXd::Zero(n);
  const double a = 0.3;
  for (int i = 0; i < m; ++i) {
    d[i] += 0.01 + 0.02 * (1 + std::cos(0.3 * i + 0.2 * step));  // losses, varying
    if (i + 1 < m) {
      t.emplace_back(i, i + 1, -a / c[i]), t.emplace_back(i + 1, i, -a / c[i + 1]);
      d[i] += a, d[i + 1] += a;
    }
  }
  for (int i = 0; i < m; ++i) t.emplace_back(i, i, 1 + d[i] / c[i]);
  for (int i = m; i < n; ++i) t.emplace_back(i, i, 1.0);
  if (held > 0) t.emplace_back(m - 1, m, 0.0), t.emplace_back(m, m - 1, 0.0);  // a link kept at 0
  SpMat M(n, n);
  M.setFromTriplets(t.begin(), t.end());
  return M;
}

void expect_same(const Filter& f, const DenseKalmanFilter& d, double tol, const char* where) {
  ASSERT_EQ(f.size(), d.size()) << where;
  const VectorXd vf = f.marginal_variances(), vd = d.marginal_variances();
  const double scale = vd.cwiseSqrt().minCoeff();
  EXPECT_LT(((vf - vd).array() / vd.array()).abs().maxCoeff(), tol) << where;
  EXPECT_LT((f.mean() - d.mean()).cwiseAbs().maxCoeff() / scale, tol) << where;
  std::vector<int> all(static_cast<size_t>(d.size()));
  for (int i = 0; i < d.size(); ++i) all[static_cast<size_t>(i)] = i;
  const MatrixXd Pf = f.covariance_block(all), Pd = d.covariance();
  EXPECT_LT((Pf - Pd).cwiseAbs().maxCoeff() / Pd.diagonal().maxCoeff(), tol) << where;
}

TEST(LowRankFilter, EqualsTheDenseFilterThroughEnteringRetiringAndResetPoints) {
  LowRankOptions o;
  o.tolerance = 1e-11;
  LowRankFilter f(o);
  DenseKalmanFilter d;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> normal;
  int n = 30;
  const VectorXd m0 = VectorXd::LinSpaced(n, 900, 1100), v0 = VectorXd::Constant(n, 2500.0);
  f.add_variables(m0, v0), d.add_variables(m0, v0);
  int held = 4;
  for (int step = 0; step < 60; ++step) {
    if (step == 20) {  // a retiring block and four new points, held first
      const std::vector<int> leave{0, 1, 2, 3, 4};
      f.remove_variables(leave), d.remove_variables(leave);
      const VectorXd m = VectorXd::Constant(4, 1500), v = VectorXd::Constant(4, 900);
      f.add_variables(m, v), d.add_variables(m, v);
      n = f.size(), held = 8;
      expect_same(f, d, 1e-6, "after entering and retiring");
    }
    if (step == 30 || step == 40) {  // the held points laid: reset, then coupled
      std::vector<int> idx;
      for (int i = n - held; i < n - held + 4; ++i) idx.push_back(i);
      const VectorXd m = VectorXd::Constant(4, 1700), v = VectorXd::Constant(4, 2500);
      f.reset_variables(idx, m, v), d.reset_variables(idx, m, v);
      held -= 4;
    }
    const SpMat M = varying_step(n, held, step);
    VectorXd W = VectorXd::Constant(n, 4.0);
    W.segment(step % (n - 4), 3).array() += 400;  // a moving hot spot of noise
    const VectorXd x = f.mean() * 0.999;
    f.predict(M, W, x), d.predict(M, W, x);
    if (step % 5 == 4) {
      std::vector<int> seen;
      for (int i = step % 3; i < n - held; i += 3) seen.push_back(i);
      VectorXd z(static_cast<Eigen::Index>(seen.size()));
      for (Eigen::Index a = 0; a < z.size(); ++a) z[a] = 1000 + 30 * normal(rng);
      const SpMat C = testing::selection(seen, n);
      const VectorXd V = VectorXd::Constant(z.size(), 9.0);
      f.update(C, V, z), d.update(C, V, z);
    }
    expect_same(f, d, 1e-6, ("step " + std::to_string(step)).c_str());
  }
  // NEES with unknown entries and log det, against the dense filter.
  VectorXd truth = d.mean();
  for (int i = 0; i < n; ++i) truth[i] += 5 * normal(rng);
  EXPECT_NEAR(f.nees(truth), d.nees(truth), 1e-6 * d.nees(truth));
  truth[3] = truth[10] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NEAR(f.nees(truth), d.nees(truth), 1e-6 * d.nees(truth));
  EXPECT_NEAR(f.log_det_information(), d.log_det_information(), 1e-7 * std::abs(d.log_det_information()));
  // After retiring points the reference has dropped points: marginalized.
  f.remove_variables({2, 7}), d.remove_variables({2, 7});
  truth = d.mean().array() + 2.0;
  EXPECT_NEAR(f.nees(truth), d.nees(truth), 1e-6 * d.nees(truth));
  EXPECT_NEAR(f.log_det_information(), d.log_det_information(), 1e-7 * std::abs(d.log_det_information()));
  EXPECT_GT(f.summary().largest_increment, 0);  // the steps changed: increments were needed
}

TEST(LowRankFilter, TheIncrementVanishesForATimeInvariantModelWithNoiseOmegaOverC) {
  // Unequal capacities, W = ω C⁻¹: P* is the exact stationary covariance,
  // so a prediction from P* adds nothing to the deficit.
  const int n = 40;
  const SpMat M = varying_step(n, 0, 0);
  const VectorXd W = 3.0 * chain_capacities(n).cwiseInverse();
  LowRankOptions o;
  o.tolerance = 1e-9;
  LowRankFilter f(o);
  f.add_variables(VectorXd::Constant(n, 1000), VectorXd::Constant(n, 100));
  f.predict(M, W, f.mean());  // the reference is now P*; the deficit P* − M⁻¹(P0 + W)M⁻ᵀ
  DenseKalmanFilter d;
  d.add_variables(VectorXd::Constant(n, 1000), VectorXd::Constant(n, 100));
  d.predict(M, W, d.mean());
  expect_same(f, d, 1e-7, "first step");
  for (int k = 0; k < 30; ++k) f.predict(M, W, f.mean()), d.predict(M, W, d.mean());
  expect_same(f, d, 1e-7, "30 steps");
  EXPECT_EQ(f.summary().last_increment, 0);  // nothing but rounding to add
}

TEST(LowRankFilter, SetStationaryGivesTheStationaryCovarianceOfTheStep) {
  // On the coupled points the stationary covariance of x⁺ = M⁻¹(x + w),
  // w ~ N(0, W = ω C⁻¹), computed here independently by Smith's doubling
  // (P = Σ A^k Q A^kᵀ, A = M⁻¹, Q = A W Aᵀ); the held points keep their
  // own variance, uncorrelated. A prediction with the step leaves the
  // coupled part as it is and adds nothing to the deficit.
  const int n = 40, held = 5, m = n - held;
  const SpMat M = varying_step(n, held, 0);
  const VectorXd W = 3.0 * chain_capacities(n).cwiseInverse();
  LowRankOptions o;
  o.tolerance = 1e-10;
  LowRankFilter f(o);
  f.add_variables(VectorXd::Constant(n, 1000), VectorXd::Constant(n, 100));
  f.set_stationary(M, W);
  EXPECT_EQ(f.rank(), 0);
  const MatrixXd Mc = MatrixXd(M).topLeftCorner(m, m);
  MatrixXd A = Mc.inverse();
  MatrixXd P = A * W.head(m).asDiagonal() * A.transpose();
  for (int k = 0; k < 40; ++k) {
    P += A * P * A.transpose();
    A = A * A;
  }
  ASSERT_LT(A.cwiseAbs().maxCoeff(), 1e-12);  // the series has converged
  std::vector<int> all(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) all[static_cast<size_t>(i)] = i;
  const MatrixXd Pf = f.covariance_block(all);
  EXPECT_LT((Pf.topLeftCorner(m, m) - P).cwiseAbs().maxCoeff() / P.diagonal().maxCoeff(), 1e-9);
  EXPECT_LT((Pf.bottomRightCorner(held, held) - MatrixXd(VectorXd::Constant(held, 100).asDiagonal())).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT(Pf.topRightCorner(m, held).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(f.mean(), VectorXd::Constant(n, 1000));
  const VectorXd before = f.marginal_variances();
  f.predict(M, W, f.mean());
  EXPECT_LT((f.marginal_variances() - before).head(m).cwiseAbs().maxCoeff() / before.maxCoeff(), 1e-9);
  EXPECT_LT((f.marginal_variances() - before - W).tail(held).cwiseAbs().maxCoeff(), 1e-9);  // the held points gain W
  EXPECT_EQ(f.rank(), 0);
  EXPECT_THROW(f.set_stationary(M, W.head(n - 1)), InputError);
}

TEST(LowRankFilter, RefusesAModelItCannotRepresentNamingWhy) {
  LowRankFilter f;
  f.add_variables(VectorXd::Constant(3, 1000), VectorXd::Constant(3, 100));
  SpMat M(3, 3);  // no diagonal C makes C·M symmetric: the signs differ
  std::vector<Eigen::Triplet<double>> t{{0, 0, 1.5}, {1, 1, 1.5}, {2, 2, 1.5}, {0, 1, -0.2}, {1, 0, 0.2}};
  M.setFromTriplets(t.begin(), t.end());
  try {
    f.predict(M, VectorXd::Constant(3, 1.0), f.mean());
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("C·M symmetric"), std::string::npos) << e.what();
  }
  LowRankOptions bad;
  bad.tolerance = 0;
  EXPECT_THROW(LowRankFilter{bad}, InputError);
}

}  // namespace
}  // namespace fieldsense::filter
