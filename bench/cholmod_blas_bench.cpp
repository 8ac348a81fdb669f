// The BLAS under CHOLMOD (docs/blas.md): one numeric supernodal
// factorization of a 3-D grid precision (7-point Laplacian + I), the
// symbolic analysis done once outside the timed loop, at 1 and 2 BLAS
// threads. Reports CHOLMOD's flop count as GFLOP/s.
#include <benchmark/benchmark.h>

#include "support/rss.h"
#include <cholmod.h>

#include <stdexcept>
#include <string>

#include "fieldsense/blas.h"

namespace {

// Upper triangle of L + I for a side^3 grid, in CHOLMOD's packed CSC form.
cholmod_sparse* grid_precision(int side, cholmod_common* c) {
  const long n = static_cast<long>(side) * side * side;
  cholmod_triplet* t = cholmod_allocate_triplet(n, n, 4 * n, 1, CHOLMOD_REAL, c);
  auto* ti = static_cast<int*>(t->i);
  auto* tj = static_cast<int*>(t->j);
  auto* tx = static_cast<double*>(t->x);
  auto idx = [side](int x, int y, int z) { return (z * side + y) * side + x; };
  size_t k = 0;
  for (int z = 0; z < side; ++z)
    for (int y = 0; y < side; ++y)
      for (int x = 0; x < side; ++x) {
        const int i = idx(x, y, z);
        int deg = 0;
        const int nb[3] = {x + 1 < side ? idx(x + 1, y, z) : -1, y + 1 < side ? idx(x, y + 1, z) : -1,
                           z + 1 < side ? idx(x, y, z + 1) : -1};
        deg += (x > 0) + (y > 0) + (z > 0) + (x + 1 < side) + (y + 1 < side) + (z + 1 < side);
        ti[k] = i; tj[k] = i; tx[k] = 1.0 + deg; ++k;
        for (int j : nb)
          if (j >= 0) { ti[k] = i; tj[k] = j; tx[k] = -1.0; ++k; }
      }
  t->nnz = k;
  cholmod_sparse* a = cholmod_triplet_to_sparse(t, k, c);
  cholmod_free_triplet(&t, c);
  return a;
}

void BM_CholmodNumericFactor(benchmark::State& state) {
  const int side = static_cast<int>(state.range(0));
  const int threads = static_cast<int>(state.range(1));
  if (!fieldsense::set_blas_threads(threads)) {
    state.SkipWithError("the loaded BLAS has no thread control");
    return;
  }
  cholmod_common c;
  cholmod_start(&c);
  c.supernodal = CHOLMOD_SUPERNODAL;
  cholmod_sparse* a = grid_precision(side, &c);
  cholmod_factor* f = cholmod_analyze(a, &c);
  double flops = 0;
  for (auto _ : state) {
    if (!cholmod_factorize(a, f, &c) || c.status != CHOLMOD_OK) {
      state.SkipWithError(("cholmod_factorize failed, status " + std::to_string(c.status)).c_str());
      break;
    }
    flops = c.fl;
  }
  state.counters["n"] = static_cast<double>(a->nrow);
  state.counters["blas_threads"] = threads;
  state.counters["GFLOPs"] =
      benchmark::Counter(flops * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  cholmod_free_factor(&f, &c);
  cholmod_free_sparse(&a, &c);
  cholmod_finish(&c);
  fieldsense::set_blas_threads(1);
  fieldsense::bench::report_peak_rss(state);
}

BENCHMARK(BM_CholmodNumericFactor)
    ->ArgNames({"side", "blas_threads"})
    ->ArgsProduct({{16, 25, 40}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
