// The part an experiment runs on, as the loop sees it: the paper's deposited
// AM part (part.kind = am) or a closed mesh heated by a moving spot
// (part.kind = mesh, e.g. the bunny). It gives the control points, the
// estimator's heat model, the ground-truth scenario, and the geometry the
// camera, the visibility and the robot's keep-out need at time t.
// (The ground truth's scenario: scenario_process below.)
#pragma once

#include <Eigen/Geometry>
#include <memory>
#include <vector>

#include "fieldsense/filter/belief.h"
#include "fieldsense/geometry/control_points.h"
#include "fieldsense/geometry/mesh.h"
#include "fieldsense/model/heat_model.h"
#include "fieldsense/runner/camera/thermal_camera.h"
#include "fieldsense/sensing/visibility.h"
#include "fieldsense/runner/experiment/scenario_config.h"
#include "fieldsense/runner/robot/robot_driver.h"
#include "fieldsense/runner/process/voxel_simulator.h"

namespace fieldsense::runner {

class ScenarioPart {
 public:
  virtual ~ScenarioPart() = default;
  virtual const geometry::ControlPointSet& points() const = 0;
  virtual std::unique_ptr<model::HeatModel> make_model() const = 0;
  /// s: when the scenario ends (the tool path, or the mesh's duration).
  virtual double end_time() const = 0;
  /// s: the end of the initialization period (AM: the first active_layers
  /// layers laid; mesh: 0).
  virtual double init_end() const = 0;
  /// Point `id` exists at t (AM: deposited). The state may hold points
  /// before they exist (model.entering = bead): they are left out of the
  /// views, the measurements and every output.
  virtual bool present(int id, double t) const = 0;
  /// Point `id` is on an exposed face at t (and present).
  virtual bool exterior(int id, double t) const = 0;
  /// The outward normal a measurement of exterior point `id` sees at t.
  virtual Eigen::RowVector3d normal(int id, double t) const = 0;
  /// The part's exposed geometry at t (and what it stands on).
  virtual geometry::TriangleMesh surface(double t) const = 0;
  /// The time `surface` and `occluders` depend on: t, or 0 when they are static.
  virtual double geometry_time(double t) const = 0;
  /// Moving obstacles at t (Robot A's torch) for the camera and the arm.
  virtual std::vector<Eigen::AlignedBox3d> occluders(double t) const = 0;
  /// The work cell around the part (keep-out before the margin).
  virtual Eigen::AlignedBox3d cell() const = 0;
};

std::unique_ptr<ScenarioPart> make_scenario_part(const ScenarioConfig& config);

/// What the ground truth simulates for a scenario (`fieldsense simulate`,
/// the run's cached truth): the AM part, or the config's mesh.
process::ProcessScenario scenario_process(const ScenarioConfig& config);

/// The mesh of a mesh part as the scenario uses it: read, scaled, its up
/// axis turned to +z, centred on the origin in x and y, standing on z = 0,
/// then subdivided.
geometry::TriangleMesh scenario_mesh(const MeshPartConfig& mesh);

/// The part's cell grown by the robot's keep-out margin.
Eigen::AlignedBox3d cell_keep_out(const ScenarioConfig& config, const ScenarioPart& part);
/// Robot B as the scenario places it: the emulated UR at its base, the
/// camera on its flange, the cell kept out.
robot::EmulatedUrOptions robot_options(const ScenarioConfig& config, const ScenarioPart& part);
/// The IR camera's options, seeded by run.seed.
camera::IrCameraOptions camera_options(const ScenarioConfig& config);
/// The state's filter of filter.kind with its options.
std::unique_ptr<filter::Filter> make_state_filter(const ScenarioConfig& config);

/// The ray-casting scene of the part's surface and its occluders at t.
std::shared_ptr<const sensing::RaycastScene> raycast_scene_at(const ScenarioPart& part, double t);

}  // namespace fieldsense::runner
