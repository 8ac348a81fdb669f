// References: conservation of Σ C T (exact for the implicit step), the
// analytic series solution of a convectively cooled slab (roots of
// ζ tan ζ = Bi), a fine explicit RK4 integration, the first-order
// convergence of backward Euler, and the AM part's own counts.
#include "fieldsense/model/heat_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "fieldsense/error.h"

namespace fieldsense::model {
namespace {

std::shared_ptr<const geometry::AmPart> small_part(int layers) {
  geometry::AmPartOptions o;
  o.layers = layers;
  return std::make_shared<const geometry::AmPart>(geometry::make_am_part(o));
}

// The network of the first two layers of the part, all points deposited.
ThermalNetwork two_layer_network(bool radiation) {
  auto part = small_part(2);
  HeatModelOptions o;
  o.radiation = radiation;
  DepositionHeatModel model(part, o);
  std::vector<int> ids(static_cast<size_t>(part->points.size()));
  for (size_t i = 0; i < ids.size(); ++i) ids[i] = static_cast<int>(i);
  return model.network(ids, part->path.end_time(), false);
}

Eigen::VectorXd random_temperatures(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(400, 1700);
  Eigen::VectorXd T(n);
  for (int i = 0; i < n; ++i) T[i] = u(rng);
  return T;
}

TEST(ThermalNetwork, AdiabaticImplicitStepsConserveEnergy) {
  ThermalNetwork net = two_layer_network(false);
  net.convection = 0;
  net.fixed_G.setZero();
  Eigen::VectorXd T = random_temperatures(net.size(), 1);
  const double e0 = net.energy(T);
  for (int k = 0; k < 1000; ++k) T = implicit_step(net, T, 0.15);
  EXPECT_NEAR(net.energy(T) / e0, 1.0, 1e-10);
  // The field has equilibrated towards the mean temperature.
  const double mean = e0 / net.capacity.sum();
  EXPECT_LT((T.array() - mean).abs().maxCoeff(), (random_temperatures(net.size(), 1).array() - mean).abs().maxCoeff());
  // CVODE conserves it to its tolerance.
  Eigen::VectorXd Tc = random_temperatures(net.size(), 1);
  CvodeOptions tight;
  tight.relative_tolerance = 1e-9;
  tight.absolute_tolerance = 1e-7;
  NetworkIntegrator integ(net, tight);
  integ.integrate(Tc, 0, 150);
  EXPECT_NEAR(net.energy(Tc) / e0, 1.0, 1e-7);
}

// The torch's heat input: the power the tool path gives, times the
// efficiency, all of it into the deposited points near the torch; CVODE's
// energy gain equals Σ Q · Δt.
TEST(DepositionHeatModel, HeatInputEntersTheEnergyBalance) {
  auto part = small_part(2);
  HeatModelOptions o;
  o.radiation = false;
  o.heat_input_efficiency = 0.8;
  DepositionHeatModel model(part, o);
  std::vector<int> ids(static_cast<size_t>(part->points.size()));
  for (size_t i = 0; i < ids.size(); ++i) ids[i] = static_cast<int>(i);
  // A time in the middle of a depositing segment of the second layer.
  double tm = -1, power = 0;
  for (const auto& seg : part->path.segments)
    if (seg.depositing() && seg.p_start.z() > part->path.segments.front().p_start.z() + 1e-6) {
      tm = 0.5 * (seg.t_start + seg.t_end), power = seg.power;
      break;
    }
  ASSERT_GT(tm, 0);
  ThermalNetwork net = model.network(ids, part->path.end_time(), false);
  net.convection = 0;
  net.fixed_G.setZero();
  model.add_heat_input(net, ids, tm - 0.05, tm + 0.05);
  const double Q = net.source.sum();
  EXPECT_NEAR(Q, 0.8 * power, 1e-9 * power);
  Eigen::VectorXd T = random_temperatures(net.size(), 3);
  const double e0 = net.energy(T);
  CvodeOptions tight;
  tight.relative_tolerance = 1e-10;
  tight.absolute_tolerance = 1e-8;
  NetworkIntegrator integ(net, tight);
  integ.integrate(T, 0, 2.0);
  EXPECT_NEAR((net.energy(T) - e0) / (Q * 2.0), 1.0, 1e-6);
  // No power on a travel segment or before the path: no input.
  ThermalNetwork off = model.network(ids, part->path.end_time(), false);
  model.add_heat_input(off, ids, part->path.end_time() + 1, part->path.end_time() + 2);
  EXPECT_EQ(off.source.sum(), 0.0);
}

TEST(ThermalNetwork, JacobianMatchesFiniteDifferences) {
  const ThermalNetwork net = two_layer_network(true);
  const Eigen::VectorXd T = random_temperatures(net.size(), 2);
  const Eigen::MatrixXd J = Eigen::MatrixXd(net.jacobian(T));
  for (int j : {0, 17, 300, net.size() - 1}) {
    const double e = 1e-3;
    Eigen::VectorXd tp = T, tm = T;
    tp[j] += e;
    tm[j] -= e;
    const Eigen::VectorXd col = (net.rhs(tp) - net.rhs(tm)) / (2 * e);
    EXPECT_LT((col - J.col(j)).cwiseAbs().maxCoeff(), 1e-6 * J.col(j).cwiseAbs().maxCoeff()) << j;
  }
}

// Slab 0 ≤ x ≤ L, insulated at 0, convection to T∞ at L, Bi = hL/k = 5.
// θ/θ0 = Σ Cn exp(−ζn² Fo) cos(ζn x/L), Cn = 4 sin ζn / (2ζn + sin 2ζn).
double slab_exact(double x_over_L, double fo, double bi) {
  double sum = 0;
  for (int n = 0; n < 200; ++n) {
    // Root of ζ tan ζ = Bi in (nπ, nπ + π/2), by bisection.
    double lo = n * std::numbers::pi + 1e-12, hi = n * std::numbers::pi + std::numbers::pi / 2 - 1e-12;
    for (int it = 0; it < 200; ++it) {
      const double mid = 0.5 * (lo + hi);
      (mid * std::tan(mid) - bi < 0 ? lo : hi) = mid;
    }
    const double z = 0.5 * (lo + hi);
    sum += 4 * std::sin(z) / (2 * z + std::sin(2 * z)) * std::exp(-z * z * fo) * std::cos(z * x_over_L);
  }
  return sum;
}

TEST(ThermalNetwork, ConvectiveSlabMatchesTheSeriesSolution) {
  const double L = 0.01, k = 20, rho = 7900, cp = 500, bi = 5, h = bi * k / L;
  const int n = 200;
  const double dx = L / n, area = 1.0;
  ThermalNetwork net;
  net.ambient = 300;
  net.resize(n);
  net.convection = h;
  for (int i = 0; i < n; ++i) net.capacity[i] = rho * cp * dx * area;
  for (int i = 0; i + 1 < n; ++i) net.links.push_back({i, i + 1, k * area / dx});
  // The surface is half a cell beyond the last point: convection and the
  // half-cell's conduction in series, as an equivalent fixed coupling.
  net.fixed_G[n - 1] = 1.0 / (1.0 / (h * area) + 0.5 * dx / (k * area));
  net.fixed_T[n - 1] = net.ambient;
  net.convection = 0;
  const double T0 = 1300, tau = L * L / (k / (rho * cp));
  Eigen::VectorXd T = Eigen::VectorXd::Constant(n, T0);
  CvodeOptions tight;
  tight.relative_tolerance = 1e-9;
  tight.absolute_tolerance = 1e-8;
  NetworkIntegrator integ(net, tight);
  double t = 0;
  for (double fo : {0.1, 0.5, 1.0}) {
    integ.integrate(T, t, fo * tau);
    t = fo * tau;
    double worst = 0;
    for (int i = 0; i < n; ++i) {
      const double exact = 300 + (T0 - 300) * slab_exact((i + 0.5) / n, fo, bi);
      worst = std::max(worst, std::abs(T[i] - exact));
    }
    EXPECT_LT(worst, 0.01 * (T0 - 300)) << "Fo = " << fo;
    EXPECT_LT(worst, 0.001 * (T0 - 300)) << "Fo = " << fo;  // what it actually reaches
  }
}

TEST(ThermalNetwork, RadiationCvodeMatchesFineExplicitReference) {
  const ThermalNetwork net = two_layer_network(true);
  Eigen::VectorXd T = random_temperatures(net.size(), 3);
  Eigen::VectorXd ref = T;
  const double t_end = 5.0, h = 2e-3;
  for (int s = 0; s < static_cast<int>(t_end / h + 0.5); ++s) {  // classical RK4
    const Eigen::VectorXd k1 = net.rhs(ref), k2 = net.rhs(ref + 0.5 * h * k1), k3 = net.rhs(ref + 0.5 * h * k2),
                          k4 = net.rhs(ref + h * k3);
    ref += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  CvodeOptions tight;
  tight.relative_tolerance = 1e-8;
  tight.absolute_tolerance = 1e-6;
  NetworkIntegrator integ(net, tight);
  integ.integrate(T, 0, t_end);
  EXPECT_LT(((T - ref).array() / ref.array()).abs().maxCoeff(), 1e-4);
  EXPECT_GT(integ.stats().steps, 0);
  EXPECT_GT(integ.stats().jac_evals, 0);
}

TEST(ThermalNetwork, LinearImplicitStepConvergesAtFirstOrder) {
  const ThermalNetwork net = two_layer_network(false);
  const Eigen::VectorXd T0 = random_temperatures(net.size(), 4);
  Eigen::VectorXd exact = T0;
  CvodeOptions tight;
  tight.relative_tolerance = 1e-10;
  tight.absolute_tolerance = 1e-9;
  NetworkIntegrator(net, tight).integrate(exact, 0, 3.0);
  std::vector<double> err;
  for (double dt : {0.3, 0.15, 0.075, 0.0375}) {
    Eigen::VectorXd T = T0;
    for (int k = 0; k < static_cast<int>(3.0 / dt + 0.5); ++k) T = implicit_step(net, T, dt);
    err.push_back((T - exact).cwiseAbs().maxCoeff());
  }
  for (size_t i = 1; i < err.size(); ++i) {
    const double order = std::log2(err[i - 1] / err[i]);
    EXPECT_NEAR(order, 1.0, 0.15) << "dt halving " << i << ": errors " << err[i - 1] << " → " << err[i];
  }
}

TEST(DepositionHeatModel, EnterLeaveEventsFollowTheLayers) {
  auto part = small_part(6);
  HeatModelOptions o;
  DepositionHeatModel model(part, o);
  std::vector<int> entered(6, 0), left(6, 0);
  Eigen::VectorXd mean(0);
  const double dt = 0.6;  // coarse steps keep the test short; events are exact at any step
  size_t max_state = 0;
  std::vector<int> previous;
  for (double t = 0; t < part->path.end_time() + dt; t += dt) {
    const ModelStep s = model.step(t, t + dt, mean);
    for (int idx : s.leaving) ++left[static_cast<size_t>(part->layer[static_cast<size_t>(previous[static_cast<size_t>(idx)])])];
    for (int g : s.entering) ++entered[static_cast<size_t>(part->layer[static_cast<size_t>(g)])];
    ASSERT_EQ(s.mean.size(), static_cast<Eigen::Index>(model.active().size()));
    ASSERT_EQ(s.M.rows(), s.mean.size());
    ASSERT_EQ(s.W.size(), s.mean.size());
    EXPECT_TRUE(s.mean.allFinite());
    max_state = std::max(max_state, model.active().size());
    for (int g : model.active()) EXPECT_GT(part->layer[static_cast<size_t>(g)], model.top_layer() - 4);
    mean = s.mean;
    previous = model.active();
  }
  for (int l = 0; l < 6; ++l) EXPECT_EQ(entered[static_cast<size_t>(l)], 456) << "layer " << l;
  for (int l = 0; l < 2; ++l) EXPECT_EQ(left[static_cast<size_t>(l)], 456) << "layer " << l;
  for (int l = 2; l < 6; ++l) EXPECT_EQ(left[static_cast<size_t>(l)], 0) << "layer " << l;
  EXPECT_EQ(max_state, 4u * 456u);
  // Everything cooled from the deposition temperature, nothing below ambient.
  EXPECT_LT(mean.maxCoeff(), 1700);
  EXPECT_GT(mean.minCoeff(), 300);
}

TEST(DepositionHeatModel, BadOptionsNameTheKey) {
  HeatModelOptions o;
  o.material.density = -1;
  try {
    o.validate();
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("model.material.density = -1"), std::string::npos) << e.what();
  }
  o = HeatModelOptions{};
  o.active_layers = 0;
  EXPECT_THROW(o.validate(), InputError);
  o = HeatModelOptions{};
  o.material.emissivity = 1.5;
  EXPECT_THROW(o.validate(), InputError);
  o = HeatModelOptions{};
  o.cvode.relative_tolerance = 0;
  EXPECT_THROW(o.validate(), InputError);
}

}  // namespace
}  // namespace fieldsense::model
