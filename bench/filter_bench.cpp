// Filter kernels on synthetic patterns: a 4-layer volumetric
// lattice and a 2-D surface-like lattice of n points, the model step M of a
// steel lattice at dt = 0.15 s. Sparse: one prediction (factorization of
// Y + W⁻¹ on the padded pattern, selected inversion, Mᵀ S M), one update,
// marginal variances, a 500-point covariance block. The peers in the same
// run: the exact dense filter (blocked prediction, SYRK update; n ≤ 16k),
// the textbook Joseph-form update, and the localized ensemble filter
// (N = 20, 50, 100); the machine's DGEMM rate as the dense filter's bar.
// Reports CHOLMOD's flop count (sparse) and the executed flops (dense) as
// GFLOP/s.
//
// The sparse prediction (max-det, the default) is timed in steady state:
// repeated predictions of one filter, the pattern and the symbolic analyses
// reused (the first prediction, which builds them, is not timed).
//
// Threads: the `threads` argument is the OpenMP team size (omp_set_num_threads,
// as OMP_NUM_THREADS sets it for a user); 1 is the serial baseline of the
// same run. Peak RSS per benchmark (bench/run runs each in its own process).
#include "build_paths.h"
#include <benchmark/benchmark.h>
#include <omp.h>

#include <chrono>
#include <cmath>

#include "support/lattice_step.h"
#include "support/rss.h"

#include "fieldsense/blas.h"
#include <Eigen/Cholesky>

#include "fieldsense/filter/filter.h"
#include "fieldsense/geometry/mesh_io.h"
#include "fieldsense/geometry/neighbour_graph.h"
#include "fieldsense/geometry/subdivision.h"
#include "fieldsense/model/mesh_heat_model.h"
#include "fieldsense/model/thermal_network.h"

extern "C" void dgemm_(const char*, const char*, const int*, const int*, const int*, const double*, const double*,
                       const int*, const double*, const int*, const double*, double*, const int*, std::size_t,
                       std::size_t);

