// References: conservation of Σ C T (exact for the implicit step), the
// analytic series solution of a convectively cooled slab (roots of
// ζ tan ζ = Bi), a fine explicit RK4 integration, the first-order
// convergence of backward Euler, and the AM part's own counts.
#include "fieldsense/model/heat_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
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
  o.entering = "deposition";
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

// Reference: the same model with points entering when laid. With
// `entering: bead` the state also holds the current bead's points not laid
// yet; on the laid points every step must be the same — mean, M, W — and
// the held points must be frozen and uncoupled (identity rows and columns
// of M), reset exactly when laid, while M's pattern changes only at bead
// starts and layer changes.
TEST(DepositionHeatModel, BeadEnteringEqualsDepositionOnTheLaidPoints) {
  const int layers = 2;
  auto part = small_part(layers);
  HeatModelOptions od, ob;
  od.entering = "deposition";
  ob.entering = "bead";
  DepositionHeatModel dep(part, od), bead(part, ob);
  const double dt = 0.3;
  Eigen::VectorXd md(0), mb(0);
  long pattern_changes_dep = 0, pattern_changes_bead = 0, resets = 0, steps = 0;
  std::vector<int> outer_b, inner_b, outer_d, inner_d;
  const auto changed = [](const Eigen::SparseMatrix<double>& M, std::vector<int>& outer, std::vector<int>& inner) {
    const bool same = static_cast<Eigen::Index>(outer.size()) == M.cols() + 1 &&
                      std::equal(outer.begin(), outer.end(), M.outerIndexPtr()) &&
                      static_cast<Eigen::Index>(inner.size()) == M.nonZeros() && std::equal(inner.begin(), inner.end(), M.innerIndexPtr());
    outer.assign(M.outerIndexPtr(), M.outerIndexPtr() + M.cols() + 1);
    inner.assign(M.innerIndexPtr(), M.innerIndexPtr() + M.nonZeros());
    return !same;
  };
  double worst_mean = 0, worst_M = 0;
  for (double t = 0; t + dt <= part->path.end_time(); t += dt) {
    const ModelStep sd = dep.step(t, t + dt, md), sb = bead.step(t, t + dt, mb);
    ++steps;
    pattern_changes_dep += changed(sd.M, outer_d, inner_d);
    pattern_changes_bead += changed(sb.M, outer_b, inner_b);
    const std::vector<int>& ad = dep.active();
    const std::vector<int>& ab = bead.active();
    std::vector<int> where(static_cast<size_t>(part->points.size()), -1);  // id → bead state index
    for (size_t k = 0; k < ab.size(); ++k) where[static_cast<size_t>(ab[k])] = static_cast<int>(k);
    // The laid points are the same set; the others are not laid by t + dt.
    int laid = 0;
    for (int g : ab) laid += part->deposited(g, t + dt);
    ASSERT_EQ(laid, static_cast<int>(ad.size())) << "t = " << t;
    for (int g : ad) ASSERT_GE(where[static_cast<size_t>(g)], 0) << "point " << g << " at t = " << t;
    for (int k : sb.reset) {
      const int g = ab[static_cast<size_t>(k)];
      EXPECT_GT(part->deposition_time[static_cast<size_t>(g)], t);
      EXPECT_LE(part->deposition_time[static_cast<size_t>(g)], t + dt);
      ++resets;
    }
    // Mean, W and M on the laid points.
    for (size_t a = 0; a < ad.size(); ++a) {
      const int kb = where[static_cast<size_t>(ad[a])];
      worst_mean = std::max(worst_mean, std::abs(sd.mean[static_cast<Eigen::Index>(a)] - sb.mean[kb]));
      EXPECT_EQ(sd.W[static_cast<Eigen::Index>(a)], sb.W[kb]);
    }
    for (int c = 0; c < sd.M.outerSize(); ++c)
      for (Eigen::SparseMatrix<double>::InnerIterator it(sd.M, c); it; ++it)
        worst_M = std::max(worst_M, std::abs(it.value() - sb.M.coeff(where[static_cast<size_t>(ad[static_cast<size_t>(it.row())])],
                                                                     where[static_cast<size_t>(ad[static_cast<size_t>(c)])])));
    // The held points: identity rows and columns, frozen at the deposition temperature.
    for (int c = 0; c < sb.M.outerSize(); ++c)
      for (Eigen::SparseMatrix<double>::InnerIterator it(sb.M, c); it; ++it) {
        const bool held = !part->deposited(ab[static_cast<size_t>(c)], t + dt) || !part->deposited(ab[static_cast<size_t>(it.row())], t + dt);
        if (held) {
          ASSERT_EQ(it.value(), it.row() == c ? 1.0 : 0.0) << "M(" << it.row() << ", " << c << ") at t = " << t;
        }
      }
    for (size_t k = 0; k < ab.size(); ++k)
      if (!part->deposited(ab[k], t + dt)) {
        ASSERT_EQ(sb.mean[static_cast<Eigen::Index>(k)], od.material.deposition_temperature);
      }
    md = sd.mean, mb = sb.mean;
  }
  std::cout << steps << " steps: M's pattern changed " << pattern_changes_dep << " times entering by deposition, " << pattern_changes_bead
            << " by bead; " << resets << " resets; worst |Δmean| " << worst_mean << " K, |ΔM| " << worst_M << "\n";
  EXPECT_LT(worst_mean, 1e-9);
  EXPECT_LT(worst_M, 1e-15);
  EXPECT_GT(resets, 500);
  // Three beads per layer; a bead start and a layer change may fall in different steps.
  EXPECT_LE(pattern_changes_bead, 3 * layers + layers + 1);
  EXPECT_GT(pattern_changes_dep, 10 * pattern_changes_bead);
}

