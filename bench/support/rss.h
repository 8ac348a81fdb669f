// Peak resident memory for the benchmark report: bench/run runs
// every benchmark in its own process, so the process's peak (getrusage) is
// the peak of that benchmark at that size, setup included.
#pragma once

#include <benchmark/benchmark.h>
#include <sys/resource.h>

namespace fieldsense::bench {

inline double peak_rss_mb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;  // Linux: KiB
}

/// Sets the `peak_rss_MB` counter; call after the timed loop.
inline void report_peak_rss(benchmark::State& state) { state.counters["peak_rss_MB"] = peak_rss_mb(); }

}  // namespace fieldsense::bench
