// The hardware-in-the-loop loop (paper Algorithm 1) in virtual time: plan a
// view from the belief, move the emulated UR there while the deposition
// goes on and the filter predicts every dt, capture an emulated IR frame
// rendered from the ground truth, update, log; until the part is done.
// docs/outputs.md describes the run directory it writes.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "fieldsense/runner/experiment/run_statistics.h"
#include "fieldsense/runner/experiment/scenario_config.h"
#include "fieldsense/runner/process/ground_truth.h"

namespace fieldsense::runner {

struct RunSummary {
  double simulated_seconds = 0, wall_seconds = 0;
  long steps = 0, captures = 0;
  double init_end_time = 0;  ///< end of the initialization period (first active_layers layers)
  /// Time averages after the initialization period (K, K²).
  double mean_abs_err_ext = 0, mean_abs_err_int = 0, max_abs_err_ext = 0, max_abs_err_int = 0, mean_var = 0;
  std::string directory;
  double max_lateness = 0;  ///< s, with pacing: the largest wall-clock lag behind the paced schedule
  RunConsistency consistency;  ///< after initialization (run_statistics.h)
  bool complete = true;     ///< false: stopped at RunControl::until or by a stop request (resumable)
  int stop_signal = 0;      ///< the signal of the stop request (stop_request.h) that ended it, else 0
  double checkpoint_time = 0;  ///< incomplete: the virtual time a resume continues from (0: from the start)
};

/// Where simulated ground truths are cached: `ground_truth.cache_dir`, or
/// when it is empty the user's cache, $XDG_CACHE_HOME/fieldsense (absolute
/// XDG_CACHE_HOME only) else ~/.cache/fieldsense.
std::string ground_truth_cache_dir(const ScenarioConfig& config);
/// The scenario's table in it: truth-<hash of the simulator's physics
/// version and the part and process sections>.h5.
std::string ground_truth_cache_file(const ScenarioConfig& config);
/// The ground truth of a scenario: `ground_truth.file` if set, else the
/// cached simulation for the part and process sections (simulated on first
/// use, resumed if a previous simulation was interrupted).
std::shared_ptr<const process::GroundTruth> scenario_ground_truth(const ScenarioConfig& config, std::ostream& log,
                                                                  bool quiet);

class ScenarioPart;
/// Throws InputError, naming the table and the figures, when `truth` does
/// not describe the scenario: it ends before the run, or has a temperature
/// at fewer than 80 % of the control points present at the run's end.
void check_truth_fits(const ScenarioConfig& config, const ScenarioPart& part, const process::GroundTruth& truth);

/// How the loop's virtual time relates to the wall clock.
struct RunPacing {
  /// 0: virtual time, as fast as the machine allows (the default); r > 0:
  /// each filter step waits until the wall clock has advanced by dt / r since
  /// the start (1 = real time, for hardware in the loop). A step that is
  /// late does not wait; lateness is reported in the summary.
  double realtime_rate = 0;
};

/// Interruption and resumption.
struct RunControl {
  /// Continue `directory` from its checkpoint.h5 (written every
  /// run.checkpoint_every captures): the outputs are cut back to the
  /// checkpoint and the run goes on exactly as an uninterrupted one; with
  /// no checkpoint yet, the run starts over. A complete run (summary.json)
  /// is refused.
  bool resume = false;
  /// > 0: stop at this virtual time (s) as if killed there: no summary.json,
  /// the directory resumable from its last checkpoint.
  double until = 0;
  /// Compute the model's next step (the mean by CVODE, M and W) on a second
  /// thread while the filter predicts and the row is logged, and a step's
  /// metrics row from a snapshot of the belief while the next step is
  /// predicted. The numbers are those of the serial order (false), which a
  /// test checks.
  bool pipeline = true;
  /// With `pipeline`: rows overlap the next prediction from this many state
  /// variables on (below, a prediction's completion costs less than
  /// starting a thread per step).
  int overlap_rows_from = 1000;
  /// A new run into a directory that holds one (complete or interrupted)
  /// replaces its files; without it that is refused (run_directory.h).
  bool overwrite = false;
};

/// Runs the experiment into `directory` (created). `progress(t, t_end,
/// line)` is called every few simulated seconds.
RunSummary run_experiment(const ScenarioConfig& config, const std::string& directory,
                          std::shared_ptr<const process::GroundTruth> truth,
                          const std::function<void(double, double, const std::string&)>& progress = {},
                          const RunPacing& pacing = {}, const RunControl& control = {});

/// The estimator model's noise against a ground truth (the offline
/// calibration): the model stepped from the true state at every dt; the
/// one-step residuals truth(t + dt) − f(truth(t)) give the process-noise
/// intensity q = E[r²]/dt, and the truth of points entering the state gives
/// the deposition prior.
struct NoiseCalibration {
  long steps = 0, residuals = 0;
  double process_noise = 0;           ///< K²/s, over all points
  double process_noise_exterior = 0;  ///< K²/s
  double process_noise_interior = 0;  ///< K²/s
  double residual_mean = 0;           ///< K, bias of the one-step prediction
  /// E[r²]/dt fitted as q + q_t·exp(−d²/r_t²), d the distance to the torch,
  /// r_t the best of a few radii: the values for model.process_noise,
  /// model.torch_noise and model.torch_noise_radius.
  double torch_fit_noise = 0, torch_fit_extra = 0, torch_fit_radius = 0;
  /// E[r²]/dt by distance to the torch: bins up to `edge` m.
  struct Bin {
    double edge = 0;
    long count = 0;
    double q = 0, mean = 0;  ///< K²/s, K
  };
  std::vector<Bin> by_distance;
  std::vector<Bin> by_age;  ///< by time since deposition: bins up to `edge` s
  double deposition_mean = 0, deposition_std = 0;  ///< K, truth of entering points
  long entering = 0;
};
NoiseCalibration calibrate_noise(const ScenarioConfig& config, const process::GroundTruth& truth);

/// Re-draws figure.png/.svg (gnuplot) and report.md from a run directory.
void write_report(const std::string& directory);

}  // namespace fieldsense::runner
