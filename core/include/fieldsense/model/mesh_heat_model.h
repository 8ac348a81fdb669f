// The estimator's heat model on a mesh part (geometry/mesh_part.h): every
// control point in the state from t = 0, a lumped thermal network over the
// part's links (conduction k·factor, convection and radiation from the
// surface points' areas), heated by a spot moving along a tool path, the
// mean integrated by CVODE (docs/model.md, "Mesh parts").
#pragma once

#include <memory>

#include "fieldsense/geometry/mesh_part.h"
#include "fieldsense/geometry/tool_path.h"
#include "fieldsense/model/heat_model.h"

namespace fieldsense::model {

struct MeshHeatModelOptions {
  MaterialOptions material;          ///< deposition and substrate temperatures unused
  double dt = 0.15;                  ///< s, filter step
  double initial_temperature = 300;  ///< K, prior mean of every point at t = 0
  double initial_std = 5;            ///< K, prior standard deviation at t = 0
  double process_noise = 1300;       ///< K²/s, white, every point
  double spot_noise = 0;             ///< K²/s extra at the spot, Gaussian in distance
  double spot_noise_radius = 0.003;  ///< m
  double absorbed_fraction = 0.8;    ///< share of the spot's power the model puts into the part (0: none)
  double spot_radius = 0.003;        ///< m, Gaussian radius of the model's heat input over surface points
  bool radiation = true;
  CvodeOptions cvode;
  void validate() const;  ///< "model.<key> = v: must be ..."
};

class MeshHeatModel final : public HeatModel {
 public:
  /// `spot`: where the heat source is and its power per segment (its
  /// positions on or near the surface).
  MeshHeatModel(std::shared_ptr<const geometry::MeshPart> part, geometry::ToolPath spot,
                const MeshHeatModelOptions& options);
  int num_points() const override { return part_->size(); }
  const std::vector<int>& active() const override { return active_; }
  /// The first step brings every point into the state (entering) with the
  /// initial prior; later steps keep the state.
  ModelStep step(double t0, double t1, const Eigen::VectorXd& mean) override;
  Checkpoint checkpoint() const override { return {active_, 0, -1, Eigen::VectorXd()}; }
  void restore(const Checkpoint& c) override;

  const geometry::MeshPart& part() const { return *part_; }
  const MeshHeatModelOptions& options() const { return options_; }
  /// The network with the spot's input averaged at the interval's midpoint.
  ThermalNetwork network(double ta, double tb) const;

 private:
  std::shared_ptr<const geometry::MeshPart> part_;
  geometry::ToolPath spot_;
  MeshHeatModelOptions options_;
  std::vector<int> active_;
  ThermalNetwork net_;
  std::unique_ptr<NetworkIntegrator> integrator_;
};

}  // namespace fieldsense::model
