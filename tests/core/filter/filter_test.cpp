// References: the exact dense covariance-form Kalman filter (Joseph form)
// and dense inverses/determinants of the same matrices.
#include "fieldsense/filter/filter.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/SparseLU>
#include <Eigen/Eigenvalues>
#include <iostream>
#include <limits>
#include <random>
#include <thread>

#include "fieldsense/error.h"
#include "fieldsense/geometry/neighbour_graph.h"
#include "fieldsense/model/thermal_network.h"
#include "chain_model.h"
#include "filter/cholmod_cholesky.h"
#include "thread_scope.h"

namespace fieldsense::filter {
namespace {

using SpMat = Eigen::SparseMatrix<double>;

// The dense filter's update (Cholesky of S and a rank-m downdate) against
// the Joseph form written out with dense n × n products (paper Eq. 7), on
// a random belief and a general sparse C (two weighted entries per row,
// not a row selection): equal to 1e-10 relative, symmetric exactly,
// positive definite; the mean against x̂ + K (z − C x̂).
TEST(DenseKalmanFilter, UpdateEqualsTheJosephForm) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_int_distribution<int> pick(0, 79);
  const int n = 80, m = 25;
  Eigen::MatrixXd A(n, n);
  for (Eigen::Index i = 0; i < A.size(); ++i) A.data()[i] = g(rng);
  Eigen::MatrixXd P = 40.0 * A * A.transpose() / n;
  P.diagonal().array() += 5.0;
  Eigen::VectorXd x(n);
  for (int i = 0; i < n; ++i) x[i] = 1000 + 30 * g(rng);
  std::vector<Eigen::Triplet<double>> t;
  for (int r = 0; r < m; ++r) {
    const int a = pick(rng), b = (a + 1 + pick(rng) % (n - 1)) % n;
    t.emplace_back(r, a, 0.7), t.emplace_back(r, b, 0.3);
  }
  SpMat C(m, n);
  C.setFromTriplets(t.begin(), t.end());
  Eigen::VectorXd V(m), z(m);
  for (int r = 0; r < m; ++r) V[r] = 2.0 + std::abs(g(rng)), z[r] = 1000 + 30 * g(rng);

  DenseKalmanFilter f;
  f.restore(x, P);
  f.update(C, V, z);

  const Eigen::MatrixXd Cd(C);
  Eigen::MatrixXd S = Cd * P * Cd.transpose();
  S.diagonal() += V;
  const Eigen::MatrixXd K = P * Cd.transpose() * S.inverse();
  const Eigen::MatrixXd IKC = Eigen::MatrixXd::Identity(n, n) - K * Cd;
  const Eigen::MatrixXd joseph = IKC * P * IKC.transpose() + K * V.asDiagonal() * K.transpose();
  const Eigen::VectorXd x_ref = x + K * (z - Cd * x);

  const Eigen::MatrixXd& Pf = f.covariance();
  EXPECT_LT((Pf - joseph).cwiseAbs().maxCoeff() / joseph.cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_LT((f.mean() - x_ref).cwiseAbs().maxCoeff(), 1e-10 * x_ref.cwiseAbs().maxCoeff());
  EXPECT_EQ((Pf - Pf.transpose()).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(Pf).eigenvalues().minCoeff(), 0.0);
  // The update shrinks the variances it informs and leaves none larger.
  EXPECT_TRUE((Pf.diagonal().array() <= P.diagonal().array() + 1e-9).all());
}

// The filter's prototype lattice: a 12 × 8 × 4 lattice, 2 mm spacing, steel,
// convection on the exterior faces; its implicit step at dt = 0.15 s.
struct GridProblem {
  int nx = 12, ny = 8, nz = 4;
  std::vector<std::array<int, 3>> ijk;
  model::ThermalNetwork net;
  SpMat M;
  std::vector<int> exterior;
  double dt = 0.15;
  GridProblem() {
    for (int k = 0; k < nz; ++k)
      for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) ijk.push_back({i, j, k});
    const Eigen::Vector3d h(0.002, 0.002, 0.002);
    const geometry::NeighbourGraph g = geometry::lattice_graph(ijk, h);
    net.ambient = 300;
    net.resize(static_cast<int>(ijk.size()));
    net.convection = 15;
    for (int p = 0; p < net.size(); ++p) {
      net.capacity[p] = 7900 * 500 * h.prod();
      const auto& c = ijk[static_cast<size_t>(p)];
      const int faces = (c[0] == 0) + (c[0] == nx - 1) + (c[1] == 0) + (c[1] == ny - 1) + (c[2] == nz - 1);
      net.exposed_area[p] = faces * h.x() * h.y();
      if (c[2] == 0) {  // on a plate
        net.fixed_G[p] = 20 * h.x() * h.y() / (0.5 * h.z());
        net.fixed_T[p] = 300;
      }
      if (faces > 0) exterior.push_back(p);
    }
    for (const auto& e : g.edges) net.links.push_back({e.i, e.j, 20 * e.factor});
    M = model::implicit_step_matrix(net.jacobian(Eigen::VectorXd::Constant(net.size(), 800)), dt);
  }
  int n() const { return net.size(); }
};

// The dense filter's prediction against M⁻¹ (P + W) M⁻ᵀ written out with a
// dense pivoted LU inverse of M, on a random belief, for three M: the
// prototype lattice's step (several blocks), a nonsymmetric one with
// unequal capacities and two components, and a permutation (a zero
// diagonal: pivoting within a block). Equal to 1e-12 relative, symmetric
// exactly; the factor reused for an equal M. Then an M whose leading
// block is singular in either direction of the chain (no pivoting across
// blocks): the sparse LU path.
SpMat random_step(int n, unsigned seed);

TEST(DenseKalmanFilter, PredictionEqualsTheDenseInverseWrittenOut) {
  const GridProblem grid;
  SpMat swap(2, 2);
  swap.insert(0, 1) = 1.0, swap.insert(1, 0) = 2.0;
  SpMat pivoting = testing::chain_step(200, 0.5, 0.1);
  for (auto [row, zero, one] : {std::array<int, 3>{63, 62, 64}, std::array<int, 3>{136, 137, 135}}) {
    pivoting.coeffRef(row, zero) = 0.0, pivoting.coeffRef(row, row) = 0.0;  // the pattern kept
    pivoting.coeffRef(row, one) = 1.0;
  }
  struct Case {
    const char* name;
    SpMat M;
  };
  const std::vector<Case> cases = {{"lattice", grid.M}, {"nonsymmetric", random_step(300, 3)}, {"swap", swap}};
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    const int n = static_cast<int>(c.M.rows());
    std::mt19937_64 rng(11);
    std::normal_distribution<double> g(0.0, 1.0);
    Eigen::MatrixXd A(n, n);
    for (Eigen::Index i = 0; i < A.size(); ++i) A.data()[i] = g(rng);
    Eigen::MatrixXd P = 30.0 * A * A.transpose() / n;
    P.diagonal().array() += 2.0;
    Eigen::VectorXd W(n), x(n);
    for (int i = 0; i < n; ++i) W[i] = 1.0 + std::abs(g(rng)), x[i] = 900 + g(rng);
    DenseKalmanFilter f;
    f.restore(x, P);
    f.predict(c.M, W, x);
    const Eigen::MatrixXd Minv = Eigen::MatrixXd(c.M).partialPivLu().inverse();
    Eigen::MatrixXd Q = P;
    Q.diagonal() += W;
    const Eigen::MatrixXd ref = Minv * Q * Minv.transpose();
    const Eigen::MatrixXd& Pf = f.covariance();
    EXPECT_LT((Pf - ref).cwiseAbs().maxCoeff() / ref.cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_EQ((Pf - Pf.transpose()).cwiseAbs().maxCoeff(), 0.0);
    EXPECT_EQ(f.mean(), x);
    const auto step = f.step_factor();
    EXPECT_GE(step.blocks, n > 64 ? 2 : 1);  // by the block LU
    EXPECT_LE(step.largest, n);
    // A second prediction with an equal M reuses the factor and still agrees.
    f.predict(c.M, W, x);
    const Eigen::MatrixXd ref2 = Minv * (ref + Eigen::MatrixXd(W.asDiagonal())) * Minv.transpose();
    EXPECT_LT((f.covariance() - ref2).cwiseAbs().maxCoeff() / ref2.cwiseAbs().maxCoeff(), 1e-12);
  }
  // The zero pivot is refused by the block LU and solved by the sparse LU.
  DenseKalmanFilter f;
  f.add_variables(Eigen::VectorXd::Constant(200, 800), Eigen::VectorXd::Constant(200, 4.0));
  f.predict(pivoting, Eigen::VectorXd::Ones(200), Eigen::VectorXd::Constant(200, 800));
  EXPECT_EQ(f.step_factor().blocks, 0);
  const Eigen::MatrixXd Minv = Eigen::MatrixXd(pivoting).partialPivLu().inverse();
  const Eigen::MatrixXd ref = Minv * (5.0 * Eigen::MatrixXd::Identity(200, 200)) * Minv.transpose();
  EXPECT_LT((f.covariance() - ref).cwiseAbs().maxCoeff() / ref.cwiseAbs().maxCoeff(), 1e-10);
}

// M = I + dt·C⁻¹K + E on two chains of n/2 cells with random capacities
// and links, E a small nonsymmetric coupling along each chain.
SpMat random_step(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.2, 2.0);
  std::vector<Eigen::Triplet<double>> t;
  std::vector<double> cap(static_cast<size_t>(n)), diag(static_cast<size_t>(n), 1.0);
  for (double& c : cap) c = u(rng);
  for (int i = 0; i + 1 < n; ++i) {
    if (i + 1 == n / 2) continue;  // two components
    for (int j : {i + 1, i + 3})
      if (j < n && (i < n / 2) == (j < n / 2)) {
        const double k = 0.5 * u(rng);
        t.emplace_back(i, j, -k / cap[static_cast<size_t>(i)] - 0.01 * u(rng));
        t.emplace_back(j, i, -k / cap[static_cast<size_t>(j)]);
        diag[static_cast<size_t>(i)] += k / cap[static_cast<size_t>(i)] + 0.01 * 2.0;
        diag[static_cast<size_t>(j)] += k / cap[static_cast<size_t>(j)];
      }
  }
  for (int i = 0; i < n; ++i) t.emplace_back(i, i, diag[static_cast<size_t>(i)]);
  SpMat M(n, n);
  M.setFromTriplets(t.begin(), t.end());
  return M;
}