// Reference: CVODE at reltol 1e-10 on the same network (radiation on,
// couplings to fixed temperatures); the linearly implicit step converges
// at first order in dt, and conserves Σ C T exactly when adiabatic.
TEST(NetworkStepper, ConvergesAtFirstOrderAndConservesEnergy) {
  ThermalNetwork net = two_layer_network(true);
  net.fixed_G.head(40).setConstant(0.02);
  net.fixed_T.head(40).setConstant(500);
  const Eigen::VectorXd T0 = random_temperatures(net.size(), 4);
  Eigen::VectorXd ref = T0;
  CvodeOptions tight;
  tight.relative_tolerance = 1e-10;
  tight.absolute_tolerance = 1e-8;
  NetworkIntegrator integ(net, tight);
  integ.integrate(ref, 0, 3.0);
  std::vector<double> err;
  for (double dt : {0.3, 0.15, 0.075}) {
    NetworkStepper s;
    Eigen::VectorXd T = T0;
    for (int k = 0; k < static_cast<int>(std::lround(3.0 / dt)); ++k) s.step(net, T, dt);
    EXPECT_EQ(s.factorizations(), 1);  // the structure did not change
    err.push_back((T - ref).cwiseAbs().maxCoeff());
  }
  for (size_t k = 1; k < err.size(); ++k) EXPECT_NEAR(std::log2(err[k - 1] / err[k]), 1.0, 0.2) << err[k - 1] << " → " << err[k];
  EXPECT_LT(err.back(), 10.0);  // K, from 400–1700 K over 3 s
  ThermalNetwork adiabatic = two_layer_network(false);
  adiabatic.convection = 0;
  adiabatic.fixed_G.setZero();
  Eigen::VectorXd T = T0;
  NetworkStepper s;
  for (int k = 0; k < 200; ++k) s.step(adiabatic, T, 0.15);
  EXPECT_NEAR(adiabatic.energy(T) / adiabatic.energy(T0), 1.0, 1e-12);
}