namespace {

using namespace fieldsense;
using SpMat = Eigen::SparseMatrix<double>;
using bench::lattice_step;

// One step as `fieldsense run` takes it: the prediction, and the NEES its
// row logs — which completes the factor G of Y = G Gᵀ (computed on first
// use since 2026-12-16, so that these rows stay comparable with earlier ones).
void predict_step(filter::InformationFilter& f, const SpMat& M, const Eigen::VectorXd& W, const Eigen::VectorXd& x) {
  f.predict(M, W, x);
  benchmark::DoNotOptimize(f.nees(x.array() + 1.0));
}

SpMat selector(int n, int stride) {
  std::vector<Eigen::Triplet<double>> t;
  int r = 0;
  for (int i = 0; i < n; i += stride) t.emplace_back(r++, i, 1.0);
  SpMat C(r, n);
  C.setFromTriplets(t.begin(), t.end());
  return C;
}

void BM_SparsePredict(benchmark::State& state) {
  set_blas_threads(1);
  omp_set_num_threads(static_cast<int>(state.range(2)));
  const SpMat M = lattice_step(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  const int n = static_cast<int>(M.rows());
  const Eigen::VectorXd W = Eigen::VectorXd::Constant(n, 10.0), x = Eigen::VectorXd::Constant(n, 1000);
  filter::InformationFilter f;
  f.add_variables(x, Eigen::VectorXd::Constant(n, 2500));
  f.predict(M, W, x);  // the first prediction builds the pattern and the analyses
  for (auto _ : state) predict_step(f, M, W, x);
  state.counters["n"] = n;
  state.counters["factor_nnz"] = static_cast<double>(f.summary().factor_nonzeros);
  state.counters["GFLOPs"] = benchmark::Counter(f.summary().factor_flops * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["threads"] = static_cast<double>(state.range(2));
  bench::report_peak_rss(state);
}

// What an exact prediction over `steps` steps at once would cost: the
// information of x_{k+r} from x_k is M_r = M^r (the r-ring) with the noise
// Σ_{i<r} M^i W M^iᵀ — sparse, exact (docs/filter.md "Propagating the
// information less often"). Timed with M^r and a diagonal W of the same
// size, which has the same cost: Ŝ lives on F either way, and the widened
// factor of M_rᵀ Ŝ M_r (F grown by 2r rings) is what costs. Per simulated
// step: this time / steps, against steps = 1.
void BM_SparsePredictSteps(benchmark::State& state) {
  set_blas_threads(1);
  omp_set_num_threads(1);
  const SpMat M1 = lattice_step(static_cast<int>(state.range(0)), 4);
  SpMat M = M1;
  for (int r = 1; r < state.range(1); ++r) M = SpMat(M * M1);
  const int n = static_cast<int>(M.rows());
  const Eigen::VectorXd W = Eigen::VectorXd::Constant(n, 10.0 * static_cast<double>(state.range(1))),
                        x = Eigen::VectorXd::Constant(n, 1000);
  filter::InformationFilter f;
  f.add_variables(x, Eigen::VectorXd::Constant(n, 2500));
  f.predict(M, W, x);  // builds the pattern and the analyses
  for (auto _ : state) predict_step(f, M, W, x);
  state.counters["n"] = n;
  state.counters["factor_nnz"] = static_cast<double>(f.summary().factor_nonzeros);
  state.counters["GFLOPs"] = benchmark::Counter(f.summary().factor_flops * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  bench::report_peak_rss(state);
}

// The bunny experiment's state: the Stanford bunny scaled to
// 0.15 m (one Loop subdivision), control points at `spacing_um`
// (geometry/mesh_part.h: surface skin + interior lattice), M from its heat
// model at 1000 K, the calibrated default noise; `rings` = the filter's
// pattern_rings (3 is the default). A 3-D graph: its chordal fill is what
// the AM part's thin 4-layer window avoids.
void BM_SparsePredictBunny(benchmark::State& state) {
  set_blas_threads(1);
  omp_set_num_threads(static_cast<int>(state.range(1)));
  geometry::MeshReadOptions ro;
  ro.scale = 0.015;
  const geometry::TriangleMesh mesh =
      geometry::subdivide(geometry::read_mesh(std::string(fieldsense::build_paths::data_dir()) + "/bunny.obj", ro).mesh, 1);
  geometry::MeshPartOptions po;
  po.spacing = static_cast<double>(state.range(0)) * 1e-6;
  auto part = std::make_shared<const geometry::MeshPart>(geometry::make_mesh_part(mesh, po));
  model::MeshHeatModelOptions mo;
  mo.initial_temperature = 1000;
  model::MeshHeatModel model(part, geometry::ToolPath{}, mo);
  const model::ModelStep s = model.step(0, mo.dt, Eigen::VectorXd(0));
  const int n = static_cast<int>(s.M.rows());
  filter::InformationFilterOptions fo;
  fo.pattern_rings = static_cast<int>(state.range(2));
  filter::InformationFilter f(fo);
  f.add_variables(s.entering_mean, s.entering_var);
  f.predict(s.M, s.W, s.mean);  // builds the pattern and the analyses
  for (auto _ : state) predict_step(f, s.M, s.W, s.mean);
  state.counters["n"] = n;
  state.counters["factor_nnz"] = static_cast<double>(f.summary().factor_nonzeros);
  state.counters["GFLOPs"] = benchmark::Counter(f.summary().factor_flops * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["threads"] = static_cast<double>(state.range(1));
  bench::report_peak_rss(state);
}

void BM_SparseUpdateAndQueries(benchmark::State& state) {
  set_blas_threads(1);
  omp_set_num_threads(static_cast<int>(state.range(3)));
  const SpMat M = lattice_step(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  const int n = static_cast<int>(M.rows());
  const Eigen::VectorXd W = Eigen::VectorXd::Constant(n, 10.0), x = Eigen::VectorXd::Constant(n, 1000);
  filter::InformationFilter f;
  f.add_variables(x, Eigen::VectorXd::Constant(n, 2500));
  f.predict(M, W, x);
  const SpMat C = selector(n, 3);
  const Eigen::VectorXd V = Eigen::VectorXd::Constant(C.rows(), 9.0), z = Eigen::VectorXd::Constant(C.rows(), 990);
  std::vector<int> block;
  for (int i = 0; i < std::min(n, 500); ++i) block.push_back(i * (n / std::min(n, 500)));
  const int what = static_cast<int>(state.range(2));  // 0 update, 1 marginal variances, 2 covariance block
  // The queries as the planner makes them: after a capture's update, so
  // that the variances need the selected inversion of Y's factor (right
  // after a prediction they are read from the covariance it kept).
  if (what != 0) f.update(C, V, z);
  for (auto _ : state) {
    if (what == 0) f.update(C, V, z);
    if (what == 1) benchmark::DoNotOptimize(f.marginal_variances());
    if (what == 2) benchmark::DoNotOptimize(f.covariance_block(block));
  }
  state.counters["n"] = n;
  state.counters["threads"] = static_cast<double>(state.range(3));
  bench::report_peak_rss(state);
}

// The largest sizes, where one setup (the first prediction: the chordal
// pattern, the symbolic analyses and a prediction) takes minutes: one
// instance sets up once and times every operation in turn — a prediction
// (the benchmark's time), then an update, the marginal variances and a
// 500-point covariance block after it, as the rows above measure them —
// reported as counters (ms) that bench/report.py reads as the predict and
// update/queries rows of that size. One thread.
void BM_SparseAllOps(benchmark::State& state) {
  set_blas_threads(1);
  omp_set_num_threads(1);
  const SpMat M = lattice_step(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  const int n = static_cast<int>(M.rows());
  const Eigen::VectorXd W = Eigen::VectorXd::Constant(n, 10.0), x = Eigen::VectorXd::Constant(n, 1000);
  const auto clock = std::chrono::steady_clock::now;
  const auto ms_since = [](std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  };
  filter::InformationFilter f;
  f.add_variables(x, Eigen::VectorXd::Constant(n, 2500));
  auto t0 = clock();
  f.predict(M, W, x);  // builds the pattern and the analyses
  state.counters["setup_ms"] = ms_since(t0);
  for (auto _ : state) predict_step(f, M, W, x);
  state.counters["n"] = n;
  state.counters["factor_nnz"] = static_cast<double>(f.summary().factor_nonzeros);
  state.counters["predict_gflop"] = f.summary().factor_flops * 1e-9;
  const SpMat C = selector(n, 3);
  const Eigen::VectorXd V = Eigen::VectorXd::Constant(C.rows(), 9.0), z = Eigen::VectorXd::Constant(C.rows(), 990);
  std::vector<int> block;
  for (int i = 0; i < std::min(n, 500); ++i) block.push_back(i * (n / std::min(n, 500)));
  t0 = clock();
  f.update(C, V, z);  // the first update after a prediction also forms Y from its factor G
  state.counters["first_update_ms"] = ms_since(t0);
  t0 = clock();
  f.update(C, V, z);
  state.counters["update_ms"] = ms_since(t0);
  t0 = clock();
  benchmark::DoNotOptimize(f.marginal_variances());
  state.counters["variances_ms"] = ms_since(t0);
  t0 = clock();
  benchmark::DoNotOptimize(f.covariance_block(block));
  state.counters["block_ms"] = ms_since(t0);
  state.counters["threads"] = 1;
  bench::report_peak_rss(state);
}

void BM_DensePredict(benchmark::State& state) {
  set_blas_threads(1);
  omp_set_num_threads(static_cast<int>(state.range(1)));
  const SpMat M = lattice_step(static_cast<int>(state.range(0)), 4);
  const int n = static_cast<int>(M.rows());
  const Eigen::VectorXd W = Eigen::VectorXd::Constant(n, 10.0), x = Eigen::VectorXd::Constant(n, 1000);
  filter::DenseKalmanFilter f;
  f.add_variables(x, Eigen::VectorXd::Constant(n, 2500));
  f.predict(M, W, x);  // the factor of M, reused by every timed prediction
  const auto step = f.step_factor();
  for (auto _ : state) f.predict(M, W, x);
  state.counters["n"] = n;
  state.counters["threads"] = static_cast<double>(state.range(1));
  state.counters["blocks"] = step.blocks;
  state.counters["largest_block"] = step.largest;
  state.counters["GFLOPs"] = benchmark::Counter(step.prediction_flops * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  bench::report_peak_rss(state);
}

// The machine's DGEMM rate (the BLAS CHOLMOD and the dense filter call), a
// square n = 2048 product: the bar of the dense prediction's GFLOP/s.
void BM_Dgemm(benchmark::State& state) {
  set_blas_threads(static_cast<int>(state.range(1)));
  omp_set_num_threads(static_cast<int>(state.range(1)));  // what OpenBLAS' OpenMP build follows
  const int n = static_cast<int>(state.range(0));
  const Eigen::MatrixXd A = Eigen::MatrixXd::Random(n, n), B = Eigen::MatrixXd::Random(n, n);
  Eigen::MatrixXd C(n, n);
  for (auto _ : state) {
    const char N = 'N';
    const double one = 1.0, zero = 0.0;
    dgemm_(&N, &N, &n, &n, &n, &one, A.data(), &n, B.data(), &n, &zero, C.data(), &n, 1, 1);
    benchmark::DoNotOptimize(C.data());
  }
  state.counters["threads"] = static_cast<double>(state.range(1));
  state.counters["GFLOPs"] = benchmark::Counter(2.0 * n * n * static_cast<double>(n) * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
}

void BM_DenseUpdate(benchmark::State& state) {
  set_blas_threads(static_cast<int>(state.range(1)));
  omp_set_num_threads(static_cast<int>(state.range(1)));  // what OpenBLAS' OpenMP build follows
  const int n = static_cast<int>(lattice_step(static_cast<int>(state.range(0)), 4).rows());
  filter::DenseKalmanFilter f;
  f.add_variables(Eigen::VectorXd::Constant(n, 1000), Eigen::VectorXd::Constant(n, 2500));
  const SpMat C = selector(n, 3);
  const Eigen::VectorXd V = Eigen::VectorXd::Constant(C.rows(), 9.0), z = Eigen::VectorXd::Constant(C.rows(), 990);
  for (auto _ : state) f.update(C, V, z);
  state.counters["n"] = n;
  state.counters["threads"] = static_cast<double>(state.range(1));
  bench::report_peak_rss(state);
}

// The localized ensemble filter (members N, localization radius 4 edges)
// on the lattice of n = range(0) points, N = range(1), threads = range(2),
// after its first prediction (which factors M, reused while M repeats).
struct EnsembleCase {
  SpMat M;
  Eigen::VectorXd W, x;
  filter::EnsembleKalmanFilter f;
};
EnsembleCase ensemble_case(benchmark::State& state) {
  set_blas_threads(1);
  omp_set_num_threads(static_cast<int>(state.range(2)));
  filter::EnsembleOptions o;
  o.members = static_cast<int>(state.range(1));
  EnsembleCase c{lattice_step(static_cast<int>(state.range(0)), 4), {}, {}, filter::EnsembleKalmanFilter(o)};
  const auto n = c.M.rows();
  c.W = Eigen::VectorXd::Constant(n, 10.0), c.x = Eigen::VectorXd::Constant(n, 1000);
  c.f.add_variables(c.x, Eigen::VectorXd::Constant(n, 2500));
  c.f.predict(c.M, c.W, c.x);
  state.counters["n"] = static_cast<double>(n);
  state.counters["members"] = o.members;
  state.counters["threads"] = static_cast<double>(state.range(2));
  return c;
}

// One prediction: N solves with the LU of M.
void BM_EnsemblePredict(benchmark::State& state) {
  EnsembleCase c = ensemble_case(state);
  for (auto _ : state) c.f.predict(c.M, c.W, c.x);
  bench::report_peak_rss(state);
}

// One update of every third point, serially (EnSRF); the taper is built by
// an untimed first update.
void BM_EnsembleUpdate(benchmark::State& state) {
  EnsembleCase c = ensemble_case(state);
  const SpMat C = selector(static_cast<int>(c.M.rows()), 3);
  const Eigen::VectorXd V = Eigen::VectorXd::Constant(C.rows(), 9.0), z = Eigen::VectorXd::Constant(C.rows(), 990);
  c.f.update(C, V, z);
  for (auto _ : state) c.f.update(C, V, z);
  bench::report_peak_rss(state);
}

// The Joseph-form update written with dense n × n products (paper Eq. 7),
// O(n³): the form the dense filter's O(n² m) update replaced, measured in
// the same run for the ratio.
void BM_DenseUpdateJoseph(benchmark::State& state) {
  set_blas_threads(static_cast<int>(state.range(1)));
  const int n = static_cast<int>(lattice_step(static_cast<int>(state.range(0)), 4).rows());
  Eigen::MatrixXd P = Eigen::MatrixXd::Identity(n, n) * 2500.0;
  Eigen::VectorXd x = Eigen::VectorXd::Constant(n, 1000);
  const SpMat C = selector(n, 3);
  const Eigen::VectorXd V = Eigen::VectorXd::Constant(C.rows(), 9.0), z = Eigen::VectorXd::Constant(C.rows(), 990);
  const Eigen::MatrixXd Cd(C);
  for (auto _ : state) {
    const Eigen::MatrixXd PCt = P * Cd.transpose();
    Eigen::MatrixXd S = Cd * PCt;
    S.diagonal() += V;
    const Eigen::MatrixXd K = Eigen::LLT<Eigen::MatrixXd>(S).solve(PCt.transpose()).transpose();
    Eigen::MatrixXd IKC = -K * Cd;
    IKC.diagonal().array() += 1.0;
    const Eigen::MatrixXd Pn = IKC * P * IKC.transpose() + K * V.asDiagonal() * K.transpose();
    x += K * (z - Cd * x);
    benchmark::DoNotOptimize(Pn.data());
  }
  state.counters["n"] = n;
  state.counters["m"] = static_cast<double>(C.rows());
  state.counters["threads"] = static_cast<double>(state.range(1));
}


// The low-rank deficit filter at its own cadence, one iteration = 6
// simulated seconds: 40 predictions and one capture of a 12 × 12 window
// of the top layer (144 points, 3 K noise) at a place that moves each
// capture, from the stationary belief after two untimed cycles. torch = 0: the
// lattice's white noise, which the reference's ω C⁻¹ matches exactly
// (uniform capacities), so a prediction is r solves; torch = 1: plus
// 820,000 K²/s within 3 mm of a point moving 10 mm/s along the top (the
// AM model's noise near the torch), so every step has an increment.
void BM_LowRankCycle(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(2));
  set_blas_threads(threads);
  omp_set_num_threads(threads);
  const int layers = static_cast<int>(state.range(1));
  const SpMat M = lattice_step(static_cast<int>(state.range(0)), layers);
  const int n = static_cast<int>(M.rows()), side = static_cast<int>(std::lround(std::sqrt(n / static_cast<double>(layers))));
  filter::LowRankFilter f;
  const Eigen::VectorXd x = Eigen::VectorXd::Constant(n, 1000);
  f.add_variables(x, Eigen::VectorXd::Constant(n, 2500));
  const bool torch = state.range(3) != 0;
  double t = 0;
  int capture = 0;
  const auto cycle = [&] {
    for (int k = 0; k < 40; ++k) {
      Eigen::VectorXd W = Eigen::VectorXd::Constant(n, 1300 * 0.15);
      if (torch) {
        const double s = std::fmod(0.010 * t, 0.002 * (side - 1));  // m along x, then the next row
        const int row = static_cast<int>(0.010 * t / (0.002 * (side - 1))) % side;
        for (int i = 0; i < side; ++i) {
          const double d2 = std::pow(0.002 * i - s, 2);
          if (d2 < 0.003 * 0.003)
            W[i + side * (row + side * (layers - 1))] += 820000 * 0.15 * std::exp(-d2 / (0.003 * 0.003 / 4));
        }
      }
      f.predict(M, W, x);
      t += 0.15;
    }
    const int i0 = (capture * 37) % (side - 12), j0 = (capture * 53) % (side - 12);
    ++capture;
    std::vector<Eigen::Triplet<double>> trip;
    for (int j = 0; j < 12; ++j)
      for (int i = 0; i < 12; ++i) trip.emplace_back(static_cast<int>(trip.size()), i0 + i + side * (j0 + j + side * (layers - 1)), 1.0);
    SpMat C(144, n);
    C.setFromTriplets(trip.begin(), trip.end());
    f.update(C, Eigen::VectorXd::Constant(144, 9.0), Eigen::VectorXd::Constant(144, 990));
  };
  // The belief starts at the step's stationary covariance, and two untimed
  // cycles build the deficit the captures leave (the rank counter shows
  // where it is). From independent priors the deficit would have full rank
  // for the first cycles, at O(n r²) each.
  f.set_stationary(M, Eigen::VectorXd::Constant(n, 1300 * 0.15));
  for (int w = 0; w < 2; ++w) cycle();
  const filter::LowRankSummary before = f.summary();
  for (auto _ : state) cycle();
  const filter::LowRankSummary after = f.summary();
  const double steps = static_cast<double>(after.predictions - before.predictions);
  state.counters["n"] = n;
  state.counters["threads"] = threads;
  state.counters["rank"] = f.rank();
  state.counters["increment"] = steps > 0 ? static_cast<double>(after.increment_columns - before.increment_columns) / steps : 0;
  state.counters["s_per_sim_s"] = benchmark::Counter(6.0, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  bench::report_peak_rss(state);
}

// Sizes: the sparse filter at 1k, 4k, 16k and 64k, both families, threads
// 1 and 2 up to 16k (4-layer), one instance per operation; 64k 4-layer and 256k 2-D in
// BM_SparseAllOps (one setup for all operations). Not 256k 4-layer: the
// prediction's widened factor there does not fit in this machine's 24 GB
// (64k 4-layer: 86 M entries, 7.5 GB peak; docs/filter.md). The dense
// filter at 1k, 4k and 16k (its n² memory and n²·b prediction stop it
// there: 16k takes 4.3 GB and 17 s per prediction). From 16k on every
// instance runs once (bench/run).
void sparse_sizes(benchmark::internal::Benchmark* b, bool with_op) {
  for (int n : {1024, 4096, 16384, 65536})
    for (int layers : {4, 1})
      for (int threads : {1, 2}) {
        if ((n > 16384 || layers == 1) && threads == 2) continue;
        if (n == 65536 && layers == 4) continue;  // BM_SparseAllOps
        if (with_op)
          for (int op : {0, 1, 2}) b->Args({n, layers, op, threads});
        else
          b->Args({n, layers, threads});
      }
}
BENCHMARK(BM_SparsePredict)->ArgNames({"n", "layers", "threads"})->Apply([](auto* b) { sparse_sizes(b, false); })
    ->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_SparsePredictBunny)->ArgNames({"spacing_um", "threads", "rings"})->Args({5500, 1, 3})->Args({4200, 1, 3})->Args({4200, 2, 3})
    ->Args({5500, 1, 2})
    ->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);
BENCHMARK(BM_SparsePredictSteps)->ArgNames({"n", "steps"})->ArgsProduct({{1024, 4096}, {1, 2, 3}})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_SparseUpdateAndQueries)->ArgNames({"n", "layers", "op", "threads"})->Apply([](auto* b) { sparse_sizes(b, true); })
    ->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_SparseAllOps)->ArgNames({"n", "layers"})->Args({65536, 4})->Args({262144, 1})
    ->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);
BENCHMARK(BM_Dgemm)->ArgNames({"n", "threads"})->Args({2048, 1})->Args({2048, 2})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_DensePredict)->ArgNames({"n", "threads"})->ArgsProduct({{1024, 4096, 16384}, {1, 2}})->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);
BENCHMARK(BM_DenseUpdate)->ArgNames({"n", "threads"})->ArgsProduct({{1024, 4096, 16384}, {1, 2}})->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);
BENCHMARK(BM_EnsemblePredict)->ArgNames({"n", "members", "threads"})->ArgsProduct({{1024, 4096, 16384}, {20, 50, 100}, {1}})
    ->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_EnsembleUpdate)->ArgNames({"n", "members", "threads"})->ArgsProduct({{1024, 4096, 16384}, {20, 50, 100}, {1}})
    ->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_LowRankCycle)->ArgNames({"n", "layers", "threads", "torch"})
    ->ArgsProduct({{1024, 4096, 16384}, {4}, {1, 2}, {0, 1}})->Args({65536, 4, 1, 0})->Args({65536, 4, 1, 1})
    ->Args({262144, 1, 1, 0})->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);
BENCHMARK(BM_DenseUpdateJoseph)->ArgNames({"n", "threads"})->ArgsProduct({{1024, 4096}, {1, 2}})->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);

}  // namespace

BENCHMARK_MAIN();
