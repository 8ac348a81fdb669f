// What a run's outputs say about the belief itself: its consistency against
// the truth (NEES) and against its own measurements (NIS, no truth needed),
// and the error budget — where the error is, by how long ago a point was
// last measured and whether it is on the surface (docs/outputs.md).
#pragma once

#include <array>
#include <cmath>
#include <string>
#include <vector>

namespace fieldsense::runner {

/// Sums over the metrics rows after initialization, per class of point.
struct ErrorBudget {
  /// Classes by the last measurement: in the latest capture, within 10 s,
  /// longer ago, never.
  static constexpr int kAges = 4;
  static const char* age_name(int age);
  /// The class of a point at time t, last measured at `last_measured` (−inf:
  /// never), the latest capture at `last_capture`.
  static int age_of(double t, double last_measured, double last_capture);
  struct Cell {
    double points = 0;             ///< point-rows
    double abs_err = 0, err = 0;   ///< Σ|x̂ − x|, Σ(x̂ − x), K
    double z2 = 0;                 ///< Σ (x̂ − x)² / σ²: the marginal NEES
  };
  std::array<std::array<Cell, 2>, kAges> cells{};  ///< [age][exterior]
  long rows = 0;
  void add(int age, bool exterior, double err, double variance);
  ErrorBudget& operator+=(const ErrorBudget& o);
  /// As a flat vector (a checkpoint) and back.
  std::vector<double> flatten() const;
  static ErrorBudget unflatten(const std::vector<double>& v);
};

/// Consistency from a run directory's metrics.csv and views.csv, over the
/// rows and captures after `after` s.
struct RunConsistency {
  long nees_rows = 0;
  double nees_per_dof = NAN;         ///< mean over rows of NEES / dof (the time average)
  double nees_per_dof_median = NAN;
  double nees_outside = NAN;         ///< share of rows outside their 95 % χ² band
  long nis_captures = 0, nis_dof = 0;
  double nis_per_dof = NAN;          ///< Σ NIS / Σ dof over the captures
  double nis_per_dof_median = NAN;   ///< of the captures' NIS / dof
  double nis_band_low = NAN, nis_band_high = NAN;  ///< the 95 % band of Σ NIS / Σ dof
  double nis_outside = NAN;          ///< share of captures outside their own 95 % band
  /// Within the gate (views.csv nis_gated): Σ calibrated squares / Σ readings
  /// kept, 1 when consistent; and the share of readings beyond the gate.
  double nis_gated_per_dof = NAN, beyond_gate = NAN;
  double innovation_mean = NAN;      ///< K, mean over captures of the innovations' mean
  double noise_scale = NAN, torch_noise_scale = NAN, measurement_variance = NAN;  ///< as learned at the last capture
};
RunConsistency run_consistency(const std::string& directory, double after);

/// A warning when the belief is far from consistent (NIS/dof or NEES/dof
/// outside [0.5, 2]); a NIS/dof that is off only through readings beyond
/// the gate (within it in [0.5, 2]) is named as outliers, not as an
/// untrustworthy uncertainty. Empty otherwise.
std::string consistency_warning(const RunConsistency& c);

/// A run's time averages need this much simulated time after the
/// initialization period to be statistics of the run; a shorter run says so
/// (console, summary.json's after_initialization.note, report.md), and
/// `fieldsense compare` does not rank such runs unless --allow-short.
inline constexpr double kMinSecondsForStatistics = 20.0;
/// Empty when [init_end, end] covers kMinSecondsForStatistics; else why the
/// averages are missing or not to be read as the run's.
std::string short_run_note(double init_end, double end);

}  // namespace fieldsense::runner
