// How far a ground-truth simulation is and how long the rest will take.
// The wall time follows the material present, not the simulated time: a
// part's later layers hold more cells. So the work is measured in
// node-seconds, ∫ (nodes with material at t) dt, from the nodes' activation
// times, and the time left is the wall time so far scaled by the work left.
#pragma once

#include <string>
#include <vector>

namespace fieldsense::runner::process {

class SimulationWork {
 public:
  /// `activation`: each node's birth time (s; ≤ 0 for material present
  /// from the start, e.g. the substrate).
  explicit SimulationWork(std::vector<double> activation);
  /// Node-seconds of material between t0 and t1.
  double node_seconds(double t0, double t1) const;
  /// The share of the work in [t0, t_end] done by t (1 when there is none).
  double fraction(double t0, double t, double t_end) const;
  /// Before starting, for [t0, t_end]: "4.3e+06 node-s of work: 10 min
  /// to 31 min at the rates measured on 2 cores".
  std::string estimate(double t0, double t_end) const;
  /// During: "12.3 / 51.2 s simulated (34 % of the work), wall 1.2 min,
  /// about 2.3 min left".
  std::string progress(double t0, double t, double t_end, double wall_seconds) const;

 private:
  std::vector<double> birth_;   ///< sorted
  bool built_ = false;          ///< some node is born after the start
  std::vector<double> prefix_;  ///< prefix_[k] = Σ of the first k births
  double integral_to(double t) const;
};

/// The simulator's rates measured on this project's 2-core machine
/// (Release, 2 OpenMP threads; docs/ground_truth.md), node-seconds per wall
/// second, for an up-front estimate. A part built by deposition (nodes born
/// during the run: CVODE restarts at every birth window) ran at 29,000
/// (configs/small.yaml, 13 s) to 45,500 (the default scenario, 9.1 min); a
/// part present from the start (a mesh under a moving spot) at about 84,000.
inline constexpr double kBuiltNodeSecondsPerWallSecond[2] = {29000.0, 45500.0};
inline constexpr double kPresentNodeSecondsPerWallSecond[2] = {40000.0, 90000.0};

/// "42 s", "3.4 min", "1.2 h".
std::string format_duration(double seconds);

}  // namespace fieldsense::runner::process
