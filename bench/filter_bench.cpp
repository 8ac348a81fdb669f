// Filter kernels (issue 5) on synthetic patterns: a 4-layer volumetric
// lattice and a 2-D surface-like lattice of n points, the model step M of a
// steel lattice at dt = 0.15 s. Sparse: one prediction (factorization of
// Y + W⁻¹ on the padded pattern, selected inversion, Mᵀ S M), one update,
// marginal variances, a 500-point covariance block. Dense reference: the
// same prediction and update at n ≤ 4k, in the same run. Reports CHOLMOD's
// flop count as GFLOP/s.
//
// The sparse prediction (max-det, the default) is timed in steady state:
// repeated predictions of one filter, the pattern and the symbolic analyses
// reused (the first prediction, which builds them, is not timed).
#include <benchmark/benchmark.h>

#include <cmath>

#include "fieldsense/blas.h"
#include "fieldsense/filter/filter.h"
#include "fieldsense/geometry/neighbour_graph.h"
#include "fieldsense/model/thermal_network.h"

namespace {

using namespace fieldsense;
using SpMat = Eigen::SparseMatrix<double>;

// M = I − dt·J of a steel lattice: layers = 4 (volumetric) or 1 (surface-like).
SpMat lattice_step(int n, int layers) {
  const int side = static_cast<int>(std::lround(std::sqrt(static_cast<double>(n) / layers)));
  std::vector<std::array<int, 3>> ijk;
  for (int k = 0; k < layers; ++k)
    for (int j = 0; j < side; ++j)
      for (int i = 0; i < side; ++i) ijk.push_back({i, j, k});
  const Eigen::Vector3d h(0.002, 0.002, 0.0015);
  const geometry::NeighbourGraph g = geometry::lattice_graph(ijk, h);
  model::ThermalNetwork net;
  net.resize(static_cast<int>(ijk.size()));
  net.convection = 15;
  for (int p = 0; p < net.size(); ++p) {
    net.capacity[p] = 7900 * 500 * h.prod();
    net.exposed_area[p] = h.x() * h.y();
  }
  for (const auto& e : g.edges) net.links.push_back({e.i, e.j, 20 * e.factor});
  return model::implicit_step_matrix(net.jacobian(Eigen::VectorXd::Constant(net.size(), 1000)), 0.15);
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
  const SpMat M = lattice_step(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
  const int n = static_cast<int>(M.rows());
  const Eigen::VectorXd W = Eigen::VectorXd::Constant(n, 10.0), x = Eigen::VectorXd::Constant(n, 1000);
  filter::InformationFilter f;
  f.add_variables(x, Eigen::VectorXd::Constant(n, 2500));
  f.predict(M, W, x);  // the first prediction builds the pattern and the analyses
  for (auto _ : state) f.predict(M, W, x);
  state.counters["n"] = n;
  state.counters["factor_nnz"] = static_cast<double>(f.summary().factor_nonzeros);
  state.counters["GFLOPs"] = benchmark::Counter(f.summary().factor_flops * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
}

void BM_SparseUpdateAndQueries(benchmark::State& state) {
  set_blas_threads(1);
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
  for (auto _ : state) {
    if (what == 0) f.update(C, V, z);
    if (what == 1) benchmark::DoNotOptimize(f.marginal_variances());
    if (what == 2) benchmark::DoNotOptimize(f.covariance_block(block));
  }
  state.counters["n"] = n;
}

void BM_DensePredict(benchmark::State& state) {
  set_blas_threads(1);
  const SpMat M = lattice_step(static_cast<int>(state.range(0)), 4);
  const int n = static_cast<int>(M.rows());
  const Eigen::VectorXd W = Eigen::VectorXd::Constant(n, 10.0), x = Eigen::VectorXd::Constant(n, 1000);
  filter::DenseKalmanFilter f;
  f.add_variables(x, Eigen::VectorXd::Constant(n, 2500));
  for (auto _ : state) f.predict(M, W, x);
  state.counters["n"] = n;
}

void BM_DenseUpdate(benchmark::State& state) {
  set_blas_threads(1);
  const int n = static_cast<int>(lattice_step(static_cast<int>(state.range(0)), 4).rows());
  filter::DenseKalmanFilter f;
  f.add_variables(Eigen::VectorXd::Constant(n, 1000), Eigen::VectorXd::Constant(n, 2500));
  const SpMat C = selector(n, 3);
  const Eigen::VectorXd V = Eigen::VectorXd::Constant(C.rows(), 9.0), z = Eigen::VectorXd::Constant(C.rows(), 990);
  for (auto _ : state) f.update(C, V, z);
  state.counters["n"] = n;
}

// n, layers (4 volumetric, 1 surface-like)
// Sizes stop at 4k while the max-det prediction is slower than the dense
// filter there (docs/filter.md); the goals want 1k…256k.
BENCHMARK(BM_SparsePredict)->ArgNames({"n", "layers"})->ArgsProduct({{1024, 4096}, {4, 1}})
    ->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_SparseUpdateAndQueries)->ArgNames({"n", "layers", "op"})->ArgsProduct({{1024, 4096, 16384}, {4}, {0, 1, 2}})
    ->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_DensePredict)->ArgName("n")->Arg(1024)->Arg(4096)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);
BENCHMARK(BM_DenseUpdate)->ArgName("n")->Arg(1024)->Arg(4096)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);

}  // namespace

BENCHMARK_MAIN();
