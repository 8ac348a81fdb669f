// The estimator's heat model on a mesh part (geometry/mesh_part.h): a
// lumped thermal network over the part's links (conduction k·factor,
// convection and radiation from the surface points' areas), heated by a spot
// moving along a tool path, the mean integrated by CVODE (docs/model.md,
// "Mesh parts"). The state holds every control point from t = 0, or — with
// an active radius — only the points near the spot's recent and coming path
// (the mesh analogue of the AM part's active layers).
#pragma once

#include <memory>

#include "fieldsense/geometry/mesh_part.h"
#include "fieldsense/geometry/point_index.h"
#include "fieldsense/geometry/tool_path.h"
#include "fieldsense/model/material.h"
#include "fieldsense/model/process_model.h"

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
  /// Prior standard deviation of absorbed_fraction as a parameter the filter
  /// estimates (0: known, not estimated).
  double absorbed_fraction_std = 0;
  double spot_radius = 0.003;        ///< m, Gaussian radius of the model's heat input over surface points
  bool radiation = true;
  /// m, 0: every point in the state from t = 0. Otherwise the state holds the
  /// points within this distance of the spot's path over [t − active_hold,
  /// t + active_update] (while the spot is on), recomputed every
  /// active_update seconds (at multiples of it); a point that leaves keeps its
  /// last estimate as the fixed temperature its state neighbours couple to,
  /// and re-enters from it. At least 2.5 spot_radius (the heated points).
  double active_radius = 0;
  double active_hold = 10;    ///< s, ≥ 0
  double active_update = 1;   ///< s, > 0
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
  /// The first step brings the state's points in (entering) with the
  /// initial prior; later steps keep the state, or with an active radius
  /// change it at the update times (leaving, entering).
  ModelStep step(double t0, double t1, const Eigen::VectorXd& mean) override;
  /// Values "epoch" (round(t / active_update) of the last update, −1
  /// before the first step) and "boundary_T" (every point's last estimate;
  /// empty without an active radius).
  ModelCheckpoint checkpoint() const override;
  /// model.heat_input_efficiency (the absorbed fraction), if its std > 0.
  std::vector<ModelParameter> parameters() const override;
  void set_parameters(const Eigen::VectorXd& theta) override;
  double absorbed_fraction() const { return absorbed_; }
  void restore(const ModelCheckpoint& c) override;
  /// Global ids of the points the state holds from the update at time t
  /// (ascending; every point without an active radius).
  std::vector<int> region(double t) const;

  const geometry::MeshPart& part() const { return *part_; }
  const MeshHeatModelOptions& options() const { return options_; }
  /// The network over every point with the spot's input at the interval's
  /// midpoint.
  ThermalNetwork network(double ta, double tb) const;

 private:
  std::shared_ptr<const geometry::MeshPart> part_;
  geometry::ToolPath spot_;
  MeshHeatModelOptions options_;
  double absorbed_ = 0;  // the absorbed fraction the steps use now
  // The state's sub-network (`net_` restricted to active_, links to points
  // outside as fixed couplings to their boundary_T_) for the active set.
  void build_state_network();
  std::shared_ptr<const geometry::PointIndex> index_;  // the control points (active radius only)
  ThermalNetwork full_;               // every point, no source
  std::vector<int> active_;
  long epoch_ = -1;                   // update epoch of active_ (−1: before the first step)
  Eigen::VectorXd boundary_T_;        // last estimate of every point (active radius only)
  ThermalNetwork net_;                // the state's network, read by the integrator
  bool net_stale_ = true;             // net_ not built for active_ yet (a state change, a restore)
  std::unique_ptr<NetworkIntegrator> integrator_;
};

}  // namespace fieldsense::model
