// The filter's acceptance on the AM scenario's own model: a candidate
// filter (the sparse information filter by default) and a reference (the
// exact dense filter by default) fed the same model
// steps (points entering and retiring with the deposition), the same views
// (chosen by the paper's max-uncertainty rule on the reference) and the
// same measurements of a truth drawn from that model (the matched case), so
// that the comparison is of the filters alone. Shared by the acceptance
// test (a small part) and bench/filter_acceptance (the default part).
#pragma once

#include <functional>
#include <memory>
#include <vector>

#include "fieldsense/filter/filter.h"
#include "fieldsense/geometry/am_part.h"
#include "fieldsense/model/heat_model.h"

namespace fieldsense::acceptance {

struct AmReplayOptions {
  geometry::AmPartOptions part;
  model::HeatModelOptions model;
  filter::InformationFilterOptions sparse;
  double capture_interval = 6.0;  ///< s between captures (paper: ≈ 6 s)
  int cycles = 50;                ///< captures
  double view_radius = 0.02;      ///< m: exterior points this close to the target are observed
  double noise_std = 3.0;         ///< K, measurement noise
  unsigned seed = 1;
  bool run_reference = true;          ///< false: the candidate only (speed at sizes the dense filter cannot reach)
  /// The filters compared; empty: InformationFilter(sparse) and DenseKalmanFilter.
  std::function<std::unique_ptr<filter::Filter>()> candidate, reference;
  /// Also compares the laid points' whole covariance block and mean
  /// (worst_covariance_rel, worst_mean_diff): n² per capture.
  bool compare_covariance = false;
  /// Called with the candidate at the end of the replay (its own summary).
  std::function<void(const filter::Filter&)> inspect_candidate;
  /// With adaptation: the truth's process noise scales (white, torch) differ
  /// from the model's W; the filters' noise is learned from the reference
  /// filter's innovations (filter::NoiseAdaptation), and both filters get
  /// the same noise sequence and the same measurement variance.
  bool adaptive = false;
  double true_white = 1, true_torch = 1;
};

/// One capture: after its update, the candidate (c) against the reference (e).
struct CycleRecord {
  double time = 0;
  int n = 0, observed = 0;
  double mean_rel = 0, max_rel = 0, min_ratio = 1;  ///< over points: |σs/σe − 1|, σs/σe
  double mean_err = 0;                              ///< mean |x̂s − x̂e| / σe
  double nees_candidate = 0, nees_reference = 0, nees_lo = 0, nees_hi = 0;  ///< NEES and its 95% band
};

struct AmReplayResult {
  std::vector<CycleRecord> cycles;
  int steps = 0, max_n = 0;
  double simulated_seconds = 0;
  double candidate_seconds = 0, reference_seconds = 0;  ///< filter wall time (predict + update), s
  double candidate_predict_seconds = 0, candidate_update_seconds = 0;
  /// Worst over cycles, and counts of NEES in the band.
  double worst_mean_rel = 0, worst_max_rel = 0, worst_min_ratio = 1, worst_mean_err = 0;
  /// With compare_covariance: max |P_c − P_e| / max |P_e| and max |x̂_c − x̂_e| / max |x̂_e|.
  double worst_covariance_rel = 0, worst_mean_diff = 0;
  int nees_in_band_candidate = 0, nees_in_band_reference = 0;
  filter::InformationFilterSummary sparse_summary;  ///< at the end, when the candidate is the sparse filter
  double learned_white = 1, learned_torch = 1;     ///< the adaptation's scales at the end
};

AmReplayResult run_am_replay(const AmReplayOptions& options);

}  // namespace fieldsense::acceptance