// Reference: the same part with every layer in the window (CVODE over the
// whole deposited part; the plate beside it). With two active layers the
// retired ones go on in the background and the window couples to their
// temperatures: the means of the points both hold agree to a small part of
// the temperature rise, and with no losses Σ C T of points and plate is
// the entering energy to 1 % (the two sides are coupled across the step,
// not solved together).
TEST(DepositionHeatModel, BackgroundFollowsTheWholeWindow) {
  geometry::AmPartOptions po;
  po.outer_length = 0.024, po.outer_width = 0.016, po.beads_per_layer = 1, po.layers = 6;
  po.substrate_length = 0.04, po.substrate_width = 0.03, po.substrate_thickness = 0.006;
  auto part = std::make_shared<const geometry::AmPart>(geometry::make_am_part(po));
  HeatModelOptions all, two;
  all.entering = two.entering = "deposition";
  all.active_layers = po.layers;
  two.active_layers = 2;
  DepositionHeatModel a(part, all), b(part, two);
  EXPECT_EQ(a.plate_nodes(), 10 * 8 * 2);  // 4 mm in plane, two levels through 6 mm
  Eigen::VectorXd ma(0), mb(0);
  const double dt = 0.15;
  double worst = 0, t = 0;
  for (; t + dt <= part->path.end_time() + 10; t += dt) {
    const ModelStep sa = a.step(t, t + dt, ma), sb = b.step(t, t + dt, mb);
    ma = sa.mean, mb = sb.mean;
    std::vector<int> where(static_cast<size_t>(part->points.size()), -1);
    for (size_t k = 0; k < a.active().size(); ++k) where[static_cast<size_t>(a.active()[k])] = static_cast<int>(k);
    for (size_t k = 0; k < b.active().size(); ++k)
      worst = std::max(worst, std::abs(mb[static_cast<Eigen::Index>(k)] - ma[where[static_cast<size_t>(b.active()[k])]]));
  }
  // Every retired point of b against a's state.
  const Eigen::VectorXd& bg = b.node_temperatures();
  double worst_bg = 0;
  for (size_t k = 0; k < a.active().size(); ++k) {
    const int g = a.active()[k];
    if (part->layer[static_cast<size_t>(g)] < po.layers - 2) worst_bg = std::max(worst_bg, std::abs(bg[g] - ma[static_cast<Eigen::Index>(k)]));
  }
  std::cout << "window of 2 layers against all 6: worst |Δ| " << worst << " K in the window, " << worst_bg << " K retired at t = " << t << "\n";
  const double rise = all.material.deposition_temperature - all.material.ambient_temperature;
  EXPECT_LT(worst, 0.02 * rise);
  EXPECT_LT(worst_bg, 0.02 * rise);
  // Energy with no losses.
  HeatModelOptions lossless = two;
  lossless.material.convection = 0, lossless.radiation = false;
  DepositionHeatModel c(part, lossless);
  Eigen::VectorXd mc(0);
  const auto energy = [&](const DepositionHeatModel& m, const Eigen::VectorXd& x) {
    const double cp = m.options().material.density * m.options().material.specific_heat;
    const Eigen::VectorXd& T = m.node_temperatures();
    double e = 0;
    for (int g = 0; g < part->points.size(); ++g)
      if (std::isfinite(T[g])) e += cp * part->lattice_spacing.prod() * T[g];
    e += cp * po.substrate_length * po.substrate_width * po.substrate_thickness / m.plate_nodes() * T.tail(m.plate_nodes()).sum();
    (void)x;
    return e;
  };
  const double cp = lossless.material.density * lossless.material.specific_heat;
  const double e0 = energy(c, mc);
  double entered = 0;
  for (double tc = 0; tc + dt <= part->path.end_time(); tc += dt) {
    const ModelStep s = c.step(tc, tc + dt, mc);
    entered += static_cast<double>(s.entering.size()) * cp * part->lattice_spacing.prod() * lossless.material.deposition_temperature;
    mc = s.mean;
  }
  // node_temperatures() holds the state's points at the last step's start: refresh with the mean.
  Eigen::VectorXd T = c.node_temperatures();
  for (size_t k = 0; k < c.active().size(); ++k) T[c.active()[k]] = mc[static_cast<Eigen::Index>(k)];
  double e1 = cp * po.substrate_length * po.substrate_width * po.substrate_thickness / c.plate_nodes() * T.tail(c.plate_nodes()).sum();
  for (int g = 0; g < part->points.size(); ++g)
    if (std::isfinite(T[g])) e1 += cp * part->lattice_spacing.prod() * T[g];
  std::cout << "lossless: energy " << e1 << " J against " << e0 + entered << " J entered\n";
  // Measured +0.56 %: the trapezoid over-states what the fresh first layer
  // gives the plate while it cools fast (its mean over the step is below
  // the average of its ends).
  EXPECT_NEAR(e1 / (e0 + entered), 1.0, 1e-2);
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
  o = HeatModelOptions{};
  o.entering = "layer";
  try {
    o.validate();
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("model.entering = 'layer': must be one of bead, deposition"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace fieldsense::model
