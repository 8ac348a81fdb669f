// The heat model's speed: one filter step of the mean through
// CVODE (BDF + KLU, warm-continued as in a run between captures) plus the
// Jacobian and implicit-step matrix the filter needs, on a 4-layer
// volumetric lattice of n control points with convection and radiation
// (a hot spot on the top layer, as under the torch);
// and one step of the deposition model on the paper's part.
#include <benchmark/benchmark.h>

#include "support/rss.h"

#include <cmath>

#include "fieldsense/geometry/neighbour_graph.h"
#include "fieldsense/model/heat_model.h"

namespace {

using namespace fieldsense;

model::ThermalNetwork lattice_network(int n) {
  const int side = static_cast<int>(std::lround(std::sqrt(n / 4.0)));
  std::vector<std::array<int, 3>> ijk;
  for (int k = 0; k < 4; ++k)
    for (int j = 0; j < side; ++j)
      for (int i = 0; i < side; ++i) ijk.push_back({i, j, k});
  const Eigen::Vector3d h(0.002, 0.002, 0.0015);
  const geometry::NeighbourGraph g = geometry::lattice_graph(ijk, h);
  model::ThermalNetwork net;
  net.ambient = 300;
  net.resize(static_cast<int>(ijk.size()));
  net.convection = 15;
  net.emissivity = 0.7;
  for (int p = 0; p < net.size(); ++p) {
    net.capacity[p] = 7900 * 500 * h.prod();
    if (ijk[static_cast<size_t>(p)][2] == 3) net.exposed_area[p] = h.x() * h.y();
    if (ijk[static_cast<size_t>(p)][2] == 0) {
      net.fixed_G[p] = 20 * h.x() * h.y() / h.z();
      net.fixed_T[p] = 500;
    }
  }
  for (const auto& e : g.edges) net.links.push_back({e.i, e.j, 20 * e.factor});
  return net;
}

void BM_ModelStep(benchmark::State& state) {
  const model::ThermalNetwork net = lattice_network(static_cast<int>(state.range(0)));
  // A field like a run's: 600 K with a 1,600 K hot spot (σ = 5 points) at
  // the centre of the top layer, as under the torch. (A white-noise start
  // is far rougher than any run and makes CVODE take tens of steps.)
  const int side = static_cast<int>(std::lround(std::sqrt(net.size() / 4.0)));
  Eigen::VectorXd T(net.size());
  for (int p = 0; p < net.size(); ++p) {
    const double x = p % side - side / 2.0, y = (p / side) % side - side / 2.0, z = 3 - p / (side * side);
    T[p] = 600 + 1000 * std::exp(-(x * x + y * y + 4 * z * z) / 50.0);
  }
  model::NetworkIntegrator integ(net);
  double t = 0;
  for (; t < 0.3 - 1e-9; t += 0.15) integ.integrate(T, t, t + 0.15);  // CVODE's start-up (order and step ramp)
  const long steps0 = integ.stats().steps;
  for (auto _ : state) {
    const Eigen::SparseMatrix<double> M = model::implicit_step_matrix(net.jacobian(T), 0.15);
    benchmark::DoNotOptimize(M.nonZeros());
    integ.integrate(T, t, t + 0.15);
    t += 0.15;
  }
  state.counters["n"] = net.size();
  state.counters["cvode_steps_per_step"] = static_cast<double>(integ.stats().steps - steps0) / static_cast<double>(state.iterations());
  state.counters["restarts"] = static_cast<double>(integ.stats().restarts);
  fieldsense::bench::report_peak_rss(state);
}
BENCHMARK(BM_ModelStep)->ArgName("n")->RangeMultiplier(4)->Range(1 << 10, 1 << 18)->Unit(benchmark::kMillisecond)->UseRealTime();

// The deposition model over the first 60 s of the default part: events,
// exposure changes and the window, as `fieldsense run` sees them.
void BM_DepositionModelStep(benchmark::State& state) {
  geometry::AmPartOptions po;
  po.layers = 3;
  const auto part = std::make_shared<const geometry::AmPart>(geometry::make_am_part(po));
  long steps = 0;
  for (auto _ : state) {
    model::DepositionHeatModel m(part, model::HeatModelOptions{});
    Eigen::VectorXd mean(0);
    for (double t = 0; t < 60.0; t += 0.15, ++steps) mean = m.step(t, t + 0.15, mean).mean;
  }
  state.counters["steps"] = benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  fieldsense::bench::report_peak_rss(state);
}
BENCHMARK(BM_DepositionModelStep)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