// Point measurements of `points`.
SpMat selector(const std::vector<int>& points, int n) {
  SpMat C(static_cast<Eigen::Index>(points.size()), n);
  std::vector<Eigen::Triplet<double>> t;
  for (size_t r = 0; r < points.size(); ++r) t.emplace_back(static_cast<int>(r), points[r], 1.0);
  C.setFromTriplets(t.begin(), t.end());
  return C;
}

// The half of the exterior a moving camera sees at capture c (alternating).
std::vector<int> half_exterior(const GridProblem& g, int c) {
  std::vector<int> seen;
  for (size_t e = static_cast<size_t>(c % 2); e < g.exterior.size(); e += 2) seen.push_back(g.exterior[e]);
  return seen;
}

SpMat random_spd(int n, unsigned seed) {
  // 2-D grid Laplacian + a random positive diagonal.
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.1, 2.0);
  const int side = static_cast<int>(std::ceil(std::sqrt(n)));
  std::vector<Eigen::Triplet<double>> t;
  for (int i = 0; i < n; ++i) {
    t.emplace_back(i, i, 4.0 + u(rng));
    if ((i + 1) % side != 0 && i + 1 < n) t.emplace_back(i, i + 1, -u(rng) * 0.9), t.emplace_back(i + 1, i, t.back().value());
    if (i + side < n) t.emplace_back(i, i + side, -u(rng) * 0.9), t.emplace_back(i + side, i, t.back().value());
  }
  SpMat A(n, n);
  A.setFromTriplets(t.begin(), t.end());
  return A;
}

// Reference: published χ² quantiles (e.g. NIST/SEMATECH tables) and the
// standard normal's 97.5% point.
TEST(Consistency, ChiSquaredQuantiles) {
  EXPECT_NEAR(normal_quantile(0.975), 1.959963984540054, 1e-12);
  EXPECT_NEAR(normal_quantile(0.001), -3.090232306167813, 1e-11);
  EXPECT_NEAR(chi_squared_quantile(100, 0.975), 129.5612, 0.05);
  EXPECT_NEAR(chi_squared_quantile(100, 0.025), 74.2219, 0.05);
  EXPECT_NEAR(chi_squared_quantile(1000, 0.975), 1089.531, 0.1);
}

TEST(SelectedInversion, MatchesTheDenseInverse) {
  const SpMat A = random_spd(600, 1);
  detail::SparseCholesky chol;
  chol.factorize(A, "test");
  const detail::SelectedInverse Z = chol.selected_inverse();
  const Eigen::MatrixXd Ainv = Eigen::MatrixXd(A).inverse();
  double worst = 0;
  for (int c = 0; c < A.outerSize(); ++c)
    for (SpMat::InnerIterator it(A, c); it; ++it)
      worst = std::max(worst, std::abs(Z.at(static_cast<int>(it.row()), c) - Ainv(it.row(), c)) / std::abs(Ainv(it.row(), c)));
  EXPECT_LT(worst, 1e-10);
  const Eigen::LLT<Eigen::MatrixXd> llt{Eigen::MatrixXd(A)};
  const double logdet = 2 * Eigen::MatrixXd(llt.matrixL()).diagonal().array().log().sum();
  EXPECT_NEAR(chol.log_det(), logdet, 1e-10 * std::abs(logdet));
}

