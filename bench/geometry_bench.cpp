// Geometry speed: bounding-box control-point selection for 10k
// points on the 3× refined bunny (~118k vertices; target < 1 s on one core),
// the interior lattice, and the neighbourhood graphs.
#include "build_paths.h"
#include <benchmark/benchmark.h>

#include "support/rss.h"
#include <omp.h>

#include <string>

#include "fieldsense/geometry/control_points.h"
#include "fieldsense/geometry/mesh_io.h"
#include "fieldsense/geometry/neighbour_graph.h"
#include "fieldsense/geometry/subdivision.h"

namespace {

using namespace fieldsense::geometry;

const TriangleMesh& bunny(int levels) {
  static const TriangleMesh base = read_mesh(std::string(fieldsense::build_paths::data_dir()) + "/bunny.obj").mesh;
  static TriangleMesh refined[4];
  if (refined[levels].num_vertices() == 0) refined[levels] = subdivide(base, levels);
  return refined[levels];
}

void BM_ControlPointsRefinedBunny(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  omp_set_num_threads(static_cast<int>(state.range(1)));
  const TriangleMesh& m = bunny(3);
  BoundingBoxSelectionOptions o;
  o.target_count = n;
  BoundingBoxSelectionSummary s;
  for (auto _ : state) benchmark::DoNotOptimize(select_bounding_box(m, o, &s));
  state.counters["vertices"] = m.num_vertices();
  state.counters["points"] = s.count;
  state.counters["grid_samples"] = s.grid_samples;
  state.counters["iterations"] = s.iterations;
  fieldsense::bench::report_peak_rss(state);
}
BENCHMARK(BM_ControlPointsRefinedBunny)->ArgNames({"n", "threads"})->ArgsProduct({{1000, 10000}, {1, 2}})
    ->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_InteriorLattice(benchmark::State& state) {
  omp_set_num_threads(static_cast<int>(state.range(1)));
  const TriangleMesh& m = bunny(2);
  const double spacing = 1.0 / static_cast<double>(state.range(0));  // bunny units ≈ cm
  int count = 0;
  for (auto _ : state) count = interior_lattice(m, spacing).size();
  state.counters["points"] = count;
  fieldsense::bench::report_peak_rss(state);
}
BENCHMARK(BM_InteriorLattice)->ArgNames({"per_unit", "threads"})->ArgsProduct({{2, 4}, {1, 2}})
    ->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_SurfaceGraphRefinedBunny(benchmark::State& state) {
  const TriangleMesh& m = bunny(3);
  BoundingBoxSelectionOptions o;
  o.target_count = static_cast<int>(state.range(0));
  const ControlPointSet cp = select_bounding_box(m, o);
  size_t edges = 0;
  for (auto _ : state) edges = surface_graph(m, cp).edges.size();
  state.counters["points"] = cp.size();
  state.counters["edges"] = static_cast<double>(edges);
  fieldsense::bench::report_peak_rss(state);
}
BENCHMARK(BM_SurfaceGraphRefinedBunny)->ArgName("n")->Arg(1000)->Arg(10000)->Unit(benchmark::kMillisecond);

void BM_LatticeGraph(benchmark::State& state) {
  // 4-layer volumetric pattern: side × side × 4 points.
  const int n = static_cast<int>(state.range(0));
  const int side = static_cast<int>(std::sqrt(n / 4.0));
  std::vector<std::array<int, 3>> ijk;
  for (int k = 0; k < 4; ++k)
    for (int j = 0; j < side; ++j)
      for (int i = 0; i < side; ++i) ijk.push_back({i, j, k});
  for (auto _ : state) benchmark::DoNotOptimize(lattice_graph(ijk, Eigen::Vector3d(0.002, 0.002, 0.0015)));
  state.counters["points"] = static_cast<double>(ijk.size());
  fieldsense::bench::report_peak_rss(state);
}
BENCHMARK(BM_LatticeGraph)->ArgName("n")->RangeMultiplier(4)->Range(1 << 10, 1 << 18)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
