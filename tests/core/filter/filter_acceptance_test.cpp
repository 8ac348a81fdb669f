// The filter's accuracy bars on the AM scenario's own model, against the exact
// dense filter (the reference): a small part — one bead per layer, 10 layers,
// ≈ 330 active points, a capture every 1.5 s, 50 captures — so that it runs
// in the test suite. bench/filter_acceptance runs the default part
// (≈ 1,800 active points, a capture every 6 s) with the same code.
#include <gtest/gtest.h>

#include <iostream>

#include "acceptance/am_replay.h"
#include "acceptance/textbook_kalman_filter.h"

namespace fieldsense::acceptance {
namespace {

// A one-bead ring of ten layers, a capture every 1.5 s over 50 cycles.
AmReplayOptions small_ring() {
  AmReplayOptions o;
  o.part.outer_length = 0.030;
  o.part.outer_width = 0.020;
  o.part.beads_per_layer = 1;
  o.part.layers = 10;
  o.capture_interval = 1.5;
  o.cycles = 50;
  o.view_radius = 0.01;
  return o;
}

TEST(AmScenario, SparseFilterMatchesTheExactFilter) {
  AmReplayOptions o = small_ring();
  const AmReplayResult r = run_am_replay(o);
  ASSERT_EQ(r.cycles.size(), 50u);
  std::cout << "max active " << r.max_n << ", worst: mean |σs/σe − 1| = " << r.worst_mean_rel << ", max = " << r.worst_max_rel
            << ", min σs/σe = " << r.worst_min_ratio << ", mean |Δx̂|/σe = " << r.worst_mean_err << "; NEES in band: sparse "
            << r.nees_in_band_candidate << ", dense " << r.nees_in_band_reference << " of 50\n";
  EXPECT_GT(r.max_n, 250);
  EXPECT_LE(r.worst_mean_rel, 0.01);
  EXPECT_LE(r.worst_max_rel, 0.05);
  EXPECT_GE(r.worst_min_ratio, 0.98);
  EXPECT_LE(r.worst_mean_err, 0.05);
  EXPECT_GE(r.nees_in_band_candidate, 45);
  EXPECT_GE(r.nees_in_band_reference, 45);
}

// The same bars with the noise learned online: the truth moves with 3× the
// model's white noise and a quarter of its torch noise; the adaptation,
// driven by the exact filter's innovations, gives both filters the same
// noise sequence (the sparse filter's accuracy holds with adaptation on).
TEST(AmScenario, SparseFilterMatchesTheExactFilterWithAdaptiveNoise) {
  AmReplayOptions o = small_ring();
  o.adaptive = true;
  o.true_white = 3, o.true_torch = 0.25;
  const AmReplayResult r = run_am_replay(o);
  ASSERT_EQ(r.cycles.size(), 50u);
  std::cout << "adaptive: learned white × " << r.learned_white << " (3), torch × " << r.learned_torch << " (0.25); worst: mean |σs/σe − 1| = "
            << r.worst_mean_rel << ", max = " << r.worst_max_rel << ", min σs/σe = " << r.worst_min_ratio << ", mean |Δx̂|/σe = " << r.worst_mean_err
            << "; NEES in band: sparse " << r.nees_in_band_candidate << ", dense " << r.nees_in_band_reference << " of 50\n";
  EXPECT_LE(r.worst_mean_rel, 0.01);
  EXPECT_LE(r.worst_max_rel, 0.05);
  EXPECT_GE(r.worst_min_ratio, 0.98);
  EXPECT_LE(r.worst_mean_err, 0.05);
  // Both filters equally consistent; fewer captures in the band than with
  // the right noise from the start (the first ones are learned from).
  EXPECT_NEAR(r.nees_in_band_candidate, r.nees_in_band_reference, 2);
  EXPECT_GE(r.nees_in_band_reference, 30);
  // The learning moved toward the truth's scales.
  EXPECT_GT(r.learned_white, 1.5);
  EXPECT_LT(r.learned_torch, 0.7);
}

// The dense filter (blocked BLAS-3 prediction, SYRK update) against the
// textbook covariance filter (sparse LU solves column by column, the Joseph
// form) over the whole replay: the laid points' covariance and mean equal
// to 1e-10 relative at every capture.
TEST(AmScenario, DenseFilterEqualsTheTextbookFilter) {
  AmReplayOptions o = small_ring();
  o.cycles = 20;
  o.candidate = [] { return std::make_unique<filter::DenseKalmanFilter>(); };
  o.reference = [] { return std::make_unique<TextbookKalmanFilter>(); };
  o.compare_covariance = true;
  const AmReplayResult r = run_am_replay(o);
  ASSERT_EQ(r.cycles.size(), 20u);
  std::cout << "dense vs textbook: worst max |ΔP|/max|P| = " << r.worst_covariance_rel << ", max |Δx̂|/max|x̂| = " << r.worst_mean_diff
            << ", max |σ/σ_e − 1| = " << r.worst_max_rel << "\n";
  EXPECT_GT(r.max_n, 250);
  EXPECT_LE(r.worst_covariance_rel, 1e-10);
  EXPECT_LE(r.worst_mean_diff, 1e-10);
  EXPECT_LE(r.worst_max_rel, 1e-10);
  EXPECT_EQ(r.nees_in_band_candidate, r.nees_in_band_reference);
}

}  // namespace
}  // namespace fieldsense::acceptance