// A matrix given already permuted by its analysis' ordering, lower
// triangle, and analyzed with CHOLMOD's natural ordering (which its
// factorization reads as it is): the same factor — flops, entries and the
// selected inverse, to the last bit — as the usual path, the selected
// inverse and solve in the original labels against the dense inverse.
TEST(SelectedInversion, PermutedInputGivesTheSameFactor) {
  const SpMat A = random_spd(700, 4);
  const int n = static_cast<int>(A.rows());
  detail::SparseCholesky usual;
  usual.factorize(A, "test: usual");
  const std::vector<int> p = usual.ordering();
  std::vector<int> inv(p.size());
  for (size_t k = 0; k < p.size(); ++k) inv[static_cast<size_t>(p[k])] = static_cast<int>(k);
  bool identity = true;
  for (int k = 0; k < n; ++k) identity = identity && p[static_cast<size_t>(k)] == k;
  ASSERT_FALSE(identity) << "CHOLMOD kept the natural ordering: the test would not permute";
  std::vector<Eigen::Triplet<double>> t;  // lower triangle of P A Pᵀ: row k is row p[k] of A
  for (int c = 0; c < n; ++c)
    for (SpMat::InnerIterator it(A, c); it; ++it) {
      const int a = inv[static_cast<size_t>(it.row())], b = inv[static_cast<size_t>(c)];
      if (a >= b) t.emplace_back(a, b, it.value());
    }
  SpMat Ap(n, n);
  Ap.setFromTriplets(t.begin(), t.end());
  detail::SparseCholesky permuted;
  permuted.analyze_permuted(Ap, p);
  permuted.factorize_analyzed(Ap, "test: permuted", detail::Triangle::kLower);
  EXPECT_EQ(permuted.ordering(), p);
  EXPECT_EQ(permuted.flops(), usual.flops());
  const detail::SelectedInverse& Zu = usual.selected_inverse();
  const detail::SelectedInverse& Zp = permuted.selected_inverse();
  EXPECT_EQ(Zp.perm, Zu.perm);
  EXPECT_EQ(Zp.colptr, Zu.colptr);
  EXPECT_EQ(Zp.rowind, Zu.rowind);
  EXPECT_EQ(Zp.values, Zu.values);
  const Eigen::MatrixXd Ainv = Eigen::MatrixXd(A).inverse();
  double worst = 0;
  for (int c = 0; c < n; ++c)
    for (SpMat::InnerIterator it(A, c); it; ++it)
      worst = std::max(worst, std::abs(Zp.at(static_cast<int>(it.row()), c) - Ainv(it.row(), c)) / std::abs(Ainv(it.row(), c)));
  EXPECT_LT(worst, 1e-10);
  const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(n, -1.0, 2.0);
  EXPECT_LT((permuted.solve(b) - Ainv * b).norm(), 1e-10 * (Ainv * b).norm());
  EXPECT_NEAR(permuted.log_det(), usual.log_det(), 1e-12 * std::abs(usual.log_det()));
}

