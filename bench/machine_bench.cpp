// The machine's own ceilings, measured in the same run as everything else:
// what 2 threads can give at best on these 2 (virtual) cores —
// a compute-bound loop (independent FMA chains, no memory traffic) and a
// memory-bound one (the STREAM triad a = b + s·c over 3 × 64 MB) — so the
// report can put each parallel speed-up beside the machine's.
#include <benchmark/benchmark.h>
#include <omp.h>

#include <vector>

#include "support/rss.h"

namespace {

void BM_ComputeBound(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  constexpr long kTotal = 400'000'000;  // FMAs per iteration, split between the threads (strong scaling)
  double sink = 0;
  for (auto _ : state) {
#pragma omp parallel num_threads(threads) reduction(+ : sink)
    {
      double a0 = 1.0 + omp_get_thread_num(), a1 = a0 + 0.5, a2 = a0 + 0.25, a3 = a0 + 0.125;
      for (long i = 0; i < kTotal / 4 / threads; ++i) {
        a0 = a0 * 0.999999 + 1e-7;
        a1 = a1 * 0.999999 + 1e-7;
        a2 = a2 * 0.999999 + 1e-7;
        a3 = a3 * 0.999999 + 1e-7;
      }
      sink += a0 + a1 + a2 + a3;
    }
  }
  benchmark::DoNotOptimize(sink);
  state.counters["GFLOPs"] = benchmark::Counter(2.0 * kTotal * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["threads"] = threads;
  fieldsense::bench::report_peak_rss(state);
}
BENCHMARK(BM_ComputeBound)->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_MemoryBound(benchmark::State& state) {
  const int threads = static_cast<int>(state.range(0));
  constexpr long kN = 8'000'000;  // doubles per array: 64 MB
  std::vector<double> a(kN), b(kN, 1.0), c(kN, 2.0);
  for (auto _ : state) {
#pragma omp parallel for num_threads(threads) schedule(static)
    for (long i = 0; i < kN; ++i) a[static_cast<size_t>(i)] = b[static_cast<size_t>(i)] + 3.0 * c[static_cast<size_t>(i)];
    benchmark::DoNotOptimize(a.data());
  }
  state.counters["GB_per_s"] = benchmark::Counter(3.0 * kN * 8 * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["threads"] = threads;
  fieldsense::bench::report_peak_rss(state);
}
BENCHMARK(BM_MemoryBound)->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
