// Planning speed: exact information gains of 1,000 candidate
// views, each seeing ≈ 500 control points, on a 10,000-point belief (goal
// ≤ 0.5 s on 2 cores including the covariance block, speed-up 1 → 2 threads
// ≥ 1.8×), split into the covariance block of the union and the per-view
// scoring; the best of those views found with bounds (the same choice,
// fewer views scored); and raycast visibility of one view of the 3× refined bunny
// (≈ 118k vertices, every vertex a control point), BVH build apart.
#include "build_paths.h"
#include <benchmark/benchmark.h>

#include "support/rss.h"
#include <omp.h>

#include <random>
#include <string>

#include "fieldsense/blas.h"
#include "fieldsense/filter/filter.h"
#include "fieldsense/geometry/mesh_io.h"
#include "fieldsense/geometry/neighbour_graph.h"
#include "fieldsense/geometry/subdivision.h"
#include "fieldsense/model/thermal_network.h"
#include "fieldsense/planning/planner.h"
#include "fieldsense/sensing/visibility.h"

namespace {

using namespace fieldsense;
using SpMat = Eigen::SparseMatrix<double>;
constexpr int kSide = 100;  // 100 × 100 surface-like lattice: n = 10,000

// A correlated belief over the lattice: prior, one prediction, one update.
const filter::InformationFilter& belief() {
  static const filter::InformationFilter f = [] {
    std::vector<std::array<int, 3>> ijk;
    for (int j = 0; j < kSide; ++j)
      for (int i = 0; i < kSide; ++i) ijk.push_back({i, j, 0});
    const Eigen::Vector3d h(0.002, 0.002, 0.0015);
    const geometry::NeighbourGraph g = geometry::lattice_graph(ijk, h);
    model::ThermalNetwork net;
    net.resize(static_cast<int>(ijk.size()));
    for (int p = 0; p < net.size(); ++p) net.capacity[p] = 7900 * 500 * h.prod();
    for (const auto& e : g.edges) net.links.push_back({e.i, e.j, 20 * e.factor});
    const SpMat M = model::implicit_step_matrix(net.jacobian(Eigen::VectorXd::Constant(net.size(), 1000)), 0.15);
    const int n = net.size();
    filter::InformationFilter b;
    b.add_variables(Eigen::VectorXd::Constant(n, 1000), Eigen::VectorXd::Constant(n, 400));
    b.predict(M, Eigen::VectorXd::Constant(n, 7.5), b.mean());
    std::vector<Eigen::Triplet<double>> t;
    for (int i = 0, r = 0; i < n; i += 5) t.emplace_back(r++, i, 1.0);
    SpMat C((n + 4) / 5, n);
    C.setFromTriplets(t.begin(), t.end());
    b.update(C, Eigen::VectorXd::Constant(C.rows(), 9.0), C * b.mean());
    return b;
  }();
  return f;
}

// 1,000 footprints of 22 × 22 = 484 lattice points at random places.
const std::vector<sensing::Observation>& views() {
  static const std::vector<sensing::Observation> v = [] {
    std::mt19937 rng(7);
    std::uniform_int_distribution<int> corner(0, kSide - 22);
    std::vector<sensing::Observation> out;
    for (int k = 0; k < 1000; ++k) {
      const int i0 = corner(rng), j0 = corner(rng);
      sensing::Observation o;
      for (int j = j0; j < j0 + 22; ++j)
        for (int i = i0; i < i0 + 22; ++i) o.indices.push_back(j * kSide + i);
      o.variance = Eigen::VectorXd::Constant(static_cast<Eigen::Index>(o.indices.size()), 4.0);
      out.push_back(std::move(o));
    }
    return out;
  }();
  return v;
}

void BM_ScoreViews(benchmark::State& state) {
  set_blas_threads(1);
  omp_set_num_threads(static_cast<int>(state.range(0)));
  const auto& f = belief();
  const std::vector<sensing::Observation> v(views().begin(), views().begin() + state.range(1));
  for (auto _ : state) benchmark::DoNotOptimize(planning::information_gains(f, v));
  state.counters["n"] = f.size();
  state.counters["views"] = static_cast<double>(v.size());
  state.counters["points_per_view"] = static_cast<double>(v[0].indices.size());
  fieldsense::bench::report_peak_rss(state);
}
BENCHMARK(BM_ScoreViews)->ArgNames({"threads", "views"})->ArgsProduct({{1, 2}, {100, 1000}})->Unit(benchmark::kMillisecond)
    ->UseRealTime()->Iterations(1);

// The expected error reduction of every view (error_rate's score): per view
// a triangular solve against the whole union's block, |v|²·|U| flops, where
// the gain needs |v|³/3.
void BM_ErrorReductions(benchmark::State& state) {
  set_blas_threads(1);
  omp_set_num_threads(static_cast<int>(state.range(0)));
  const auto& f = belief();
  const std::vector<sensing::Observation> v(views().begin(), views().begin() + state.range(1));
  for (auto _ : state) benchmark::DoNotOptimize(planning::error_reductions(f, v));
  state.counters["views"] = static_cast<double>(v.size());
  fieldsense::bench::report_peak_rss(state);
}
BENCHMARK(BM_ErrorReductions)->ArgNames({"threads", "views"})->ArgsProduct({{1, 2}, {100}})->Unit(benchmark::kMillisecond)
    ->UseRealTime()->Iterations(1);

// The belief once a frame has read the lattice's left half (every point,
// variance 4 K²): the views there have little left to give, as in a run.
const filter::Filter& belief_after_capture() {
  static const std::unique_ptr<filter::Filter> f = [] {
    std::unique_ptr<filter::Filter> b = belief().clone();
    std::vector<Eigen::Triplet<double>> t;
    int r = 0;
    for (int j = 0; j < kSide; ++j)
      for (int i = 0; i < kSide / 2; ++i) t.emplace_back(r++, j * kSide + i, 1.0);
    SpMat C(r, b->size());
    C.setFromTriplets(t.begin(), t.end());
    b->update(C, Eigen::VectorXd::Constant(r, 4.0), C * b->mean());
    return b;
  }();
  return *f;
}

// The best view by information found with bounds (best_view_bounded), on
// the belief after a frame of half the lattice (after: 1) or on the one
// every view's footprint resembles (after: 0), within a relative gap.
void best_view_bench(benchmark::State& state, double gap) {
  set_blas_threads(1);
  omp_set_num_threads(static_cast<int>(state.range(0)));
  const filter::Filter& f = state.range(2) ? belief_after_capture() : static_cast<const filter::Filter&>(belief());
  const std::vector<sensing::Observation> v(views().begin(), views().begin() + state.range(1));
  const std::vector<planning::CandidateView> c(v.size());
  planning::BoundedChoice best;
  for (auto _ : state) best = planning::best_view_bounded(f, v, c, planning::Rule::kMaxInformation, 0.5, gap);
  state.counters["views"] = static_cast<double>(v.size());
  state.counters["scored"] = best.scored;
  state.counters["completed"] = best.completed;
  state.counters["columns"] = static_cast<double>(best.columns);
  state.counters["gain"] = best.gain;
  fieldsense::bench::report_peak_rss(state);
}

// The exact choice: the same as scoring every view.
void BM_BestViewBounded(benchmark::State& state) { best_view_bench(state, 0.0); }
BENCHMARK(BM_BestViewBounded)->ArgNames({"threads", "views", "after"})->ArgsProduct({{1, 2}, {1000}, {0, 1}})
    ->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

// Within a relative gap (per mille): a view whose score is at least
// 1/(1 + gap) of the best, with fewer columns solved.
void BM_BestViewWithinGap(benchmark::State& state) { best_view_bench(state, 1e-3 * static_cast<double>(state.range(3))); }
BENCHMARK(BM_BestViewWithinGap)->ArgNames({"threads", "views", "after", "gap_permille"})->ArgsProduct({{1, 2}, {1000}, {0, 1}, {5, 10, 30}})
    ->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

// Every view scored on the belief after the capture (the bounded search's peer there).
void BM_ScoreViewsAfterCapture(benchmark::State& state) {
  set_blas_threads(1);
  omp_set_num_threads(static_cast<int>(state.range(0)));
  const auto& f = belief_after_capture();
  const std::vector<sensing::Observation> v(views().begin(), views().begin() + state.range(1));
  for (auto _ : state) benchmark::DoNotOptimize(planning::information_gains(f, v));
  state.counters["views"] = static_cast<double>(v.size());
  fieldsense::bench::report_peak_rss(state);
}
BENCHMARK(BM_ScoreViewsAfterCapture)->ArgNames({"threads", "views"})->ArgsProduct({{1, 2}, {1000}})->Unit(benchmark::kMillisecond)
    ->UseRealTime()->Iterations(1);

// The covariance block of the union alone (the views cover every point).
void BM_UnionCovarianceBlock(benchmark::State& state) {
  set_blas_threads(1);
  omp_set_num_threads(static_cast<int>(state.range(0)));
  const auto& f = belief();
  std::vector<int> all(static_cast<size_t>(f.size()));
  for (int i = 0; i < f.size(); ++i) all[static_cast<size_t>(i)] = i;
  for (auto _ : state) benchmark::DoNotOptimize(f.covariance_block(all));
  state.counters["n"] = f.size();
  fieldsense::bench::report_peak_rss(state);
}
BENCHMARK(BM_UnionCovarianceBlock)->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

const geometry::TriangleMesh& refined_bunny() {
  static const geometry::TriangleMesh m = [] {
    geometry::MeshReadOptions o;
    o.scale = 0.01;  // ≈ 0.15 m across
    return geometry::subdivide(geometry::read_mesh(std::string(fieldsense::build_paths::data_dir()) + "/bunny.obj", o).mesh, 3);
  }();
  return m;
}

void BM_RaycastVisibilityRefinedBunny(benchmark::State& state) {
  omp_set_num_threads(static_cast<int>(state.range(0)));
  const auto& m = refined_bunny();
  const geometry::Vertices N = geometry::vertex_normals(m);
  const sensing::RaycastScene scene(m);
  const Eigen::Isometry3d X_WC = sensing::look_at({0.35, 0.2, 0.3}, {0, 0.045, 0}, {0, 1, 0});
  const sensing::PinholeCamera cam = sensing::PinholeCamera::ir_default();
  size_t seen = 0;
  for (auto _ : state) seen = sensing::raycast_visibility(scene, m.V, N, X_WC, cam).indices.size();
  state.counters["vertices"] = m.num_vertices();
  state.counters["visible"] = static_cast<double>(seen);
  fieldsense::bench::report_peak_rss(state);
}
BENCHMARK(BM_RaycastVisibilityRefinedBunny)->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_RaycastSceneBuildRefinedBunny(benchmark::State& state) {
  const auto& m = refined_bunny();
  for (auto _ : state) benchmark::DoNotOptimize(sensing::RaycastScene(m));
  state.counters["faces"] = m.num_faces();
  fieldsense::bench::report_peak_rss(state);
}
BENCHMARK(BM_RaycastSceneBuildRefinedBunny)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
