// References: the exact dense Kalman filter over the augmented state
// [x; θ] (the same model with θ appended: M_aug = [M −B; 0 I], entering
// points correlated with θ through their sensitivity), and the dense
// quadratic forms of the same covariances.
#include "fieldsense/filter/filter.h"
#include "fieldsense/filter/parameter_filter.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <Eigen/SparseLU>
#include <random>

#include "fieldsense/error.h"
#include "fieldsense/filter/innovation.h"
#include "fieldsense/filter/noise_adaptation.h"
#include "acceptance/textbook_kalman_filter.h"
#include "chain_model.h"

namespace fieldsense::filter {
namespace {

using SpMat = Eigen::SparseMatrix<double>;

// A 1-D chain of n cells: M = I + dt·C⁻¹K (row diagonally dominant, like
// the model's), K with losses at both ends.
SpMat chain_M(int n, double a) { return testing::chain_step(n, a, 0.01); }

// The exact joint belief over [x; θ], kept dense.
struct Joint {
  Eigen::VectorXd m;  // [x; θ]
  Eigen::MatrixXd P;
  int p;
  int n() const { return static_cast<int>(m.size()) - p; }
  // x_new = mean + S θ + ε (mean at θ = 0), ε ~ N(0, var).
  void add(const Eigen::VectorXd& mean, const Eigen::VectorXd& var, const Eigen::MatrixXd& S) {
    const int n0 = n(), k = static_cast<int>(mean.size()), N = n0 + k + p;
    Eigen::VectorXd m2(N);
    Eigen::MatrixXd P2 = Eigen::MatrixXd::Zero(N, N);
    // Order: old x, new x, θ.
    std::vector<int> old_idx(static_cast<size_t>(n0 + p));
    for (int i = 0; i < n0; ++i) old_idx[static_cast<size_t>(i)] = i;
    for (int j = 0; j < p; ++j) old_idx[static_cast<size_t>(n0 + j)] = n0 + k + j;
    for (int a = 0; a < n0 + p; ++a) {
      m2[old_idx[static_cast<size_t>(a)]] = m[a];
      for (int b = 0; b < n0 + p; ++b) P2(old_idx[static_cast<size_t>(a)], old_idx[static_cast<size_t>(b)]) = P(a, b);
    }
    const Eigen::MatrixXd Ptx = P.bottomRows(p);  // Cov(θ, [x; θ])
    const Eigen::MatrixXd Ptt = P.bottomRightCorner(p, p);
    m2.segment(n0, k) = mean + S * m.tail(p);
    for (int a = 0; a < n0 + p; ++a) P2.block(n0, old_idx[static_cast<size_t>(a)], k, 1) = S * Ptx.col(a);
    P2.block(n0, n0, k, k) = S * Ptt * S.transpose();
    P2.block(n0, n0, k, k).diagonal() += var;
    P2.block(0, n0, N, k) = P2.block(n0, 0, k, N).transpose();
    m = m2, P = P2;
  }
  void predict(const SpMat& M, const Eigen::VectorXd& W, const Eigen::VectorXd& c, const Eigen::MatrixXd& B) {
    const int nx = n();
    Eigen::MatrixXd Ma = Eigen::MatrixXd::Identity(nx + p, nx + p);
    Ma.topLeftCorner(nx, nx) = Eigen::MatrixXd(M);
    Ma.topRightCorner(nx, p) = -B;
    const Eigen::MatrixXd Mi = Ma.inverse();
    Eigen::VectorXd rhs = m;
    rhs.head(nx) += c;
    m = Mi * rhs;
    Eigen::MatrixXd Q = P;
    Q.topLeftCorner(nx, nx).diagonal() += W;
    P = Mi * Q * Mi.transpose();
  }
  void update(const SpMat& C, const Eigen::VectorXd& V, const Eigen::VectorXd& z) {
    Eigen::MatrixXd Ca = Eigen::MatrixXd::Zero(C.rows(), m.size());
    Ca.leftCols(n()) = Eigen::MatrixXd(C);
    Eigen::MatrixXd S = Ca * P * Ca.transpose();
    S.diagonal() += V;
    const Eigen::MatrixXd K = P * Ca.transpose() * S.inverse();
    m += K * (z - Ca * m);
    const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(m.size(), m.size());
    P = (I - K * Ca) * P * (I - K * Ca).transpose() + K * V.asDiagonal() * K.transpose();
  }
};

using testing::selection;

void run_against_joint(std::unique_ptr<Filter> inner, const char* label) {
  SCOPED_TRACE(label);
  std::mt19937 rng(7);
  std::normal_distribution<double> g(0, 1);
  const int p = 2;
  Eigen::VectorXd theta0(p);
  theta0 << 40, -0.3;
  Eigen::MatrixXd Pt(p, p);
  Pt << 900, 3, 3, 0.04;
  ParameterFilter f(std::move(inner), theta0, Pt);
  Joint j{theta0, Pt, p};
  for (int round = 0; round < 6; ++round) {
    // Entering: 6 cells depending on θ₀ (an entry offset), the first on θ₁ too.
    const int k = 6;
    Eigen::VectorXd mean0 = Eigen::VectorXd::Constant(k, 1500), var = Eigen::VectorXd::Constant(k, 400);
    Eigen::MatrixXd S = Eigen::MatrixXd::Zero(k, p);
    S.col(0).setOnes();
    S(0, 1) = 50;
    f.add_variables(mean0 + S * f.parameters(), var, S);
    j.add(mean0, var, S);
    const int n = f.size();
    // Three steps with an input along θ₁ (a heat input near the newest cells).
    const SpMat M = chain_M(n, 0.4);
    Eigen::MatrixXd B = Eigen::MatrixXd::Zero(n, p);
    for (int i = n - 4; i < n; ++i) B(i, 1) = 120.0 * (i - n + 5);
    const Eigen::VectorXd W = Eigen::VectorXd::Constant(n, 25);
    Eigen::SparseLU<SpMat> lu(M);
    for (int s = 0; s < 3; ++s) {
      const Eigen::VectorXd c = Eigen::VectorXd::Constant(n, 3.0);
      const Eigen::VectorXd model_mean = lu.solve(Eigen::VectorXd(f.mean() + c + B * f.parameters()));
      f.predict(M, W, model_mean, B);
      j.predict(M, W, c, B);
    }
    // A measurement of every other cell.
    std::vector<int> idx;
    for (int i = round % 2; i < n; i += 2) idx.push_back(i);
    const SpMat C = selection(idx, n);
    const Eigen::VectorXd V = Eigen::VectorXd::Constant(static_cast<Eigen::Index>(idx.size()), 9);
    Eigen::VectorXd z(static_cast<Eigen::Index>(idx.size()));
    for (size_t r = 0; r < idx.size(); ++r) z[static_cast<Eigen::Index>(r)] = 1200 + 30 * g(rng);
    // The NIS of the full belief equals the joint's.
    const Innovation in = innovation(f, C, V, z);
    {
      Eigen::MatrixXd Sj = Eigen::MatrixXd(C) * j.P.topLeftCorner(n, n) * Eigen::MatrixXd(C).transpose();
      Sj.diagonal() += V;
      const Eigen::VectorXd nu = z - C * j.m.head(n);
      EXPECT_NEAR(in.nis, nu.dot(Sj.ldlt().solve(nu)), 1e-8 * in.nis);
    }
    f.update(C, V, z);
    j.update(C, V, z);
    // Mean, parameters, covariance.
    const double scale = j.P.diagonal().head(n).maxCoeff();
    EXPECT_LT((f.mean() - j.m.head(n)).cwiseAbs().maxCoeff(), 1e-8 * 1500) << "round " << round;
    EXPECT_LT((f.parameters() - j.m.tail(p)).cwiseAbs().maxCoeff(), 1e-9 * 40) << "round " << round;
    EXPECT_LT((f.parameter_covariance() - j.P.bottomRightCorner(p, p)).cwiseAbs().maxCoeff(), 1e-9 * 900);
    std::vector<int> all(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) all[static_cast<size_t>(i)] = i;
    EXPECT_LT((f.covariance_block(all) - j.P.topLeftCorner(n, n)).cwiseAbs().maxCoeff(), 1e-9 * scale);
    EXPECT_LT((f.marginal_variances() - j.P.diagonal().head(n)).cwiseAbs().maxCoeff(), 1e-9 * scale);
    // NEES (some entries unknown) and log det against the dense marginal.
    Eigen::VectorXd truth = j.m.head(n);
    for (int i = 0; i < n; ++i) truth[i] += 20 * g(rng);
    truth[1] = NAN;
    std::vector<int> known;
    for (int i = 0; i < n; ++i)
      if (std::isfinite(truth[i])) known.push_back(i);
    const Eigen::VectorXd e = truth(known) - j.m.head(n)(known);
    const Eigen::MatrixXd Pk = j.P.topLeftCorner(n, n)(known, known);
    const double nees = e.dot(Pk.ldlt().solve(e));
    EXPECT_NEAR(f.nees(truth), nees, 1e-7 * nees);
    EXPECT_NEAR(f.snapshot()->nees(truth), nees, 1e-7 * nees);
    const double logdet = -std::log(Eigen::MatrixXd(j.P.topLeftCorner(n, n)).determinant());
    EXPECT_NEAR(f.log_det_information(), logdet, 1e-6 * std::abs(logdet));
  }
  // The parameters were learned: their variances fell.
  EXPECT_LT(f.parameter_covariance()(0, 0), 0.5 * Pt(0, 0));
}

TEST(ParameterFilter, EqualsTheAugmentedDenseFilter) {
  run_against_joint(std::make_unique<DenseKalmanFilter>(), "dense inner");
  // An exact inner filter reporting its update inexact: the covariance-form
  // gain (the path an ensemble inner filter takes) gives the same belief.
  run_against_joint(std::make_unique<acceptance::TextbookKalmanFilter>(false), "textbook inner, the covariance-form gain");
  InformationFilterOptions o;
  o.pattern_rings = 60;  // the whole chain: the sparse filter is exact
  run_against_joint(std::make_unique<InformationFilter>(o), "sparse inner, complete pattern");
}

TEST(ParameterFilter, ZeroParametersIsTheInnerFilter) {
  ParameterFilter f(std::make_unique<DenseKalmanFilter>(), Eigen::VectorXd(0), Eigen::MatrixXd(0, 0));
  DenseKalmanFilter d;
  f.add_variables(Eigen::VectorXd::Constant(5, 800), Eigen::VectorXd::Constant(5, 100));
  d.add_variables(Eigen::VectorXd::Constant(5, 800), Eigen::VectorXd::Constant(5, 100));
  const SpMat M = chain_M(5, 0.3);
  f.predict(M, Eigen::VectorXd::Constant(5, 4), Eigen::VectorXd::Constant(5, 790));
  d.predict(M, Eigen::VectorXd::Constant(5, 4), Eigen::VectorXd::Constant(5, 790));
  const SpMat C = selection({1, 3}, 5);
  f.update(C, Eigen::VectorXd::Constant(2, 4), Eigen::VectorXd::Constant(2, 760));
  d.update(C, Eigen::VectorXd::Constant(2, 4), Eigen::VectorXd::Constant(2, 760));
  EXPECT_EQ(f.mean(), d.mean());
  EXPECT_EQ(f.marginal_variances(), d.marginal_variances());
}

TEST(ParameterFilter, BadSensitivitiesNameWhat) {
  ParameterFilter f(std::make_unique<DenseKalmanFilter>(), Eigen::VectorXd::Zero(1), Eigen::MatrixXd::Identity(1, 1));
  try {
    f.add_variables(Eigen::VectorXd::Zero(3), Eigen::VectorXd::Ones(3), Eigen::MatrixXd::Zero(2, 1));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("the entering sensitivity is 2 × 1, expected 3 × 1"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ParameterFilter(std::make_unique<DenseKalmanFilter>(), Eigen::VectorXd::Zero(1), -Eigen::MatrixXd::Identity(1, 1)),
               NumericalError);
}

}  // namespace
}  // namespace fieldsense::filter
