// References: a linear field's gradient (exact), the plane's own gradient
// when the points span only a plane, and a brute-force least-squares fit
// over the k nearest found by sorting every distance.
#include "fieldsense/geometry/point_index.h"

#include <gtest/gtest.h>

#include <Eigen/QR>
#include <algorithm>
#include <numeric>
#include <random>

#include "fieldsense/error.h"

namespace fieldsense::geometry {
namespace {

Vertices random_cloud(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 0.02);
  Vertices p(n, 3);
  for (int i = 0; i < n; ++i) p.row(i) << u(rng), u(rng), u(rng);
  return p;
}

std::vector<int> all(int n) {
  std::vector<int> v(static_cast<size_t>(n));
  std::iota(v.begin(), v.end(), 0);
  return v;
}

TEST(GradientNorms, ALinearFieldsGradientIsExact) {
  const Vertices p = random_cloud(300, 3);
  const Eigen::Vector3d a(1200.0, -500.0, 3000.0);  // K/m
  const Eigen::VectorXd f = (p * a).array() + 900.0;
  const Eigen::VectorXd g = gradient_norms(p, f, all(300), all(300));
  ASSERT_EQ(g.size(), 300);
  for (Eigen::Index i = 0; i < g.size(); ++i) EXPECT_NEAR(g[i], a.norm(), 1e-6 * a.norm()) << i;
}

// Points on the plane z = 0 see only the field's change along it.
TEST(GradientNorms, PointsOnAPlaneGiveTheInPlaneGradient) {
  Vertices p(49, 3);
  for (int i = 0; i < 7; ++i)
    for (int j = 0; j < 7; ++j) p.row(7 * i + j) << 0.001 * i + 0.0001 * j * j, 0.001 * j, 0.0;
  const Eigen::VectorXd f = (p * Eigen::Vector3d(3000.0, 4000.0, 7000.0)).array() + 500.0;
  const Eigen::VectorXd g = gradient_norms(p, f, all(49), {0, 24, 48});
  for (Eigen::Index i = 0; i < 3; ++i) EXPECT_NEAR(g[i], 5000.0, 1e-6 * 5000.0);
}

// A curved field, only some points as neighbours: the least-squares plane
// through each point's 9 nearest among them, the neighbours found by
// sorting every distance.
TEST(GradientNorms, AgreesWithABruteForceFit) {
  const Vertices p = random_cloud(400, 7);
  Eigen::VectorXd f(400);
  for (int i = 0; i < 400; ++i) f[i] = 800 + 2e6 * p(i, 0) * p(i, 1) + 1e5 * std::sin(300 * p(i, 2));
  std::vector<int> among;
  for (int i = 0; i < 400; i += 2) among.push_back(i);
  const std::vector<int> at = {1, 2, 77, 150, 399};
  const Eigen::VectorXd g = gradient_norms(p, f, among, at, 9);
  for (size_t r = 0; r < at.size(); ++r) {
    const Eigen::Vector3d x = p.row(at[r]).transpose();
    std::vector<int> order = among;
    std::sort(order.begin(), order.end(), [&](int a, int b) {
      return (p.row(a).transpose() - x).squaredNorm() < (p.row(b).transpose() - x).squaredNorm();
    });
    Eigen::MatrixXd A(9, 3);
    Eigen::VectorXd b(9);
    for (int j = 0; j < 9; ++j) {
      A.row(j) = p.row(order[static_cast<size_t>(j)]) - x.transpose();
      b[j] = f[order[static_cast<size_t>(j)]] - f[at[r]];
    }
    const double ref = A.householderQr().solve(b).norm();
    EXPECT_NEAR(g[static_cast<Eigen::Index>(r)], ref, 1e-9 * ref) << at[r];
  }
}

TEST(GradientNorms, BadInputNamesItself) {
  const Vertices p = random_cloud(10, 1);
  EXPECT_THROW(gradient_norms(p, Eigen::VectorXd::Zero(9), all(10), all(10)), InputError);
  EXPECT_THROW(gradient_norms(p, Eigen::VectorXd::Zero(10), {0, 10}, all(10)), InputError);
  EXPECT_THROW(gradient_norms(p, Eigen::VectorXd::Zero(10), all(10), {-1}), InputError);
  EXPECT_EQ(gradient_norms(p, Eigen::VectorXd::Zero(10), {}, {3}).size(), 1);  // no neighbours: 0
}

}  // namespace
}  // namespace fieldsense::geometry
