// References: the analytic cooling of a block (the product of three slab
// series, roots of ζ tan ζ = Bi), Rosenthal's quasi-steady moving point
// source on a thick plate, the energy balance of a deposition run, and the
// deposited volume of the AM part.
#include "fieldsense/runner/process/voxel_simulator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "fieldsense/error.h"

namespace fieldsense::runner::process {
namespace {

// θ/θ0 of a slab of half-thickness L cooled on both faces (Bi = hL/k).
double slab(double x, double L, double Fo, double Bi) {
  double sum = 0;
  for (int n = 0; n < 60; ++n) {
    // Root of ζ tan ζ = Bi in (nπ, nπ + π/2), bisection.
    double lo = n * std::numbers::pi + 1e-12, hi = n * std::numbers::pi + 0.5 * std::numbers::pi - 1e-12;
    for (int it = 0; it < 200; ++it) {
      const double mid = 0.5 * (lo + hi);
      (mid * std::tan(mid) - Bi > 0 ? hi : lo) = mid;
    }
    const double z = 0.5 * (lo + hi);
    sum += 4 * std::sin(z) / (2 * z + std::sin(2 * z)) * std::exp(-z * z * Fo) * std::cos(z * x / L);
  }
  return sum;
}

ProcessOptions constant_properties() {
  ProcessOptions o;
  o.material.conductivity = PropertyTable::constant(20);
  o.material.specific_heat = PropertyTable::constant(500);
  o.material.latent_heat = 0;
  o.material.emissivity = 0;
  o.relative_tolerance = 1e-6;
  o.absolute_tolerance = 1e-4;
  return o;
}

TEST(VoxelSimulator, BlockCoolingMatchesTheSlabSeriesProduct) {
  ProcessOptions o = constant_properties();
  o.material.convection = 500;
  o.initial_temperature = 600;
  o.output_interval = 30;
  o.birth_interval = 30;
  const double L = 0.01;  // half-size, m
  VoxelSimulator sim(box_scenario({-L, -L, -L}, {L, L, L}, 0.001, 60.0), o);
  ProcessFrame last;
  sim.run([&](const ProcessFrame& f) { last = f; });
  ASSERT_NEAR(last.time, 60.0, 1e-9);
  const double alpha = 20.0 / (7900 * 500), Fo = alpha * 60.0 / (L * L), Bi = 500 * L / 20;
  const auto P = sim.node_positions();
  double worst = 0;
  for (int i = 0; i < P.rows(); ++i) {
    const double theta = slab(P(i, 0), L, Fo, Bi) * slab(P(i, 1), L, Fo, Bi) * slab(P(i, 2), L, Fo, Bi);
    const double sim_theta = (last.temperature[static_cast<size_t>(i)] - 300.0) / 300.0;
    worst = std::max(worst, std::abs(sim_theta / theta - 1));
  }
  std::cout << "block cooling, Bi = " << Bi << ", Fo = " << Fo << ": worst relative error of θ " << worst << "\n";
  EXPECT_LT(worst, 0.01);
}

TEST(VoxelSimulator, MovingSourceMatchesRosenthal) {
  ProcessOptions o = constant_properties();
  o.material.convection = 0;
  o.source.efficiency = 1;
  o.source.a_front = o.source.a_rear = o.source.b = o.source.c = 0.001;
  o.source.f_front = o.source.f_rear = 1;
  o.output_interval = 30;
  o.birth_interval = 30;
  o.relative_tolerance = 1e-5;
  const double P = 200, v = 0.001, top = 0.0;
  // 1 mm cells around the path, growing toward a plate large enough that
  // no heat reaches its (adiabatic) faces: the semi-infinite body.
  const Eigen::AlignedBox3d fine(Eigen::Vector3d(-0.03, -0.008, -0.008), Eigen::Vector3d(0.03, 0.008, top));
  VoxelSimulator sim(box_scenario({-0.06, -0.04, -0.05}, {0.06, 0.04, top}, 0.001, 30.0, P, {-0.02, 0, top}, {0.025, 0, top}, v,
                                  1.3, fine),
                     o);
  ProcessFrame last;
  sim.run([&](const ProcessFrame& f) { last = f; });
  const Eigen::Vector3d src(-0.02 + v * 30.0, 0, top);
  const double k = 20, alpha = k / (7900 * 500);
  const auto X = sim.node_positions();
  int compared = 0;
  double worst = 0;
  for (int i = 0; i < X.rows(); ++i) {
    const Eigen::Vector3d d = X.row(i).transpose() - src;
    const double R = d.norm();
    if (R < 0.003 || R > 0.006) continue;  // 3 to 6 voxels from the source
    const double ref = P / (2 * std::numbers::pi * k * R) * std::exp(-v * (d.x() + R) / (2 * alpha));
    const double got = last.temperature[static_cast<size_t>(i)] - 300.0;
    if (std::abs(got / ref - 1) > worst) {
      worst = std::abs(got / ref - 1);
      std::cout << "  worse: d = (" << d.transpose() * 1e3 << ") mm, R = " << R * 1e3 << " mm, sim " << got << " K, Rosenthal " << ref << " K\n";
    }
    ++compared;
  }
  std::cout << "Rosenthal: " << compared << " cells 3–6 voxels from the source, worst relative error " << worst << "\n";
  EXPECT_GT(compared, 50);
  EXPECT_LT(worst, 0.05);
}

// Reference: the source's own normalization, η P over the time it is on.
// A path that dives into the block at 63° moves the source along the
// surface's normal as much as along its tangent: the ellipsoid's axes must
// still be the tangent travel direction and the across direction (unit), or
// its lateral extent grows as 1/cos of the slope (2.2× the energy here).
TEST(VoxelSimulator, SourceOnASteepPathDeliversItsPower) {
  ProcessOptions o = constant_properties();
  o.material.convection = 0;
  o.material.emissivity = 0;
  o.output_interval = 0.6;
  o.birth_interval = 0.1;
  const double P = 400, v = 0.005;
  const Eigen::Vector3d from(-0.005, 0, -0.004), to(0.005, 0, -0.024);
  const double on = (to - from).norm() / v;
  VoxelSimulator sim(box_scenario({-0.02, -0.02, -0.04}, {0.02, 0.02, 0}, 0.002, on, P, from, to, v), o);
  const ProcessSummary s = sim.run([](const ProcessFrame&) {});
  std::cout << "steep path: " << s.energy_in << " J in over " << on << " s, η P t = " << o.source.efficiency * P * on << " J\n";
  EXPECT_NEAR(s.energy_in / (o.source.efficiency * P * on), 1.0, 0.02);
}

geometry::AmPart small_part() {
  geometry::AmPartOptions p;
  p.outer_length = 0.030;
  p.outer_width = 0.020;
  p.beads_per_layer = 1;
  p.layers = 2;
  p.substrate_length = 0.05;
  p.substrate_width = 0.04;
  p.substrate_thickness = 0.006;
  return geometry::make_am_part(p);
}

TEST(VoxelSimulator, DepositionConservesEnergyAndBirthFollowsTheDeposit) {
  const geometry::AmPart part = small_part();
  ProcessOptions o;
  VoxelSimulator sim(am_part_scenario(part, o), o);
  // Birth: the present part cells' volume equals the deposited volume (to
  // one voxel column at the torch front; exactly at the end).
  const auto X = sim.node_positions();
  const std::vector<double> act = sim.node_activation();
  const auto& g = sim.scenario().grid;
  const double cross = part.options.bead_width * part.options.layer_height;
  for (double t : {3.0, 7.5, part.path.end_time()}) {
    double v = 0;
    for (size_t i = 0; i < act.size(); ++i) {
      if (X(static_cast<Eigen::Index>(i), 2) < 0 || act[i] > t) continue;
      const long c = sim.node_cells()[i];
      const int a = static_cast<int>(c % g.nx()), b = static_cast<int>((c / g.nx()) % g.ny()),
                kk = static_cast<int>(c / (static_cast<long>(g.nx()) * g.ny()));
      v += (g.x[static_cast<size_t>(a) + 1] - g.x[static_cast<size_t>(a)]) * (g.y[static_cast<size_t>(b) + 1] - g.y[static_cast<size_t>(b)]) *
           (g.z[static_cast<size_t>(kk) + 1] - g.z[static_cast<size_t>(kk)]);
    }
    EXPECT_NEAR(v, part.deposited_volume(t), t >= part.path.end_time() ? 1e-12 : 2 * cross * o.voxel) << "t = " << t;
  }
  const ProcessSummary s = sim.run([](const ProcessFrame&) {});
  std::cout << "deposition: in " << s.energy_in << " J, lost " << s.energy_lost << " J, stored " << s.energy_stored
            << " J, balance error " << s.balance_error() << ", peak " << s.peak_temperature << " K, " << s.steps << " steps, "
            << s.restarts << " restarts\n";
  EXPECT_GT(s.energy_in, 0.5 * 0.8 * 1500 * 8.0);  // most of η P over the depositing time reaches material
  EXPECT_LT(std::abs(s.balance_error()), 0.01);
  EXPECT_GT(s.peak_temperature, 1700);
}

// The source's heat per cell, as the simulation computes it (separable
// per grid line when the torch runs along a grid axis), against Goldak's
// density summed over each cell's 27 midpoints here, at times on beads
// along x and along y (a path off the grid axes takes the general rule,
// which SourceOnASteepPathDeliversItsPower covers).
TEST(VoxelSimulator, SourceHeatPerCellIsGoldaksMidpointRule) {
  const geometry::AmPart part = small_part();
  ProcessOptions o;
  VoxelSimulator sim(am_part_scenario(part, o), o);
  const auto X = sim.node_positions();
  const auto& g = sim.scenario().grid;
  const auto& path = sim.scenario().source_path;
  const Eigen::Vector3d nrm = sim.scenario().source_normal;
  int along_x = 0, along_y = 0;
  for (const auto& seg : path.segments) {
    if (!seg.depositing()) continue;
    const Eigen::Vector3d dir = (seg.p_end - seg.p_start).normalized();
    int& seen = std::abs(dir.x()) > 0.99 ? along_x : along_y;
    if (seen >= 2) continue;
    ++seen;
    const double t = 0.5 * (seg.t_start + seg.t_end);
    const Eigen::Vector3d ps = path.position(t);
    const std::vector<double> q = sim.source_powers(t);
    double max_q = 0, max_diff = 0, sum = 0;
    for (size_t i = 0; i < q.size(); ++i) {
      const long c = sim.node_cells()[i];
      const int a = static_cast<int>(c % g.nx()), b = static_cast<int>((c / g.nx()) % g.ny()),
                kk = static_cast<int>(c / (static_cast<long>(g.nx()) * g.ny()));
      const Eigen::Vector3d h(g.x[static_cast<size_t>(a) + 1] - g.x[static_cast<size_t>(a)], g.y[static_cast<size_t>(b) + 1] - g.y[static_cast<size_t>(b)],
                              g.z[static_cast<size_t>(kk) + 1] - g.z[static_cast<size_t>(kk)]);
      const Eigen::Vector3d d = X.row(static_cast<Eigen::Index>(i)).transpose() - ps;
      double ref = 0;
      if ((d.cwiseAbs() - 0.5 * h).maxCoeff() <= 3.0 * std::max({o.source.a_front, o.source.a_rear, o.source.b, o.source.c}))
        for (int u = -1; u <= 1; ++u)
          for (int v = -1; v <= 1; ++v)
            for (int w = -1; w <= 1; ++w)
              ref += o.source.density(d + Eigen::Vector3d(u * h.x(), v * h.y(), w * h.z()) / 3.0, dir, nrm, seg.power) / 27.0 * h.prod();
      max_q = std::max(max_q, ref);
      max_diff = std::max(max_diff, std::abs(q[i] - ref));
      sum += q[i];
    }
    EXPECT_GT(max_q, 0) << "t = " << t;
    EXPECT_LT(max_diff, 1e-12 * max_q) << "t = " << t;
    EXPECT_NEAR(sum, o.source.efficiency * seg.power, 0.05 * o.source.efficiency * seg.power) << "t = " << t;  // the quadrature of η P
  }
  EXPECT_EQ(along_x, 2);
  EXPECT_EQ(along_y, 2);
}

// An absurd heat input (1e30 W on a 2 cm block) is too stiff to integrate:
// CVODE's step collapses, and that ends in an error naming the time, the
// step and the hottest cell — not in a loop of "t + h = t" warnings.
TEST(VoxelSimulator, ACollapsingStepIsAnErrorNotAHang) {
  ProcessOptions o = constant_properties();
  o.output_interval = 0.5;
  o.birth_interval = 0.1;
  VoxelSimulator sim(box_scenario({-0.01, -0.01, -0.004}, {0.01, 0.01, 0}, 0.002, 1.0, 1e30, {-0.005, 0, 0}, {0.005, 0, 0}, 0.01), o);
  long frames = 0;
  try {
    sim.run([&](const ProcessFrame&) { ++frames; });
    ADD_FAILURE() << "a 1e30 W source integrated without complaint";
  } catch (const NumericalError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("CVODE stopped at t = "), std::string::npos) << m;
    EXPECT_NE(m.find(", step "), std::string::npos) << m;
    EXPECT_NE(m.find("hottest cell"), std::string::npos) << m;
  }
  EXPECT_GE(frames, 1);  // the initial frame was delivered before the failure
}

TEST(VoxelSimulator, BadOptionsNameTheKey) {
  ProcessOptions o;
  o.material.density = -1;
  try {
    o.validate();
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("process.material.density"), std::string::npos) << e.what();
  }
  ProcessOptions f;
  f.source.f_rear = 1.0;
  EXPECT_THROW(f.validate(), InputError);
  EXPECT_THROW(box_scenario({0, 0, 0}, {0.01, 0.01, 0.01}, 0.001, 1.0, 100, {0.5, 0, 0}, {0.005, 0, 0}, 0.01), InputError);
  EXPECT_THROW(box_scenario({0, 0, 0}, {0.01, 0.01, 0.01}, 0.001, 1.0, 0, {}, {}, 0, 5.0), InputError);
}

}  // namespace
}  // namespace fieldsense::runner::process
