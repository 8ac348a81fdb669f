// Rendering one emulated IR frame (the emulated camera): 382 × 288
// rays cast into the finished default part on its plate (Embree), the hit
// points' temperatures read from a ground-truth table (trilinear, linear in
// time), noise and offset added — at 1 and 2 threads. The table is a 1 mm
// grid over the part's box holding a linear field (bench/support).
#include <benchmark/benchmark.h>
#include <omp.h>

#include "fieldsense/geometry/am_part.h"
#include "fieldsense/runner/camera/thermal_camera.h"
#include "fieldsense/runner/experiment/scenario_config.h"
#include "fieldsense/sensing/visibility.h"
#include "support/linear_table.h"
#include "support/rss.h"

namespace {

using namespace fieldsense;

void BM_RenderFrame(benchmark::State& state) {
  omp_set_num_threads(static_cast<int>(state.range(0)));
  const runner::ScenarioConfig config = runner::load_scenario("");
  const geometry::AmPart part = geometry::make_am_part(config.part);
  const geometry::TriangleMesh mesh = part.deposited_mesh(1e9);
  Eigen::AlignedBox3d box;
  for (Eigen::Index i = 0; i < mesh.V.rows(); ++i) box.extend(mesh.V.row(i).transpose());
  const auto truth = bench::linear_table(box.min() - Eigen::Vector3d::Constant(0.001), box.max() + Eigen::Vector3d::Constant(0.001), 0.001);
  const auto scene = std::make_shared<const sensing::RaycastScene>(mesh);
  const Eigen::Vector3d c = box.center();
  const Eigen::Isometry3d X_WC = sensing::look_at(c + Eigen::Vector3d(0.05, -0.12, 0.25), c, Eigen::Vector3d::UnitZ());
  runner::camera::EmulatedIrCamera cam(runner::camera::IrCameraOptions{}, truth, [&](double) { return scene; }, [&] { return X_WC; });
  long seen = 0;
  for (auto _ : state) {
    const runner::camera::ThermalFrame f = cam.capture(0.5);
    state.PauseTiming();
    seen = 0;
    for (float k : f.kelvin) seen += std::isfinite(k) ? 1 : 0;
    state.ResumeTiming();
  }
  if (seen < 10000) state.SkipWithError("the part fills too few pixels");
  state.counters["pixels_on_part"] = static_cast<double>(seen);
  state.counters["frames_per_s"] = benchmark::Counter(1, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["threads"] = static_cast<double>(state.range(0));
  bench::report_peak_rss(state);
}
BENCHMARK(BM_RenderFrame)->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
