// The AM part's process model: a thermal network over the active control
// points that follows the deposition (only the newest `active_layers`
// layers are estimated), the retired layers and the substrate plate
// integrated beside it (docs/model.md).
#pragma once

#include <array>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "fieldsense/geometry/am_part.h"
#include "fieldsense/model/material.h"
#include "fieldsense/model/process_model.h"
#include "fieldsense/model/thermal_network.h"

namespace fieldsense::model {

struct HeatModelOptions {
  MaterialOptions material;
  int active_layers = 4;          ///< newest layers in the state
  double dt = 0.15;               ///< s, filter step
  double deposition_std = 50;     ///< prior standard deviation of a new point, K
  /// Prior standard deviation of the deposition temperature as a parameter
  /// the filter estimates (K; 0: known, not estimated).
  double deposition_temperature_std = 300;
  /// Prior standard deviation of heat_input_efficiency as an estimated
  /// parameter (0: known, not estimated).
  double heat_input_efficiency_std = 0.2;
  /// Process-noise intensity q (K²/s): W_k = q·dt per point (calibrated
  /// against the ground truth: docs/model.md "Calibration").
  double process_noise = 1300;
  double torch_noise = 820000;    ///< extra intensity at the torch, K²/s (calibrated)
  double torch_noise_radius = 0.0015;  ///< m, Gaussian radius of the extra noise (calibrated)
  /// In-plane spacing of the substrate plate's lattice (m): the plate under
  /// the AM part is part of the model's mean (not of the filter's state),
  /// with its convective and radiating faces; through its thickness the
  /// lattice has max(2, round(thickness / spacing)) levels.
  double substrate_spacing = 0.004;
  bool radiation = true;          ///< include ε σ (T⁴ − T_amb⁴)
  /// The torch's known heat input: efficiency × the tool path's power,
  /// spread over the deposited points within 2.5 radii of the torch with a
  /// Gaussian of this radius (0 = no heat input, the paper's model).
  double heat_input_efficiency = 0;
  double heat_input_radius = 0.003;  ///< m
  /// When a point enters the state: "deposition" (when the deposit covers
  /// it) or "bead" (with the rest of its bead, when the bead starts: the
  /// points not laid yet are held frozen and uncoupled, their links at
  /// G = 0, and reset to the deposition prior when laid). With "bead" the
  /// state — and the sparse filter's pattern — changes a few times per
  /// layer instead of at nearly every step (docs/model.md "Entering").
  std::string entering = "bead";
  CvodeOptions cvode;
  /// The config keys under model (the material section, then the model's
  /// own; model.cvode is CvodeOptions::fields), with their ranges.
  template <typename V, typename O>
  static void fields(V& v, O& o) {
    v.begin_section("material");
    MaterialOptions::fields(v, o.material);
    v.end_section();
    v.field("active_layers", o.active_layers, 1, 1000);
    v.field("dt", o.dt, 1e-6, 100.0);
    v.field("deposition_std", o.deposition_std, 1e-6, 1e4);
    v.field("deposition_temperature_std", o.deposition_temperature_std, 0.0, 1e4);
    v.field("process_noise", o.process_noise, 0.0, 1e8);
    v.field("torch_noise", o.torch_noise, 0.0, 1e8);
    v.field("torch_noise_radius", o.torch_noise_radius, 1e-6, 10.0);
    v.field("substrate_spacing", o.substrate_spacing, 1e-4, 1.0);
    v.field("heat_input_efficiency", o.heat_input_efficiency, 0.0, 1.0);
    v.field("heat_input_radius", o.heat_input_radius, 1e-5, 1.0);
    v.field("heat_input_efficiency_std", o.heat_input_efficiency_std, 0.0, 10.0);
    v.field("radiation", o.radiation);
    static const std::set<std::string> kEntering = {"bead", "deposition"};
    v.field("entering", o.entering, kEntering);
  }
  void validate() const;  ///< every key's range (fields), then the cvode section's
};

/// The AM part's model: lattice control points of the part, capacities
/// ρ c_p V, conductances k·(face area / spacing) between deposited
/// neighbours, convection and radiation on exposed faces (walls, the faces
/// toward not-yet-deposited neighbours, the top), and the substrate plate
/// as a coarser lattice under it. A point enters when the deposit covers
/// it, or with its bead (`HeatModelOptions::entering`); when a new layer
/// starts, the oldest active layer leaves the state. The mean is integrated
/// over the whole deposited part and the plate: the retired layers and the
/// plate go on exchanging heat (their temperatures are the model's, not
/// estimated), and the lowest active layer couples to the retired layer's
/// current temperature (docs/model.md "The background").
class DepositionHeatModel final : public HeatModel {
 public:
  DepositionHeatModel(std::shared_ptr<const geometry::AmPart> part, const HeatModelOptions& options);