TEST(SelectedInversion, IndefiniteMatrixNamesTheColumn) {
  SpMat A = random_spd(50, 2);
  A.coeffRef(20, 20) = -100;
  detail::SparseCholesky chol;
  try {
    chol.factorize(A, "step 7");
    FAIL();
  } catch (const NumericalError& e) {
    EXPECT_NE(std::string(e.what()).find("step 7"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("not positive definite"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("at column"), std::string::npos) << e.what();
  }
}

TEST(InformationFilter, QueriesMatchTheDenseFilterExactly) {
  // Same prior, one prediction with exact information (k large enough to
  // hold the whole inverse for this tiny problem), one update.
  GridProblem g;
  InformationFilter sparse;
  DenseKalmanFilter dense;
  const Eigen::VectorXd m0 = Eigen::VectorXd::Constant(g.n(), 1000), v0 = Eigen::VectorXd::Constant(g.n(), 2500);
  sparse.add_variables(m0, v0);
  dense.add_variables(m0, v0);
  std::vector<int> seen(g.exterior.begin(), g.exterior.begin() + 40);
  const SpMat C = selector(seen, g.n());
  const Eigen::VectorXd V = Eigen::VectorXd::Constant(40, 9.0), z = Eigen::VectorXd::LinSpaced(40, 900, 1100);
  sparse.update(C, V, z);
  dense.update(C, V, z);
  EXPECT_LT((sparse.mean() - dense.mean()).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT(((sparse.marginal_variances() - dense.marginal_variances()).array() / dense.marginal_variances().array()).abs().maxCoeff(), 1e-10);
  const std::vector<int> block = {0, 5, 17, 100, 383};
  EXPECT_LT((sparse.covariance_block(block) - dense.covariance_block(block)).cwiseAbs().maxCoeff(), 1e-10 * 2500);
  EXPECT_NEAR(sparse.log_det_information(), dense.log_det_information(), 1e-10 * std::abs(dense.log_det_information()));
  const Eigen::VectorXd xt = Eigen::VectorXd::Constant(g.n(), 1010);
  EXPECT_NEAR(sparse.nees(xt), dense.nees(xt), 1e-9 * dense.nees(xt));
}

TEST(InformationFilter, BadMeasurementsAreRejectedWithTheIndex) {
  InformationFilter f;
  f.add_variables(Eigen::VectorXd::Constant(3, 1000), Eigen::VectorXd::Constant(3, 100));
  const SpMat C = selector({0, 2}, 3);
  try {
    f.update(C, Eigen::Vector2d(9, 9), Eigen::Vector2d(1000, std::nan("")));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("measurement 1"), std::string::npos) << e.what();
  }
  EXPECT_THROW(f.update(C, Eigen::Vector2d(9, -1), Eigen::Vector2d(1000, 1000)), InputError);
  EXPECT_THROW(InformationFilter(InformationFilterOptions{0, 2}), InputError);
}

struct Comparison {
  double mean_rel = 0, max_rel = 0, min_ratio = 1e9;
};

Comparison compare(const Filter& sparse, const Filter& dense) {
  const Eigen::VectorXd s = sparse.marginal_variances().cwiseSqrt(), d = dense.marginal_variances().cwiseSqrt();
  const Eigen::ArrayXd r = s.array() / d.array();
  return {(r - 1).abs().mean(), (r - 1).abs().maxCoeff(), r.minCoeff()};
}

// With a pattern that holds every entry, the prediction involves no
// truncation: Y⁻ = Mᵀ (Y⁻¹ + W)⁻¹ M through selected inversion and
// Woodbury must equal the dense M⁻¹ (P + W) M⁻ᵀ to rounding, through
// predictions, updates and the marginalization of a layer.
TEST(InformationFilter, UntruncatedPredictionEqualsTheDenseFilter) {
  GridProblem g;
  const Eigen::VectorXd W = Eigen::VectorXd::Constant(g.n(), 67 * g.dt);
  InformationFilterOptions o;
  o.pattern_rings = 40;  // beyond the grid's diameter: the full pattern
  o.padding_rings = 0;
  o.compensate = false;
  o.prediction = SparsePrediction::kTruncate;
  InformationFilter sparse(o);
  DenseKalmanFilter dense;
  sparse.add_variables(Eigen::VectorXd::Constant(g.n(), 1000), Eigen::VectorXd::Constant(g.n(), 2500));
  dense.add_variables(Eigen::VectorXd::Constant(g.n(), 1000), Eigen::VectorXd::Constant(g.n(), 2500));
  Eigen::SparseLU<SpMat> lu(g.M);
  for (int c = 0; c < 3; ++c) {
    for (int s = 0; s < 5; ++s) {
      sparse.predict(g.M, W, lu.solve(sparse.mean()));
      dense.predict(g.M, W, lu.solve(dense.mean()));
    }
    const std::vector<int> seen = half_exterior(g, c);
    const SpMat C = selector(seen, g.n());
    const Eigen::VectorXd V = Eigen::VectorXd::Constant(static_cast<Eigen::Index>(seen.size()), 9.0);
    const Eigen::VectorXd z = Eigen::VectorXd::LinSpaced(V.size(), 900, 1000);
    sparse.update(C, V, z);
    dense.update(C, V, z);
  }
  Comparison k = compare(sparse, dense);
  EXPECT_LT(k.max_rel, 1e-8);
  EXPECT_LT((sparse.mean() - dense.mean()).cwiseAbs().maxCoeff(), 1e-7);
  std::vector<int> bottom(static_cast<size_t>(g.nx * g.ny));
  for (size_t i = 0; i < bottom.size(); ++i) bottom[i] = static_cast<int>(i);
  sparse.remove_variables(bottom);
  dense.remove_variables(bottom);
  ASSERT_EQ(sparse.size(), dense.size());
  k = compare(sparse, dense);
  EXPECT_LT(k.max_rel, 1e-8);
  EXPECT_LT((sparse.mean() - dense.mean()).cwiseAbs().maxCoeff(), 1e-7);
}

// Both filters after one prediction from independent 1000 ± 50 K priors.
struct FirstPrediction {
  GridProblem g;
  Eigen::VectorXd W = Eigen::VectorXd::Constant(g.n(), 67 * g.dt);
  InformationFilter sparse;
  DenseKalmanFilter dense;
  FirstPrediction() {
    sparse.add_variables(Eigen::VectorXd::Constant(g.n(), 1000), Eigen::VectorXd::Constant(g.n(), 2500));
    dense.add_variables(Eigen::VectorXd::Constant(g.n(), 1000), Eigen::VectorXd::Constant(g.n(), 2500));
    sparse.predict(g.M, W, sparse.mean());
    dense.predict(g.M, W, dense.mean());
  }
};

// clone(): an independent copy — predicting it leaves the original as it
// was, and the sparse copy predicts as the dense copy does.
TEST(InformationFilter, CloneIsIndependent) {
  FirstPrediction f;
  auto& [g, W, sparse, dense] = f;
  const Eigen::VectorXd before = sparse.marginal_variances();
  std::unique_ptr<Filter> sc = sparse.clone(), dc = dense.clone();
  sc->predict(g.M, W, sc->mean());
  dc->predict(g.M, W, dc->mean());
  EXPECT_EQ(sparse.marginal_variances(), before);
  EXPECT_LT((dense.marginal_variances() - before).cwiseQuotient(before).cwiseAbs().maxCoeff(), 1e-10);
  const Eigen::VectorXd after = sc->marginal_variances();
  EXPECT_GT((after - before).cwiseAbs().maxCoeff(), 1.0);  // the copy moved
  EXPECT_LT((after - dc->marginal_variances()).cwiseQuotient(dc->marginal_variances()).cwiseAbs().maxCoeff(), 1e-3);
  // The copy carries the prediction's pattern and analyses: its prediction
  // rebuilt nothing and equals the original's own next prediction.
  const auto& scs = static_cast<const InformationFilter&>(*sc).summary();
  EXPECT_EQ(scs.pattern_rebuilds, sparse.summary().pattern_rebuilds);
  sparse.predict(g.M, W, sparse.mean());
  EXPECT_LT((sparse.marginal_variances() - after).cwiseQuotient(after).cwiseAbs().maxCoeff(), 1e-12);
}

// ring_pattern: the pattern of (I + A + Aᵀ)^k, by breadth-first search,
// against boolean matrix powers on a random directed graph.
TEST(RingPattern, EqualsTheBooleanMatrixPower) {
  std::mt19937 rng(7);
  const int n = 60;
  std::vector<Eigen::Triplet<double>> t;
  std::uniform_int_distribution<int> pick(0, n - 1);
  for (int e = 0; e < 90; ++e) t.emplace_back(pick(rng), pick(rng), 1.0);
  Eigen::SparseMatrix<double> A(n, n);
  A.setFromTriplets(t.begin(), t.end());
  Eigen::MatrixXi B = Eigen::MatrixXi::Identity(n, n);
  for (int k = 0; k < A.outerSize(); ++k)
    for (Eigen::SparseMatrix<double>::InnerIterator it(A, k); it; ++it) B(it.row(), it.col()) = B(it.col(), it.row()) = 1;
  Eigen::MatrixXi R = Eigen::MatrixXi::Identity(n, n);
  for (int k = 1; k <= 4; ++k) {
    R = ((R * B).array() > 0).cast<int>();
    const Eigen::SparseMatrix<double> P = ring_pattern(A, k);
    ASSERT_TRUE(P.isCompressed());
    EXPECT_EQ(P.nonZeros(), R.sum()) << "k = " << k;
    EXPECT_EQ(Eigen::MatrixXi(Eigen::MatrixXd(P).cast<int>()), R) << "k = " << k;
  }
}

// The Gram ordering (analyze_gram) keeps the candidate with the fewest
// factorization flops — checked against each candidate analyzed by CHOLMOD
// directly: COLAMD on X; METIS and NESDIS on X; with the Gram matrix's
// triangle given, METIS and NESDIS on it, and METIS on X only where
// COLAMD's is heavy (≥ 500 flops per factor entry) — and the factorization
// under it solves X Xᵀ x = b (against Eigen's dense LLᵀ). X = Mᵀ G with
// M the implicit step on a lattice and G lower triangular on the chordal
// fill of its 3-ring: two thin closed loops (a 4-layer, 6-wide rectangular
// ring, the AM window's shape; light) and a 12³ cube (heavy: COLAMD's
// factorization takes ≥ 500 flops per entry, so METIS on X is tried too —
// exercised, not discriminated: on the heavy lattices tried, METIS on X
// ordered as on the Gram matrix or was not the fewest).
TEST(SparseCholesky, GramOrderingKeepsTheFewestFlops) {
  for (const int side : {14, 22, 12}) {
    const bool cube = side == 12;
    std::vector<std::array<int, 3>> ijk;
    for (int k = 0; k < (cube ? side : 4); ++k)
      for (int j = 0; j < side; ++j)
        for (int i = 0; i < side; ++i)
          if (cube || std::min({i, j, side - 1 - i, side - 1 - j}) < 3) ijk.push_back({i, j, k});
    const int n = static_cast<int>(ijk.size());
    const geometry::NeighbourGraph g = geometry::lattice_graph(ijk, Eigen::Vector3d(0.002, 0.002, 0.0015));
    std::vector<Eigen::Triplet<double>> t;
    for (int i = 0; i < n; ++i) t.emplace_back(i, i, 7.0);
    for (const auto& e : g.edges) t.emplace_back(e.i, e.j, -1.0), t.emplace_back(e.j, e.i, -1.0);
    SpMat M(n, n);
    M.setFromTriplets(t.begin(), t.end());
    detail::SparseCholesky pattern;
    pattern.analyze(ring_pattern(M, 3));
    const detail::SelectedInverse F = pattern.factor_pattern();
    std::vector<Eigen::Triplet<double>> gt;
    for (int j = 0; j < n; ++j)
      for (int p = F.colptr[static_cast<size_t>(j)]; p < F.colptr[static_cast<size_t>(j) + 1]; ++p) {
        const int r = F.rowind[static_cast<size_t>(p)];
        gt.emplace_back(F.perm[static_cast<size_t>(r)], F.perm[static_cast<size_t>(j)], r == j ? 2.0 : 0.1 / (1 + r - j));
      }
    SpMat G(n, n);
    G.setFromTriplets(gt.begin(), gt.end());
    const SpMat X = SpMat(M.transpose()) * G;
    const SpMat A = X * SpMat(X.transpose());
    const SpMat upper = A.triangularView<Eigen::Upper>();

    // Each candidate's flops and factor entries, analyzed by CHOLMOD.
    detail::CholmodCommon common;
    cholmod_common* c = common.get();
    c->nmethods = 1;
    struct Count { double fl, lnz; };
    const auto analyzed = [&](int method, bool on_gram) {
      c->method[0].ordering = method;
      cholmod_sparse s = on_gram ? detail::view(upper, 1) : detail::view(X, 0);
      cholmod_factor* f = cholmod_analyze(&s, c);
      EXPECT_NE(f, nullptr);
      const Count k{c->fl, c->lnz};
      cholmod_free_factor(&f, c);
      return k;
    };
    const Count colamd = analyzed(CHOLMOD_COLAMD, false), metis_x = analyzed(CHOLMOD_METIS, false),
                nesdis_x = analyzed(CHOLMOD_NESDIS, false), metis_g = analyzed(CHOLMOD_METIS, true),
                nesdis_g = analyzed(CHOLMOD_NESDIS, true);
    const auto fewest = [](std::initializer_list<Count> l) {
      Count b = *l.begin();
      for (const Count& k : l)
        if (k.fl < b.fl) b = k;
      return b;
    };
    const double from_x = fewest({colamd, metis_x, nesdis_x}).fl;
    Count from_gram = fewest({colamd, metis_g, nesdis_g});
    const bool heavy = colamd.fl >= 500 * colamd.lnz;
    EXPECT_EQ(heavy, cube) << "n = " << n;
    if (heavy) from_gram = fewest({from_gram, metis_x});

    const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(n, -1.0, 2.0);
    const Eigen::VectorXd ref = Eigen::MatrixXd(A).llt().solve(b);
    for (const bool with_gram : {false, true}) {
      detail::SparseCholesky gram;
      gram.analyze_gram(X, with_gram ? &upper : nullptr, detail::Triangle::kUpper);
      gram.factorize_analyzed(upper, "test: X Xᵀ", detail::Triangle::kUpper);
      EXPECT_EQ(gram.flops(), with_gram ? from_gram.fl : from_x) << "n = " << n << ", with the Gram matrix: " << with_gram;
      EXPECT_LT((gram.solve(b) - ref).norm(), 1e-10 * ref.norm()) << "n = " << n;
    }
    std::cout << "n = " << n << ", factorization flops: COLAMD " << colamd.fl << ", on X METIS " << metis_x.fl
              << " NESDIS " << nesdis_x.fl << ", on X Xᵀ METIS " << metis_g.fl << " NESDIS " << nesdis_g.fl
              << (heavy ? " (heavy)" : "") << "; kept " << from_gram.fl << "\n";
  }
}

// The first prediction from independent priors is exact on the 2-ring (and
// so on the default pattern, which contains it):
// Y⁻ = Mᵀ (P₀ + W)⁻¹ M has the pattern of MᵀM.
TEST(InformationFilter, FirstPredictionIsExactOnTheTwoRing) {
  FirstPrediction f;
  auto& [g, W, sparse, dense] = f;
  // NEES from the factor G (Y = G Gᵀ, not formed yet) against the dense
  // one, then from the formed Y.
  Eigen::VectorXd x_true = sparse.mean();
  for (int i = 0; i < g.n(); ++i) x_true[i] += 30.0 * std::sin(0.7 * i);
  const double nees_g = sparse.nees(x_true);
  EXPECT_NEAR(nees_g / dense.nees(x_true), 1.0, 1e-10);
  EXPECT_LT(compare(sparse, dense).max_rel, 1e-10);
  EXPECT_NEAR(sparse.nees(x_true) / nees_g, 1.0, 1e-12);
  EXPECT_EQ(sparse.summary().pattern_rings_used, InformationFilterOptions{}.pattern_rings);
  EXPECT_GT(sparse.summary().factor_flops, 0);
}

// The plain recipe (truncating Mᵀ S M to the k-ring) loses positive
// definiteness after a few predictions from diffuse priors on this
// prototype, for k up to 6 (docs/filter.md): kept as an option, it fails
// loudly — a NumericalError naming the factorization and the column.
TEST(InformationFilter, TruncatedPredictionFailsLoudlyWhenIndefinite) {
  GridProblem g;
  const Eigen::VectorXd W = Eigen::VectorXd::Constant(g.n(), 67 * g.dt);
  InformationFilterOptions o;
  o.prediction = SparsePrediction::kTruncate;
  InformationFilter sparse(o);
  sparse.add_variables(Eigen::VectorXd::Constant(g.n(), 1000), Eigen::VectorXd::Constant(g.n(), 2500));
  bool failed = false;
  try {
    for (int s = 0; s < 40; ++s) sparse.predict(g.M, W, sparse.mean());
  } catch (const NumericalError& e) {
    failed = true;
    EXPECT_NE(std::string(e.what()).find("factorization of Y + W⁻¹"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("at column"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(failed) << "the k = 2 truncation stayed positive definite: update docs/filter.md";
}

// The prototype lattice with the default (max-det) prediction: exterior
// points observed every 6 s with 3 K noise, 40 predictions of 0.15 s between
// captures, q = 67 K²/s; both filters get the same measurements of a truth
// drawn from the model (the matched case), then the bottom layer retires.
TEST(InformationFilter, MaxDetPredictionTracksTheExactFilter) {
  GridProblem g;
  const double q = 67;
  const Eigen::VectorXd W = Eigen::VectorXd::Constant(g.n(), q * g.dt);
  Eigen::SparseLU<SpMat> lu(g.M);
  std::mt19937 rng(3);
  std::normal_distribution<double> normal;
  Eigen::VectorXd truth = Eigen::VectorXd::Constant(g.n(), 1000);
  for (int i = 0; i < g.n(); ++i) truth[i] += 50 * normal(rng);
  InformationFilter sparse;
  DenseKalmanFilter dense;
  sparse.add_variables(Eigen::VectorXd::Constant(g.n(), 1000), Eigen::VectorXd::Constant(g.n(), 2500));
  dense.add_variables(Eigen::VectorXd::Constant(g.n(), 1000), Eigen::VectorXd::Constant(g.n(), 2500));
  const int cycles = 6;
  const double lo = chi_squared_quantile(g.n(), 0.025), hi = chi_squared_quantile(g.n(), 0.975);
  int in_band_sparse = 0, in_band_dense = 0;
  Comparison worst{0, 0, 1e9};
  double worst_mean_err = 0;
  for (int c = 0; c < cycles; ++c) {
    for (int s = 0; s < 40; ++s) {
      Eigen::VectorXd w(g.n());
      for (int i = 0; i < g.n(); ++i) w[i] = std::sqrt(W[i]) * normal(rng);
      truth = lu.solve(Eigen::VectorXd(truth + w)).eval();  // no aliasing through the lazy Solve
      sparse.predict(g.M, W, lu.solve(sparse.mean()));
      dense.predict(g.M, W, lu.solve(dense.mean()));
    }
    const std::vector<int> seen = half_exterior(g, c);
    const SpMat C = selector(seen, g.n());
    const Eigen::VectorXd V = Eigen::VectorXd::Constant(static_cast<Eigen::Index>(seen.size()), 9.0);
    Eigen::VectorXd z = C * truth;
    for (Eigen::Index r = 0; r < z.size(); ++r) z[r] += 3.0 * normal(rng);
    sparse.update(C, V, z);
    dense.update(C, V, z);
    const Comparison k = compare(sparse, dense);
    worst.mean_rel = std::max(worst.mean_rel, k.mean_rel);
    worst.max_rel = std::max(worst.max_rel, k.max_rel);
    worst.min_ratio = std::min(worst.min_ratio, k.min_ratio);
    const Eigen::VectorXd sd = dense.marginal_variances().cwiseSqrt();
    worst_mean_err = std::max(worst_mean_err, ((sparse.mean() - dense.mean()).array().abs() / sd.array()).mean());
    const double ns = sparse.nees(truth), nd = dense.nees(truth);
    in_band_sparse += ns >= lo && ns <= hi;
    in_band_dense += nd >= lo && nd <= hi;
  }
  std::cout << "max-det k = " << InformationFilterOptions{}.pattern_rings << " (the default), worst over " << cycles << " captures: mean |σs/σe − 1| = " << worst.mean_rel
            << ", max = " << worst.max_rel << ", min σs/σe = " << worst.min_ratio << ", mean |Δx̂|/σe = " << worst_mean_err
            << "; NEES in the 95% band: sparse " << in_band_sparse << ", dense " << in_band_dense << "\n";
  EXPECT_LE(worst.mean_rel, 0.01);
  EXPECT_LE(worst.max_rel, 0.05);
  EXPECT_GE(worst.min_ratio, 0.98);
  EXPECT_LE(worst_mean_err, 0.05);
  EXPECT_GE(in_band_sparse, 0.9 * cycles);
  EXPECT_GE(in_band_dense, 0.9 * cycles);
  // After a prediction the variances come from the completion's own factor
  // (no CHOLMOD factorization): they equal diag of the dense inverse of Y.
  sparse.predict(g.M, W, lu.solve(sparse.mean()));
  const Eigen::VectorXd from_factor = sparse.marginal_variances();
  const Eigen::VectorXd exact = Eigen::MatrixXd(sparse.information()).inverse().diagonal();
  EXPECT_LT(((from_factor - exact).array().abs() / exact.array()).maxCoeff(), 1e-10);
  dense.predict(g.M, W, lu.solve(dense.mean()));
  // Retire the bottom layer.
  std::vector<int> bottom(static_cast<size_t>(g.nx * g.ny));
  for (size_t i = 0; i < bottom.size(); ++i) bottom[i] = static_cast<int>(i);
  sparse.remove_variables(bottom);
  dense.remove_variables(bottom);
  const Comparison m = compare(sparse, dense);
  std::cout << "after retiring a layer: mean |σs/σe − 1| = " << m.mean_rel << ", max = " << m.max_rel << "\n";
  EXPECT_LE(m.mean_rel, 0.01);
  EXPECT_LE(m.max_rel, 0.05);
  EXPECT_GE(m.min_ratio, 0.98);
}

// Reference: the dense filter's exact reset (P's row and column zeroed, the
// variance set). Without a prediction the information filter holds Y
// itself, and its reset is exact too: a correlated variable by
// marginalization and re-insertion, an uncorrelated one by its diagonal.
TEST(InformationFilter, ResetMatchesTheDenseFilterExactly) {
  const int n = 400;
  const SpMat Y = random_spd(n, 5);
  const Eigen::VectorXd x = Eigen::VectorXd::LinSpaced(n, 500, 1500);
  InformationFilter sparse;
  DenseKalmanFilter dense;
  sparse.restore(x, Y);
  dense.restore(x, Eigen::MatrixXd(Y).inverse());
  const std::vector<int> idx = {51, 3, 50, 399};
  const Eigen::Vector4d m(1700, 1600, 1500, 1400), v(2500, 100, 400, 900);
  const auto compare = [&](const char* what) {
    const Eigen::MatrixXd Ps = Eigen::MatrixXd(sparse.information()).inverse();
    EXPECT_LT((Ps - dense.covariance()).cwiseAbs().maxCoeff(), 1e-10 * dense.covariance().diagonal().maxCoeff()) << what;
    EXPECT_LT((sparse.mean() - dense.mean()).cwiseAbs().maxCoeff(), 1e-9) << what;
  };
  sparse.reset_variables(idx, m, v);  // correlated: marginalize and re-insert
  dense.reset_variables(idx, m, v);
  compare("correlated");
  for (size_t a = 0; a < idx.size(); ++a) {
    EXPECT_DOUBLE_EQ(dense.covariance()(idx[a], idx[a]), v[static_cast<Eigen::Index>(a)]);
    EXPECT_DOUBLE_EQ(sparse.mean()[idx[a]], m[static_cast<Eigen::Index>(a)]);
  }
  sparse.reset_variables(idx, m.reverse(), 2 * v);  // now uncorrelated: the diagonal alone
  dense.reset_variables(idx, m.reverse(), 2 * v);
  compare("uncorrelated");
}

// A variable held out of the dynamics (identity row and column of M, its
// couplings stored as zeros — a point not laid yet) stays exactly
// uncorrelated through max-det predictions, so its reset keeps the
// prediction's pattern and touches only its own entries; a correlated
// variable's reset after a prediction zeroes P on F and completes it anew.
// Reference: the dense filter fed the same steps.
TEST(InformationFilter, ResetAfterPredictionsKeepsHeldVariablesExact) {
  GridProblem g;
  const int n = g.n(), v = 200;
  SpMat M = g.M;
  for (int c = 0; c < n; ++c)
    for (SpMat::InnerIterator it(M, c); it; ++it)
      if ((it.row() == v) != (c == v)) it.valueRef() = 0.0;
      else if (c == v) it.valueRef() = 1.0;
  InformationFilter sparse;
  DenseKalmanFilter dense;
  const Eigen::VectorXd m0 = Eigen::VectorXd::Constant(n, 1000), v0 = Eigen::VectorXd::Constant(n, 2500);
  sparse.add_variables(m0, v0);
  dense.add_variables(m0, v0);
  const Eigen::VectorXd W = Eigen::VectorXd::Constant(n, 67 * g.dt);
  Eigen::SparseLU<SpMat> lu(M);
  for (int k = 0; k < 20; ++k) {
    sparse.predict(M, W, lu.solve(sparse.mean()));
    dense.predict(M, W, lu.solve(dense.mean()));
    if (k % 5 == 4) {
      const std::vector<int> seen = half_exterior(g, k);
      const SpMat C = selector(seen, n);
      const Eigen::VectorXd V = Eigen::VectorXd::Constant(C.rows(), 9.0), z = C * Eigen::VectorXd::Constant(n, 990);
      sparse.update(C, V, z);
      dense.update(C, V, z);
    }
  }
  // Exactly uncorrelated in the sparse filter: its column of Y holds zeros.
  const SpMat Y = sparse.information();
  for (SpMat::InnerIterator it(Y, v); it; ++it)
    if (it.row() != v) {
      ASSERT_EQ(it.value(), 0.0) << "row " << it.row();
    }
  const long rebuilds = sparse.summary().pattern_rebuilds;
  sparse.reset_variables({v}, Eigen::VectorXd::Constant(1, 1700), Eigen::VectorXd::Constant(1, 400));
  dense.reset_variables({v}, Eigen::VectorXd::Constant(1, 1700), Eigen::VectorXd::Constant(1, 400));
  EXPECT_DOUBLE_EQ(sparse.marginal_variances()[v], 400);
  EXPECT_DOUBLE_EQ(sparse.mean()[v], 1700);
  // The rest of the belief is untouched: the same comparison as before.
  Comparison before = compare(sparse, dense);
  EXPECT_LE(before.mean_rel, 0.01);
  EXPECT_LE(before.max_rel, 0.05);
  sparse.predict(M, W, lu.solve(sparse.mean()));
  dense.predict(M, W, lu.solve(dense.mean()));
  EXPECT_EQ(sparse.summary().pattern_rebuilds, rebuilds);  // same model pattern: nothing rebuilt
  EXPECT_NEAR(sparse.marginal_variances()[v], 400 + W[v], 1e-7);
  // A correlated variable after a prediction (Y held as the completion of P on F).
  const int u = 17;
  sparse.reset_variables({u}, Eigen::VectorXd::Constant(1, 1500), Eigen::VectorXd::Constant(1, 900));
  dense.reset_variables({u}, Eigen::VectorXd::Constant(1, 1500), Eigen::VectorXd::Constant(1, 900));
  const Eigen::MatrixXd Ps = Eigen::MatrixXd(sparse.information()).inverse();
  EXPECT_NEAR(Ps(u, u), 900, 1e-9 * 900);
  double cross = 0;
  for (int i = 0; i < n; ++i)
    if (i != u) cross = std::max(cross, std::abs(Ps(i, u)));
  EXPECT_LT(cross, 1e-10 * 900);
  const Comparison after = compare(sparse, dense);
  EXPECT_LE(after.mean_rel, 0.01);
  EXPECT_LE(after.max_rel, 0.05);
  EXPECT_GE(after.min_ratio, 0.98);
}

// Reference: the NEES of the marginal of the known entries from the dense
// inverse of Y — e_Kᵀ (P_KK)⁻¹ e_K — both for Y itself (after an update)
// and for Y held as the max-det completion's factor (after a prediction).
TEST(InformationFilter, NeesMarginalizesUnknownEntries) {
  GridProblem g;
  const int n = g.n();
  InformationFilter sparse;
  DenseKalmanFilter dense;
  sparse.add_variables(Eigen::VectorXd::Constant(n, 1000), Eigen::VectorXd::Constant(n, 2500));
  dense.add_variables(Eigen::VectorXd::Constant(n, 1000), Eigen::VectorXd::Constant(n, 2500));
  const Eigen::VectorXd W = Eigen::VectorXd::Constant(n, 67 * g.dt);
  Eigen::SparseLU<SpMat> lu(g.M);
  Eigen::VectorXd truth = Eigen::VectorXd::LinSpaced(n, 950, 1050);
  std::vector<int> unknown = {0, 1, 2, 40, 41, 200, 383};
  for (int i : unknown) truth[i] = std::nan("");
  std::vector<int> known;
  for (int i = 0; i < n; ++i)
    if (std::isfinite(truth[i])) known.push_back(i);
  const auto reference = [&](const InformationFilter& f) {
    const Eigen::MatrixXd P = Eigen::MatrixXd(f.information()).inverse();
    const Eigen::VectorXd e = truth(known) - f.mean()(known);
    const Eigen::MatrixXd Pk = P(known, known);
    return e.dot(Pk.llt().solve(e));
  };
  for (int k = 0; k < 6; ++k) {
    sparse.predict(g.M, W, lu.solve(sparse.mean()));
    dense.predict(g.M, W, lu.solve(dense.mean()));
    if (k == 2) {
      const SpMat C = selector(half_exterior(g, k), n);
      const Eigen::VectorXd V = Eigen::VectorXd::Constant(C.rows(), 9.0), z = C * Eigen::VectorXd::Constant(n, 990);
      sparse.update(C, V, z);
      dense.update(C, V, z);
      const double ref = reference(sparse);
      EXPECT_NEAR(sparse.nees(truth), ref, 1e-9 * ref) << "after an update";
    }
  }
  const double ref = reference(sparse);  // after a prediction: Y held as G Gᵀ
  EXPECT_NEAR(sparse.nees(truth), ref, 1e-9 * ref);
  EXPECT_GT(ref, 0);
  // The dense filter's marginal, against its own covariance block.
  const Eigen::VectorXd e = truth(known) - dense.mean()(known);
  const Eigen::MatrixXd Pk = dense.covariance()(known, known);
  const double dref = e.dot(Pk.llt().solve(e));
  EXPECT_NEAR(dense.nees(truth), dref, 1e-9 * dref);
  EXPECT_THROW(sparse.nees(Eigen::VectorXd::Constant(n, std::nan(""))), InputError);
  EXPECT_THROW(dense.nees(Eigen::VectorXd::Zero(n + 1)), InputError);
}

// A snapshot keeps its instant: read on another thread while the filter
// predicts, resets and updates, its mean, variances and NEES (complete and
// with unknown entries) are those of the dense inverse of Y at the instant
// it was taken — after a prediction (it shares the completion, whose factor
// it computes itself) and after an update (a copy).
TEST(InformationFilter, SnapshotKeepsItsInstantWhileTheFilterMovesOn) {
  GridProblem g;
  const int n = g.n();
  InformationFilter f;
  f.add_variables(Eigen::VectorXd::LinSpaced(n, 900, 1100), Eigen::VectorXd::Constant(n, 2500));
  const Eigen::VectorXd W = Eigen::VectorXd::Constant(n, 67 * g.dt);
  Eigen::SparseLU<SpMat> lu(g.M);
  Eigen::VectorXd truth = Eigen::VectorXd::LinSpaced(n, 1050, 950);
  Eigen::VectorXd partial = truth;
  for (int i : {3, 50, 51, 300}) partial[i] = std::nan("");
  std::vector<int> known;
  for (int i = 0; i < n; ++i)
    if (std::isfinite(partial[i])) known.push_back(i);
  struct Expected {
    Eigen::VectorXd mean, var;
    double nees, nees_partial;
  };
  const auto reference = [&] {
    const Eigen::MatrixXd P = Eigen::MatrixXd(f.information()).inverse();
    const Eigen::VectorXd e = truth - f.mean(), ek = e(known);
    const Eigen::MatrixXd Pk = P(known, known);
    return Expected{f.mean(), P.diagonal(), e.dot(P.llt().solve(e)), ek.dot(Pk.llt().solve(ek))};
  };
  const auto moves_on = [&] {  // what the filter does while the snapshot is read
    // (a reset first: after a prediction it changes the shared completion's copy)
    f.reset_variables({7}, Eigen::VectorXd::Constant(1, 1000), Eigen::VectorXd::Constant(1, 400));
    f.predict(g.M, W, lu.solve(f.mean()));
    f.predict(g.M, W, lu.solve(f.mean()));
    const SpMat C = selector(half_exterior(g, 1), n);
    f.update(C, Eigen::VectorXd::Constant(C.rows(), 9.0), C * truth);
    f.predict(g.M, W, lu.solve(f.mean()));
  };
  for (int k = 0; k < 3; ++k) f.predict(g.M, W, lu.solve(f.mean()));
  for (const bool after_update : {false, true}) {
    if (after_update) {
      const SpMat C = selector(half_exterior(g, 0), n);
      f.update(C, Eigen::VectorXd::Constant(C.rows(), 9.0), C * truth);
    }
    const std::unique_ptr<const BeliefSnapshot> snap = f.snapshot();
    const Expected ref = reference();  // (forms Y: the snapshot still computes its own factor)
    Eigen::VectorXd mean, var;
    double nees = 0, nees_partial = 0;
    std::thread reader([&] {
      nees = snap->nees(truth);
      var = snap->marginal_variances();
      nees_partial = snap->nees(partial);
      mean = snap->mean();
    });
    moves_on();
    reader.join();
    const std::string when = after_update ? "after an update" : "after a prediction";
    EXPECT_EQ(mean, ref.mean) << when;
    EXPECT_LT(((var - ref.var).array().abs() / ref.var.array()).maxCoeff(), 1e-10) << when;
    EXPECT_NEAR(nees, ref.nees, 1e-9 * ref.nees) << when;
    EXPECT_NEAR(nees_partial, ref.nees_partial, 1e-9 * ref.nees_partial) << when;
    // Read again after the filter moved: the same numbers, and not the filter's.
    EXPECT_EQ(snap->nees(truth), nees) << when;
    EXPECT_EQ(snap->marginal_variances(), var) << when;
    EXPECT_GT(std::abs(f.nees(truth) - nees), 1e-6 * nees) << when;
  }
}

TEST(InformationFilter, BadResetsNameTheEntry) {
  InformationFilter f;
  DenseKalmanFilter d;
  f.add_variables(Eigen::VectorXd::Constant(3, 1000), Eigen::VectorXd::Constant(3, 100));
  d.add_variables(Eigen::VectorXd::Constant(3, 1000), Eigen::VectorXd::Constant(3, 100));
  const auto message = [](Filter& filter, const std::vector<int>& idx, double var) {
    try {
      filter.reset_variables(idx, Eigen::VectorXd::Constant(static_cast<Eigen::Index>(idx.size()), 1000),
                             Eigen::VectorXd::Constant(static_cast<Eigen::Index>(idx.size()), var));
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  for (Filter* filter : {static_cast<Filter*>(&f), static_cast<Filter*>(&d)}) {
    EXPECT_NE(message(*filter, {3}, 100).find("index 3 (entry 0) outside the state of 3"), std::string::npos);
    EXPECT_NE(message(*filter, {1, 1}, 100).find("index 1 given twice"), std::string::npos);
    EXPECT_NE(message(*filter, {2}, 0).find("variable 2 has mean"), std::string::npos);
  }
}

// The serial scope must hold regions with their own num_threads clause
// (CHOLMOD's supernodal loops ask for 4) to one thread, and put the
// caller's settings back. Reference: omp_get_num_threads() in the region.
TEST(ThreadScope, SerialScopeHoldsNumThreadsClausesToOneThread) {
  const auto team = [] {
    int n = 0;
#pragma omp parallel num_threads(3)
    {
#pragma omp single
      n = omp_get_num_threads();
    }
    return n;
  };
  const int threads = omp_get_max_threads(), levels = omp_get_max_active_levels();
  ASSERT_EQ(team(), 3);  // the clause wins over OMP_NUM_THREADS outside a scope
  {
    const fieldsense::detail::ThreadScope serial(true);
    EXPECT_EQ(team(), 1);
    EXPECT_EQ(omp_get_max_threads(), 1);
  }
  EXPECT_EQ(team(), 3);
  EXPECT_EQ(omp_get_max_threads(), threads);
  EXPECT_EQ(omp_get_max_active_levels(), levels);
  {
    const fieldsense::detail::ThreadScope parallel(false);
    EXPECT_EQ(team(), 3);
  }
}

}  // namespace
}  // namespace fieldsense::filter
