// The checkpoint of a run (`checkpoint.h5` in the run directory,
// docs/outputs.md): everything the loop carries from one capture to the
// next, so that `fieldsense run --resume DIR` continues a run exactly as
// the uninterrupted run would have gone on.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/SparseCore>

#include <array>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "fieldsense/filter/belief.h"
#include "fieldsense/filter/noise_adaptation.h"
#include "fieldsense/model/process_model.h"

namespace fieldsense::runner {

/// The loop's own variables between steps, in the form RunLoop holds them.
struct LoopState {
  double t = 0;  ///< s, virtual time
  long steps = 0, captures = 0;
  long metrics_rows = 0;         ///< rows of metrics.csv up to here (views.csv and belief.h5 have `captures`)
  std::array<double, 5> sums{};  ///< running sums of the after-initialization averages
  long sum_rows = 0;
  double max_lateness = 0;
  double horizon = 0;                  ///< s, expected travel + settle of the next move
  Eigen::SparseMatrix<double> last_M;  ///< the last step's linearization (planning's prediction to arrival)
  Eigen::VectorXd last_W;
  std::vector<double> last_measured;   ///< s, per point (−inf: never)
  double last_capture = -std::numeric_limits<double>::infinity();  ///< s, the latest capture with measurements
  std::optional<Eigen::Isometry3d> current_view;  ///< where the camera looked last ("stay and look again" is a candidate)
};

/// What a run carries from one capture to the next: the loop's state and
/// that of the objects it drives, as data (the checkpoint).
struct RunState {
  LoopState loop;
  double wall_seconds = 0;            ///< wall time spent up to here (added to the resumed part's)
  std::vector<double> capture_times;  ///< s, one per capture (the VTK series' index)
  std::vector<double> budget;         ///< the error budget's sums (ErrorBudget::flatten)
  // The estimator.
  model::ModelCheckpoint model;
  std::string config_hash;     ///< of the resolved config the run ran under (empty in older checkpoints)
  filter::FilterState filter;  ///< the belief (Filter::checkpoint), its kind sparse | dense
  Eigen::VectorXd noise;       ///< the noise adaptation's state (NoiseAdaptation::state())
  // The emulated world.
  std::string camera_noise, policy_rng;  ///< generator states (text form)
  std::array<double, 6> joints{};
  std::vector<double> policy_state;  ///< planning::Policy::state()
  std::vector<double> static_poses;  ///< run.static_views' camera poses, 16 numbers each (column-major); empty before they are placed
  std::vector<std::string> static_camera_noise;  ///< their generator states, one per camera
};

/// FNV-1a of `s` as 16 hex digits (the config's hash in a checkpoint, the
/// cached truth tables' names).
std::string hex_hash(const std::string& s);

/// Writes `path` atomically (a temporary file renamed over it), so that a
/// kill while writing leaves the previous checkpoint.
void write_run_checkpoint(const std::string& path, const RunState& c);
/// Throws InputError naming the file and dataset when it is missing or malformed.
RunState read_run_checkpoint(const std::string& path);

}  // namespace fieldsense::runner
