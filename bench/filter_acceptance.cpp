// The filter's acceptance run on the default AM part (≈ 1,800 active control
// points, a capture every 6 s, 50 captures): the sparse information filter
// against the exact dense filter on the same model steps, views and
// measurements. Prints the accuracy bars and both filters' wall time per
// simulated second; exits 1 if an accuracy bar is missed.
//   filter_acceptance [--small] [--cycles N] [--interval S] [--rings K] [--sparse-only] [--layers L]
//                     [--candidate sparse|dense|ensemble|lowrank] [--members N] [--radius C] [--inflation L] [--seed S]
//                     [--tolerance T] [--max-rank R] [--torch-noise Q] [--emissivity E]
//                     [--reference dense|textbook]
// --candidate: the filter held to the reference (default sparse, with the
// accuracy bars; the others print the same measures, the bars not applied).
// --small: the test AmScenario.SparseFilterMatchesTheExactFilter's part (30 × 20 mm,
// one bead per layer, 10 layers, a capture every 1.5 s, views of 10 mm radius).
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <string>

#include "acceptance/am_replay.h"
#include "acceptance/textbook_kalman_filter.h"
#include "fieldsense/blas.h"

int main(int argc, char** argv) {
  using namespace fieldsense;
  acceptance::AmReplayOptions o;
  std::string candidate = "sparse";
  filter::EnsembleOptions eo;
  filter::LowRankOptions lo;
  std::optional<filter::LowRankSummary> low_rank;  // the low-rank candidate's, at the end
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
    else if (a == "--sparse-only") o.run_reference = false;
    else if (a == "--candidate") candidate = value();
    else if (a == "--members") eo.members = std::atoi(value());
    else if (a == "--radius") eo.radius = std::atof(value());
    else if (a == "--inflation") eo.inflation = std::atof(value());
    else if (a == "--seed") eo.seed = std::atoi(value());
    else if (a == "--tolerance") lo.tolerance = std::atof(value());
    else if (a == "--torch-noise") o.model.torch_noise = std::atof(value());
    else if (a == "--emissivity") o.model.material.emissivity = std::atof(value());
    else if (a == "--max-rank") lo.max_rank = std::atoi(value());
    else if (a == "--reference") {
      const std::string ref = value();
      if (ref == "textbook") o.reference = [] { return std::make_unique<acceptance::TextbookKalmanFilter>(); };
      else if (ref != "dense") {
        std::fprintf(stderr, "--reference %s: expected dense or textbook\n", ref.c_str());
        return 2;
      }
      o.compare_covariance = true;
    }
    else {
      std::fprintf(stderr, "unknown argument %s\n", a.c_str());
      return 2;
    }
  }
  if (candidate == "dense") {
    o.candidate = [] { return std::make_unique<filter::DenseKalmanFilter>(); };
  } else if (candidate == "ensemble") {
    eo.validate();
    o.candidate = [eo] { return std::make_unique<filter::EnsembleKalmanFilter>(eo); };
  } else if (candidate == "lowrank") {
    lo.validate();
    o.candidate = [lo] { return std::make_unique<filter::LowRankFilter>(lo); };
    o.inspect_candidate = [&low_rank](const filter::Filter& f) { low_rank = dynamic_cast<const filter::LowRankFilter&>(f).summary(); };
  } else if (candidate != "sparse") {
    std::fprintf(stderr, "--candidate %s: expected sparse, dense, ensemble or lowrank\n", candidate.c_str());
    return 2;
  }
  set_blas_threads(1);
  const acceptance::AmReplayResult r = acceptance::run_am_replay(o);
  std::printf("cycle  time_s      n  seen  mean|σs/σe-1|  max|σs/σe-1|  min σs/σe  mean|Δx|/σe  NEES_s  NEES_d  band\n");
  for (const auto& c : r.cycles)
    std::printf("%5zu %7.1f %6d %5d %14.5f %13.5f %10.5f %12.5f %7.0f %7.0f  [%.0f, %.0f]\n",
                static_cast<size_t>(&c - r.cycles.data()) + 1, c.time, c.n, c.observed, c.mean_rel, c.max_rel, c.min_ratio,
                c.mean_err, c.nees_candidate, c.nees_reference, c.nees_lo, c.nees_hi);
  const double cycles = static_cast<double>(r.cycles.size());
  std::printf("\nsteps %d, simulated %.1f s, max active points %d, pattern_rings %d\n", r.steps, r.simulated_seconds, r.max_n,
              o.sparse.pattern_rings);
  const char* c = candidate.c_str();
  std::printf("%s: %.2f s wall (predict %.2f, update %.2f) = %.4f s per simulated second\n", c, r.candidate_seconds,
              r.candidate_predict_seconds, r.candidate_update_seconds, r.candidate_seconds / r.simulated_seconds);
  if (candidate == "sparse")
    std::printf("sparse: %ld of %d predictions rebuilt the chordal pattern (the model's pattern changed), %.2f s in that\n",
                r.sparse_summary.pattern_rebuilds, r.steps, r.sparse_summary.pattern_seconds);
  if (low_rank) {
    const filter::LowRankSummary& ls = *low_rank;
    std::printf("lowrank: tolerance %.1e, deficit rank at the end %d, step increments %.1f columns on average, %d at most; %.2f s in increments, %.2f s in recompressions\n",
                lo.tolerance, ls.rank, ls.predictions ? static_cast<double>(ls.increment_columns) / ls.predictions : 0.0, ls.largest_increment, ls.increment_seconds, ls.recompress_seconds);
  }
  if (!o.run_reference) return 0;
  std::printf("reference: %.2f s wall = %.4f s per simulated second; reference/%s = %.2f\n", r.reference_seconds,
              r.reference_seconds / r.simulated_seconds, c, r.reference_seconds / r.candidate_seconds);
  std::printf("worst over captures (s: %s, e: the reference): mean |σs/σe − 1| = %.5f (≤ 0.01), max = %.5f (≤ 0.05), "
              "min σs/σe = %.5f (≥ 0.98), mean |Δx̂|/σe = %.5f (≤ 0.05)\n",
              c, r.worst_mean_rel, r.worst_max_rel, r.worst_min_ratio, r.worst_mean_err);
  double mean_rel = 0, mean_err = 0;
  for (const auto& cy : r.cycles) mean_rel += cy.mean_rel / cycles, mean_err += cy.mean_err / cycles;
  std::printf("mean over captures: mean |σs/σe − 1| = %.5f, mean |Δx̂|/σe = %.5f\n", mean_rel, mean_err);
  std::printf("NEES in the 95%% band: %s %d/%zu, reference %d/%zu (≥ 90%%)\n", c, r.nees_in_band_candidate, r.cycles.size(),
              r.nees_in_band_reference, r.cycles.size());
  if (o.compare_covariance)
    std::printf("whole block: max |ΔP| / max |P| = %.3g, max |Δx̂| / max |x̂| = %.3g\n", r.worst_covariance_rel, r.worst_mean_diff);
  if (candidate != "sparse") return 0;  // the bars are the sparse filter's
  const bool ok = r.worst_mean_rel <= 0.01 && r.worst_max_rel <= 0.05 && r.worst_min_ratio >= 0.98 &&
                  r.worst_mean_err <= 0.05 && r.nees_in_band_candidate >= 0.9 * cycles && r.nees_in_band_reference >= 0.9 * cycles;
  std::printf("%s\n", ok ? "ACCEPTED" : "NOT ACCEPTED");
  return ok ? 0 : 1;
}
