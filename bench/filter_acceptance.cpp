// Issue 5's acceptance run on the default AM part (≈ 1,800 active control
// points, a capture every 6 s, 50 captures): the sparse information filter
// against the exact dense filter on the same model steps, views and
// measurements. Prints the accuracy bars and both filters' wall time per
// simulated second; exits 1 if an accuracy bar is missed.
//   filter_acceptance [--small] [--cycles N] [--interval S] [--rings K] [--sparse-only] [--layers L]
// --small: the test AmScenario.SparseFilterMatchesTheExactFilter's part (30 × 20 mm,
// one bead per layer, 10 layers, a capture every 1.5 s, views of 10 mm radius).
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "acceptance/am_replay.h"
#include "fieldsense/blas.h"

int main(int argc, char** argv) {
  using namespace fieldsense;
  acceptance::AmReplayOptions o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto value = [&]() -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--small") {
      o.part.outer_length = 0.030, o.part.outer_width = 0.020, o.part.beads_per_layer = 1, o.part.layers = 10;
      o.capture_interval = 1.5, o.view_radius = 0.01;
    } else if (a == "--cycles") o.cycles = std::atoi(value());
    else if (a == "--interval") o.capture_interval = std::atof(value());
    else if (a == "--rings") o.sparse.pattern_rings = std::atoi(value());
    else if (a == "--layers") o.part.layers = std::atoi(value());
    else if (a == "--sparse-only") o.run_dense = false;
    else {
      std::fprintf(stderr, "unknown argument %s\n", a.c_str());
      return 2;
    }
  }
  set_blas_threads(1);
  const acceptance::AmReplayResult r = acceptance::run_am_replay(o);
  std::printf("cycle  time_s      n  seen  mean|σs/σe-1|  max|σs/σe-1|  min σs/σe  mean|Δx|/σe  NEES_s  NEES_d  band\n");
  for (const auto& c : r.cycles)
    std::printf("%5zu %7.1f %6d %5d %14.5f %13.5f %10.5f %12.5f %7.0f %7.0f  [%.0f, %.0f]\n",
                static_cast<size_t>(&c - r.cycles.data()) + 1, c.time, c.n, c.observed, c.mean_rel, c.max_rel, c.min_ratio,
                c.mean_err, c.nees_sparse, c.nees_dense, c.nees_lo, c.nees_hi);
  const double cycles = static_cast<double>(r.cycles.size());
  std::printf("\nsteps %d, simulated %.1f s, max active points %d, pattern_rings %d\n", r.steps, r.simulated_seconds, r.max_n,
              o.sparse.pattern_rings);
  std::printf("sparse: %.2f s wall (predict %.2f, update %.2f) = %.4f s per simulated second\n", r.sparse_seconds,
              r.sparse_predict_seconds, r.sparse_update_seconds, r.sparse_seconds / r.simulated_seconds);
  std::printf("sparse: %ld of %d predictions rebuilt the chordal pattern (the model's pattern changed), %.2f s in that\n",
              r.sparse_summary.pattern_rebuilds, r.steps, r.sparse_summary.pattern_seconds);
  if (!o.run_dense) return 0;
  std::printf("dense:  %.2f s wall = %.4f s per simulated second; dense/sparse = %.2f\n", r.dense_seconds,
              r.dense_seconds / r.simulated_seconds, r.dense_seconds / r.sparse_seconds);
  std::printf("worst over captures: mean |σs/σe − 1| = %.5f (≤ 0.01), max = %.5f (≤ 0.05), min σs/σe = %.5f (≥ 0.98), "
              "mean |Δx̂|/σe = %.5f (≤ 0.05)\n",
              r.worst_mean_rel, r.worst_max_rel, r.worst_min_ratio, r.worst_mean_err);
  std::printf("NEES in the 95%% band: sparse %d/%zu, dense %d/%zu (≥ 90%%)\n", r.nees_in_band_sparse, r.cycles.size(),
              r.nees_in_band_dense, r.cycles.size());
  const bool ok = r.worst_mean_rel <= 0.01 && r.worst_max_rel <= 0.05 && r.worst_min_ratio >= 0.98 &&
                  r.worst_mean_err <= 0.05 && r.nees_in_band_sparse >= 0.9 * cycles && r.nees_in_band_dense >= 0.9 * cycles;
  std::printf("%s\n", ok ? "ACCEPTED" : "NOT ACCEPTED");
  return ok ? 0 : 1;
}
