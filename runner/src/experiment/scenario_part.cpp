#include "experiment/scenario_part.h"

#include <algorithm>
#include <cmath>

#include "fieldsense/error.h"
#include "fieldsense/filter/filter.h"
#include "fieldsense/geometry/am_part.h"
#include "fieldsense/geometry/mesh_io.h"
#include "fieldsense/geometry/mesh_part.h"
#include "fieldsense/geometry/subdivision.h"
#include "fieldsense/model/mesh_heat_model.h"

namespace fieldsense::runner {
namespace {

class AmScenarioPart final : public ScenarioPart {
 public:
  explicit AmScenarioPart(const ScenarioConfig& c)
      : config_(c), part_(std::make_shared<const geometry::AmPart>(geometry::make_am_part(c.part))) {
    const int L = c.model.active_layers;
    for (int i = 0; i < part_->points.size(); ++i)
      if (part_->layer[static_cast<size_t>(i)] < L)
        init_end_ = std::max(init_end_, part_->deposition_time[static_cast<size_t>(i)]);
  }
  const geometry::ControlPointSet& points() const override { return part_->points; }
  std::unique_ptr<model::HeatModel> make_model() const override {
    return std::make_unique<model::DepositionHeatModel>(part_, config_.model);
  }
  double end_time() const override { return part_->path.end_time(); }
  double init_end() const override { return init_end_; }
  bool present(int id, double t) const override { return part_->deposited(id, t); }
  bool exterior(int id, double t) const override { return part_->exterior(id, t); }
  Eigen::RowVector3d normal(int id, double t) const override {
    const int above = part_->above[static_cast<size_t>(id)];
    const bool top = above < 0 || !part_->deposited(above, t);
    return top && !part_->wall[static_cast<size_t>(id)] ? Eigen::RowVector3d(0, 0, 1)
                                                        : Eigen::RowVector3d(part_->points.normal.row(id));
  }
  geometry::TriangleMesh surface(double t) const override { return part_->deposited_mesh(t, true); }
  double geometry_time(double t) const override { return t; }
  std::vector<Eigen::AlignedBox3d> occluders(double t) const override {
    // Robot A's torch: a box standing on the torch point.
    const Eigen::Vector3d p = part_->path.position(t);
    const Eigen::Vector3d h(config_.robot.torch_radius, config_.robot.torch_radius, 0);
    return {Eigen::AlignedBox3d(p - h + Eigen::Vector3d(0, 0, 0.002),
                                p + h + Eigen::Vector3d(0, 0, config_.robot.torch_height))};
  }
  Eigen::AlignedBox3d cell() const override {
    const geometry::AmPartOptions& po = config_.part;
    return Eigen::AlignedBox3d(
        Eigen::Vector3d(-0.5 * po.substrate_length, -0.5 * po.substrate_width, -po.substrate_thickness),
        Eigen::Vector3d(0.5 * po.substrate_length, 0.5 * po.substrate_width, po.layers * po.layer_height));
  }

 private:
  ScenarioConfig config_;
  std::shared_ptr<const geometry::AmPart> part_;
  double init_end_ = 0;
};

class MeshScenarioPart final : public ScenarioPart {
 public:
  explicit MeshScenarioPart(const ScenarioConfig& c) : config_(c) {
    geometry::MeshPartOptions o;
    o.spacing = c.part.control_point_spacing;
    part_ = std::make_shared<const geometry::MeshPart>(geometry::make_mesh_part(scenario_mesh(c.mesh), o));
    // The spot's path as the ground truth has it (ray-cast onto the top).
    const MeshPartConfig& m = c.mesh;
    spot_ = geometry::mesh_spot_path(part_->mesh, c.process.voxel, m.duration, c.part.power, c.part.torch_speed);
    end_time_ = std::max(m.duration, spot_.end_time());
  }
  const geometry::ControlPointSet& points() const override { return part_->points; }
  std::unique_ptr<model::HeatModel> make_model() const override {
    const model::HeatModelOptions& m = config_.model;
    model::MeshHeatModelOptions o;
    o.material = m.material;
    o.dt = m.dt;
    o.initial_temperature = config_.process.initial_temperature;
    o.initial_std = m.deposition_std;
    o.process_noise = m.process_noise;
    o.spot_noise = m.torch_noise;
    o.spot_noise_radius = m.torch_noise_radius;
    o.absorbed_fraction = m.heat_input_efficiency;
    o.absorbed_fraction_std = m.heat_input_efficiency_std;
    o.spot_radius = m.heat_input_radius;
    o.radiation = m.radiation;
    o.active_radius = config_.mesh.active_radius;
    o.active_hold = config_.mesh.active_hold;
    o.active_update = config_.mesh.active_update;
    o.cvode = m.cvode;
    return std::make_unique<model::MeshHeatModel>(part_, spot_, o);
  }
  double end_time() const override { return end_time_; }
  double init_end() const override { return 0; }
  bool present(int, double) const override { return true; }
  bool exterior(int id, double) const override { return id < part_->num_surface; }
  Eigen::RowVector3d normal(int id, double) const override { return part_->points.normal.row(id); }
  geometry::TriangleMesh surface(double) const override { return part_->mesh; }
  double geometry_time(double) const override { return 0; }
  std::vector<Eigen::AlignedBox3d> occluders(double) const override { return {}; }
  Eigen::AlignedBox3d cell() const override { return geometry::bounding_box(part_->mesh); }