  int num_points() const override { return part_->points.size(); }
  const std::vector<int>& active() const override { return active_; }
  ModelStep step(double t0, double t1, const Eigen::VectorXd& mean) override;
  /// model.material.deposition_temperature (if its std > 0), then
  /// model.heat_input_efficiency (if its std > 0).
  std::vector<ModelParameter> parameters() const override;
  void set_parameters(const Eigen::VectorXd& theta) override;
  /// The deposition temperature and efficiency the steps use now.
  double deposition_temperature() const { return T_dep_; }
  double heat_input_efficiency() const { return efficiency_; }
  /// Nodes of the substrate plate's lattice (ids num_points() … + this − 1
  /// in network()).
  int plate_nodes() const { return plate_.count(); }
  /// The model's current temperature of every node (points, then the
  /// plate): the last integrated value outside the state, NaN for points
  /// not yet laid.
  const Eigen::VectorXd& node_temperatures() const { return node_T_; }

  const HeatModelOptions& options() const { return options_; }
  const geometry::AmPart& part() const { return *part_; }
  /// Highest layer with a point in the state (-1 before the first deposit).
  int top_layer() const { return top_layer_; }
  /// The network over `ids` (point ids, and plate nodes from num_points())
  /// at time t: points deposited by t take part, the others are frozen
  /// (their links carry G = 0, so the pattern does not depend on t); with
  /// `as_deposited`, every id takes part (the linearization of a step).
  /// Neighbours outside `ids` are fixed temperatures (their current
  /// node_temperatures()).
  ThermalNetwork network(const std::vector<int>& ids, double t, bool as_deposited) const;

  /// Values "next" (entries of the deposition order consumed), "top_layer"
  /// and "boundary_T" (node_temperatures()).
  ModelCheckpoint checkpoint() const override;
  void restore(const ModelCheckpoint& c) override;
  /// The torch's heat input over [ta, tb]: the deposited points it heats
  /// and their share (W), summing to `efficiency` × the path's power.
  std::vector<std::pair<int, double>> heat_input(double ta, double tb, double efficiency) const;
  /// Adds heat_input(ta, tb) at the nodes of `net` (ids `ids`) that get some.
  void add_heat_input(ThermalNetwork& net, const std::vector<int>& ids, double ta, double tb) const;
  /// s: when point `id` enters the state (its deposition, or its bead's start).
  double enter_time(int id) const { return enter_time_[static_cast<size_t>(id)]; }

 private:
  // `network` with the points deposited by `deposited_by` taking part.
  ThermalNetwork network_at(const std::vector<int>& ids, double t, double deposited_by) const;
  // The substrate plate: a box lattice nx × ny × nz (level 0 at the top)
  // over the plate, cell sizes h.
  struct Plate {
    int nx = 0, ny = 0, nz = 0;
    Eigen::Vector3d h = Eigen::Vector3d::Zero(), lo = Eigen::Vector3d::Zero();
    int count() const { return nx * ny * nz; }
    int node(int i, int j, int k) const { return i + nx * (j + ny * k); }
  };
  Plate plate_;
  std::vector<int> plate_below_;        // per point: the plate node under a first-layer point, -1 otherwise
  std::vector<std::vector<int>> plate_cover_;  // per top plate node: the first-layer points over it
  std::shared_ptr<const geometry::AmPart> part_;
  HeatModelOptions options_;
  double T_dep_ = 0, efficiency_ = 0;  // the parameters' current values
  std::vector<int> active_;
  std::vector<int> order_;            // global ids sorted by enter time, then deposition time
  std::vector<double> enter_time_;    // per point
  size_t next_ = 0;                   // next entry of order_ to enter
  int top_layer_ = -1;
  Eigen::VectorXd node_T_;            // points then plate nodes: the model's temperature outside the state (NaN: not laid)
  std::vector<std::array<int, 6>> nb_;  // lattice neighbours ±x, ±y, ±z (-1: none)
  // The mean's integration set (the active layers and the next one) and its CVODE.
  int integ_lo_ = 0, integ_hi_ = -1;
  std::vector<int> integ_ids_, integ_index_;
  ThermalNetwork integ_net_;
  size_t integ_links_ = 0;
  std::unique_ptr<NetworkIntegrator> integrator_;
  // The background (retired points and the plate), stepped beside it.
  int bg_lowest_ = -1;
  std::vector<int> bg_ids_;
  NetworkStepper bg_stepper_;
  Eigen::VectorXd step_background(double t0, double t1, int lowest);
  // step()'s parts. The layer window moved to t1: entering, leaving and
  // reset points in `st`; returns the state's temperatures at t0 on the new
  // window.
  Eigen::VectorXd advance_window(double t0, double t1, const Eigen::VectorXd& mean, ModelStep& st);
  // The entering, reset and input sensitivities to the estimated parameters.
  void parameter_sensitivities(double t0, double t1, ModelStep& st) const;
  // M (linearized at x0) and the process noise W.
  void linearize(double t0, double t1, const Eigen::VectorXd& x0, ModelStep& st) const;
  // The mean at t1 through the nonlinear model (CVODE between deposition
  // events) and its CVODE counts, the background stepped beside it.
  void integrate_mean(double t0, double t1, const Eigen::VectorXd& x0, ModelStep& st);
};

}  // namespace fieldsense::model
