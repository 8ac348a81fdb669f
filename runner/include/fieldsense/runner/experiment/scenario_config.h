// The scenario config (YAML): what `fieldsense run`, `simulate` and
// `inspect part` read. Every key, unit, default and range is in
// docs/config.md; defaults live in the option structs of core and runner.
#pragma once

#include <string>
#include <vector>

#include "fieldsense/filter/ensemble_kalman_filter.h"
#include "fieldsense/filter/low_rank_filter.h"
#include "fieldsense/filter/information_filter.h"
#include "fieldsense/runner/experiment/config_reader.h"
#include "fieldsense/filter/noise_adaptation.h"
#include "fieldsense/geometry/am_part.h"
#include "fieldsense/model/heat_model.h"
#include "fieldsense/planning/policy.h"
#include "fieldsense/runner/camera/thermal_camera.h"
#include "fieldsense/runner/process/voxel_simulator.h"
#include "fieldsense/runner/robot/robot_driver.h"
#include "fieldsense/sensing/visibility.h"

namespace fieldsense::runner {

/// part.kind: the paper's deposited part, or a closed mesh.
enum class PartKind { kAm, kMesh };
inline const EnumNames<PartKind> kPartKindNames = {{PartKind::kAm, "am"}, {PartKind::kMesh, "mesh"}};
/// filter.kind: the sparse information filter, the exact dense one, the
/// localized ensemble filter, or the low-rank deficit filter.
enum class FilterKind { kSparse, kDense, kEnsemble, kLowRank };
inline const EnumNames<FilterKind> kFilterKindNames = {{FilterKind::kSparse, "sparse"},
                                                       {FilterKind::kDense, "dense"},
                                                       {FilterKind::kEnsemble, "ensemble"},
                                                       {FilterKind::kLowRank, "lowrank"}};
/// sensing.visibility: ray cast against the geometry, or the paper's rule.
enum class Visibility { kRaycast, kPaper };
inline const EnumNames<Visibility> kVisibilityNames = {{Visibility::kRaycast, "raycast"}, {Visibility::kPaper, "paper"}};

/// The experiment around the estimator: robot B, its camera, planning and
/// the run itself (docs/config.md).
struct RunConfig {
  std::string policy = "max_information";  ///< fixed | random | max_value | max_uncertainty | max_information | information_rate | error_rate
  int seed = 1;
  double end_time = 0;                     ///< s; 0: when the tool path ends
  int checkpoint_every = 10;               ///< captures between checkpoints (run --resume); 0: none
  /// Static cameras besides the robot's, at these hemisphere views
  /// (numbered as planning.fixed_view, aimed like the fixed policy's); each
  /// frames whenever the robot's camera does, in the same update.
  std::vector<int> static_views;
};
struct RobotConfig {
  std::string model = "ur5";
  std::vector<double> base{0.45, 0.0, 0.0};  ///< robot base origin in the world, m
  double base_yaw_deg = 180;                 ///< base rotation about world z (180: facing the part at the origin)
  double camera_offset = 0.05;               ///< camera origin along the flange z, m (optical axis = flange z)
  double settle_time = 0.5;                  ///< s before a capture
  robot::MotionLimits limits;                ///< robot.joint_speed, robot.joint_accel (the rest are not keys)
  double keep_out_margin = 0.03;             ///< m added around the part, plate and torch
  double torch_height = 0.12, torch_radius = 0.015;  ///< Robot A's torch: a box above the torch point, m
};
/// camera.*: the emulated IR camera's options (netd, offset_band,
/// range_min, range_max are keys; the seed is run.seed).
struct CameraConfig : camera::IrCameraOptions {};
/// sensing.*: the ray-cast visibility's options (max_incidence_deg,
/// surface_tolerance, sigma = noise.sigma are keys) and the paper's rule.
struct SensingConfig : sensing::RaycastOptions {
  Visibility visibility = Visibility::kRaycast;
  double gbar = 0.1;
};
/// planning.*: where the candidate views come from (core's ViewOptions:
/// standoff, targets, sphere_views, with their defaults) and what they are
/// scored on.
struct PlanningConfig : planning::ViewOptions {
  /// Score views on the belief predicted to the expected arrival time (the
  /// previous move's travel + settle), not on the current one.
  bool predict_to_arrival = true;
};
struct GroundTruthConfig {
  std::string file;                     ///< an HDF5 table; empty: simulate the scenario and cache it
  std::string cache_dir;  ///< where simulated tables are kept, by a hash of their config; empty: $XDG_CACHE_HOME/fieldsense (~/.cache/fieldsense)
};

/// A part given as a closed mesh (part.kind = mesh), heated by a spot that
/// moves over its top along x at part.torch_speed with part.power.
struct MeshPartConfig {
  std::string file;         ///< closed OBJ/PLY/STL; a relative path is relative to the config file's folder
  double scale = 1.0;       ///< m per file unit
  std::string up = "z";     ///< the file's up axis: z, or y (rotated to z)
  int subdivisions = 0;     ///< Loop subdivision levels before the control points are picked
  double duration = 60;     ///< s, the scenario's length (the spot's path and then cooling)
  // The estimated region (config keys model.active_*, MeshHeatModelOptions).
  double active_radius = 0;  ///< m, 0: every control point in the state
  double active_hold = 10;   ///< s
  double active_update = 1;  ///< s
};

struct ScenarioConfig {
  std::string name = "paper_part";  ///< names the run directory
  PartKind part_kind = PartKind::kAm;
  geometry::AmPartOptions part;
  MeshPartConfig mesh;
  model::HeatModelOptions model;
  FilterKind filter_kind = FilterKind::kSparse;
  filter::InformationFilterOptions filter;
  filter::EnsembleOptions ensemble;  ///< filter.ensemble_*: with filter.kind = ensemble only
  filter::LowRankOptions low_rank;   ///< filter.lowrank_*: with filter.kind = lowrank only
  filter::NoiseAdaptationOptions adaptation;  ///< model.adaptive*: the process noise's scale learned online
  process::ProcessOptions process;  ///< the ground-truth simulation (`fieldsense simulate`)
  RunConfig run;
  RobotConfig robot;
  CameraConfig camera;
  SensingConfig sensing;
  PlanningConfig planning;
  GroundTruthConfig ground_truth;
};

/// The part and process sections as YAML: what determines a ground-truth
/// table (its cache key).
std::string ground_truth_yaml(const ScenarioConfig& config);

/// Parses YAML text (`source` names it in messages), then applies
/// overrides "key.path=value" (as `--set` gives them). Unknown keys and
/// out-of-range values throw InputError with the full key path.
ScenarioConfig parse_scenario(const std::string& yaml_text, const std::string& source,
                              const std::vector<std::string>& overrides = {});
/// Reads and parses a file; an empty path gives the defaults.
ScenarioConfig load_scenario(const std::string& path, const std::vector<std::string>& overrides = {});
/// The fully resolved config as YAML (every key, defaults included).
std::string to_yaml(const ScenarioConfig& config);
/// Every key (full path, range, default), in the order the config lists them.
std::vector<ConfigKey> scenario_keys();

}  // namespace fieldsense::runner
