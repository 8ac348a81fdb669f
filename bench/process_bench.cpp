// The ground-truth process: point queries of the look-up table
// (trilinear in space, linear in time — what every rendered pixel and every
// error metric costs; target ≥ 10⁷ queries/s on 2 cores) at 1 and 2
// threads; and the voxel simulation of the default part (12 layers, 1 mm
// voxels, CVODE BDF + SPGMR) over its first seconds, as simulated seconds per
// wall second with the voxel count and CVODE's work — the target is the
// whole part in ≤ 10 min; the report projects the full time from the rate.
#include "build_paths.h"
#include <benchmark/benchmark.h>
#include <omp.h>

#include <random>

#include "fieldsense/geometry/am_part.h"
#include "fieldsense/geometry/mesh_io.h"
#include "fieldsense/runner/experiment/scenario_config.h"
#include "fieldsense/runner/process/voxel_simulator.h"
#include "support/linear_table.h"
#include "support/rss.h"

namespace {

using namespace fieldsense;

// 1,000,000 points in a 64 × 64 × 16 mm box of 0.5 mm cells (524,288
// nodes, 2 MB per frame) at times between the two frames: `order` 0 =
// uniformly random points (every query a cache miss: the worst case), 1 =
// a raster of rows across a tilted plane, the order a camera's pixels come in.
void BM_TableQueries(benchmark::State& state) {
  omp_set_num_threads(static_cast<int>(state.range(0)));
  const bool raster = state.range(1) == 1;
  const Eigen::Vector3d lo(0, 0, 0), hi(0.064, 0.064, 0.016);
  const auto gt = bench::linear_table(lo, hi, 0.0005);
  constexpr int kQueries = 1'000'000;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  Eigen::Matrix<double, Eigen::Dynamic, 3> p(kQueries, 3);
  for (int i = 0; i < kQueries; ++i) {
    if (raster) {
      const double a = (i % 1000) / 1000.0, b = (i / 1000) / 1000.0;
      p.row(i) << 0.001 + 0.062 * a, 0.001 + 0.062 * b, 0.001 + 0.007 * a + 0.007 * b;
    } else {
      p.row(i) << 0.001 + 0.062 * u(rng), 0.001 + 0.062 * u(rng), 0.001 + 0.014 * u(rng);
    }
  }
  double worst = 0;
  double t = 0.25;

  for (auto _ : state) {
    const Eigen::VectorXd T = gt->temperatures(p, t);
    benchmark::DoNotOptimize(T.data());
    state.PauseTiming();
    for (int i = 0; i < kQueries; i += 997) worst = std::max(worst, std::abs(T[i] - bench::linear_field(p.row(i).transpose(), t)));
    t = t < 0.7 ? t + 0.1 : 0.25;
    state.ResumeTiming();
  }
  if (worst > 1e-2) state.SkipWithError("interpolation error above 0.01 K on a linear field");
  state.counters["queries_per_s"] = benchmark::Counter(static_cast<double>(kQueries), benchmark::Counter::kIsIterationInvariantRate);
  state.counters["threads"] = static_cast<double>(state.range(0));
  bench::report_peak_rss(state);
}
BENCHMARK(BM_TableQueries)->ArgNames({"threads", "order"})->ArgsProduct({{1, 2}, {0, 1}})->Unit(benchmark::kMillisecond)->UseRealTime();

// The default scenario's ground truth (configs/default.yaml's part and
// process sections) simulated from t = 0 to `sim_s` s (0: the whole part,
// 573 s) on `threads` threads (the cells' loops and CVODE's vectors).
void BM_SimulateDefaultPart(benchmark::State& state) {
  const runner::ScenarioConfig config = runner::load_scenario("");
  const geometry::AmPart part = geometry::make_am_part(config.part);
  omp_set_num_threads(static_cast<int>(state.range(1)));
  const double until = state.range(0) > 0 ? static_cast<double>(state.range(0)) : part.path.end_time();
  runner::process::ProcessSummary s;
  long nodes = 0;
  double end_time = 0;
  for (auto _ : state) {
    runner::process::VoxelSimulator sim(runner::process::am_part_scenario(part, config.process), config.process);
    nodes = static_cast<long>(sim.node_cells().size());
    end_time = sim.scenario().end_time;
    s = sim.run([](const runner::process::ProcessFrame&) {}, nullptr, until);
  }
  state.counters["voxels"] = static_cast<double>(nodes);
  state.counters["scenario_s"] = end_time;
  state.counters["sim_s_per_wall_s"] = benchmark::Counter(until, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["cvode_steps"] = static_cast<double>(s.steps);
  state.counters["newton_iters"] = static_cast<double>(s.newton_iters);
  state.counters["linear_setups"] = static_cast<double>(s.linear_setups);
  state.counters["linear_iters"] = static_cast<double>(s.linear_iters);
  state.counters["restarts"] = static_cast<double>(s.restarts);
  state.counters["threads"] = static_cast<double>(state.range(1));
  bench::report_peak_rss(state);
}
BENCHMARK(BM_SimulateDefaultPart)->ArgNames({"sim_s", "threads"})->ArgsProduct({{2, 30, 0}, {1, 2}})
    ->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

// The bunny experiment's ground truth (`simulate --domain mesh`): the
// Stanford bunny scaled to ≈ 7.5 cm, voxelized on `cell_um` cells, a 300 W
// spot moving over its top at 5 mm/s for 5 s.
void BM_SimulateBunny(benchmark::State& state) {
  geometry::MeshReadOptions mo;
  mo.scale = 0.01;
  const geometry::TriangleMesh mesh = geometry::read_mesh(std::string(fieldsense::build_paths::data_dir()) + "/bunny.obj", mo).mesh;
  const double h = static_cast<double>(state.range(0)) * 1e-6;
  const runner::process::ProcessOptions o;
  runner::process::ProcessSummary s;
  long nodes = 0;
  for (auto _ : state) {
    runner::process::VoxelSimulator sim(runner::process::mesh_scenario(mesh, h, 5.0, 300, 0.005), o);
    nodes = static_cast<long>(sim.node_cells().size());
    s = sim.run([](const runner::process::ProcessFrame&) {});
  }
  state.counters["voxels"] = static_cast<double>(nodes);
  state.counters["sim_s_per_wall_s"] = benchmark::Counter(5.0, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["cvode_steps"] = static_cast<double>(s.steps);
  bench::report_peak_rss(state);
}
BENCHMARK(BM_SimulateBunny)->ArgName("cell_um")->Arg(3000)->Arg(2000)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