 private:
  ScenarioConfig config_;
  std::shared_ptr<const geometry::MeshPart> part_;
  geometry::ToolPath spot_;
  double end_time_ = 0;
};

}  // namespace

geometry::TriangleMesh scenario_mesh(const MeshPartConfig& m) {
  geometry::MeshReadOptions ro;
  ro.scale = m.scale;
  geometry::TriangleMesh mesh = geometry::read_mesh(m.file, ro).mesh;
  if (m.up == "y")  // (x, y, z) → (x, −z, y): +y becomes +z, handedness kept
    for (Eigen::Index i = 0; i < mesh.V.rows(); ++i)
      mesh.V.row(i) = Eigen::RowVector3d(mesh.V(i, 0), -mesh.V(i, 2), mesh.V(i, 1));
  const Eigen::AlignedBox3d bb = geometry::bounding_box(mesh);
  const Eigen::RowVector3d shift(-bb.center().x(), -bb.center().y(), -bb.min().z());
  mesh.V.rowwise() += shift;
  if (m.subdivisions > 0)
    mesh = geometry::subdivide(mesh, m.subdivisions, geometry::SubdivisionScheme::kLoop);
  return mesh;
}

process::ProcessScenario scenario_process(const ScenarioConfig& config) {
  if (config.part_kind == PartKind::kMesh)
    return process::mesh_scenario(scenario_mesh(config.mesh), config.process.voxel, config.mesh.duration,
                                  config.part.power, config.part.torch_speed);
  return process::am_part_scenario(geometry::make_am_part(config.part), config.process);
}

std::unique_ptr<ScenarioPart> make_scenario_part(const ScenarioConfig& config) {
  if (config.part_kind == PartKind::kMesh) return std::make_unique<MeshScenarioPart>(config);
  return std::make_unique<AmScenarioPart>(config);
}

Eigen::AlignedBox3d cell_keep_out(const ScenarioConfig& config, const ScenarioPart& part) {
  return {part.cell().min() - Eigen::Vector3d::Constant(config.robot.keep_out_margin),
          part.cell().max() + Eigen::Vector3d::Constant(config.robot.keep_out_margin)};
}

robot::EmulatedUrOptions robot_options(const ScenarioConfig& config, const ScenarioPart& part) {
  robot::EmulatedUrOptions ro;
  ro.model = config.robot.model;
  ro.X_WBase = Eigen::Isometry3d::Identity();
  ro.X_WBase.translation() << config.robot.base[0], config.robot.base[1], config.robot.base[2];
  ro.X_WBase.linear() = Eigen::AngleAxisd(config.robot.base_yaw_deg * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  ro.X_FlangeCamera = Eigen::Isometry3d::Identity();
  ro.X_FlangeCamera.translation() << 0, 0, config.robot.camera_offset;
  ro.limits = config.robot.limits;
  ro.keep_out = {cell_keep_out(config, part)};
  return ro;
}

camera::IrCameraOptions camera_options(const ScenarioConfig& config) {
  camera::IrCameraOptions co = config.camera;
  co.seed = static_cast<unsigned>(config.run.seed);
  return co;
}

std::unique_ptr<filter::Filter> make_state_filter(const ScenarioConfig& config) {
  switch (config.filter_kind) {
    case FilterKind::kDense: return std::make_unique<filter::DenseKalmanFilter>();
    case FilterKind::kEnsemble: return std::make_unique<filter::EnsembleKalmanFilter>(config.ensemble);
    case FilterKind::kLowRank: return std::make_unique<filter::LowRankFilter>(config.low_rank);
    case FilterKind::kSparse: break;
  }
  return std::make_unique<filter::InformationFilter>(config.filter);
}

std::shared_ptr<const sensing::RaycastScene> raycast_scene_at(const ScenarioPart& part, double t) {
  std::vector<geometry::TriangleMesh> occluders;
  for (const auto& b : part.occluders(t)) occluders.push_back(geometry::union_of_boxes_mesh({b}));
  return std::make_shared<const sensing::RaycastScene>(part.surface(t), occluders);
}

}  // namespace fieldsense::runner
