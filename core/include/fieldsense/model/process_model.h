// The estimator's process model as an interface (paper Eqs. 1 and 5,
// docs/model.md): what one step does to the state (ModelStep), the
// parameters a filter may estimate, and the model's checkpoint. The AM
// part's model is deposition_heat_model.h, the mesh part's
// mesh_heat_model.h; other PDEs or discretizations implement HeatModel.
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <map>
#include <string>
#include <vector>

#include "fieldsense/model/thermal_network.h"

namespace fieldsense::model {

/// What one model step [t0, t1] does to the state, in the order the filter
/// applies it: remove `leaving` (state indices before the step), append
/// `entering` (global point ids, with independent priors), then propagate
/// through the implicit step M x(t1) = x(t0) + w + dt·b with w ~ N(0, diag W).
struct ModelStep {
  double t0 = 0, t1 = 0;
  std::vector<int> leaving;        ///< indices into the previous state, ascending
  std::vector<int> entering;       ///< global point ids appended after the survivors
  Eigen::VectorXd entering_mean;   ///< K
  Eigen::VectorXd entering_var;    ///< K²
  /// State indices (after `leaving` and `entering`) of points held in the
  /// state before they were laid and laid in (t0, t1]: their belief is
  /// reset to the independent prior (reset_mean, reset_var) before the
  /// prediction (Filter::reset_variables).
  std::vector<int> reset;
  Eigen::VectorXd reset_mean;      ///< K
  Eigen::VectorXd reset_var;       ///< K²
  Eigen::VectorXd mean;            ///< the mean at t1 through the nonlinear model (CVODE), new state order
  Eigen::SparseMatrix<double> M;   ///< implicit-step matrix, the linearization at the mean at t0
  Eigen::VectorXd W;               ///< diagonal process-noise covariance, K²
  /// W's components (m × 2): the white part q·dt and the torch's (spot's)
  /// part; W is their sum. An adaptive filter scales each by its own factor
  /// (filter::NoiseAdaptation).
  Eigen::MatrixXd W_components;
  CvodeStats cvode;                ///< CVODE work of this step
  // The step's dependence on the model's estimated parameters θ
  // (HeatModel::parameters(), p columns; empty when p = 0), at their values
  // set by set_parameters():
  Eigen::MatrixXd entering_sensitivity;  ///< ∂entering_mean/∂θ
  Eigen::MatrixXd reset_sensitivity;     ///< ∂reset_mean/∂θ
  /// ∂(right-hand side of M x(t1) = x(t0) + w + dt·b)/∂θ: the state's
  /// sensitivity moves as U ← M⁻¹(U + input_sensitivity).
  Eigen::MatrixXd input_sensitivity;
};

/// A model parameter the filter may estimate beside the state
/// (filter::ParameterFilter; docs/model.md "Parameters").
struct ModelParameter {
  std::string name;  ///< the config key it starts from, e.g. "model.heat_input_efficiency"
  std::string unit;
  double prior_mean = 0, prior_std = 0;
};

/// A model's state between steps, as data: the state's points, and the
/// model's own values by name (a counter is a one-entry vector), which each
/// model documents (e.g. how far the deposition order has been consumed and
/// the temperatures of the nodes outside the state).
struct ModelCheckpoint {
  std::vector<int> active;  ///< global ids, in state order
  std::map<std::string, Eigen::VectorXd> values;
  /// The value `name`; throws InputError naming `model` and the value when it
  /// is missing or (with size ≥ 0) has another number of entries.
  const Eigen::VectorXd& value(const std::string& model, const std::string& name, Eigen::Index size = -1) const;
  /// value(model, name, 1)[0] as an integer; InputError unless integral and in [lo, hi].
  long counter(const std::string& model, const std::string& name, long lo, long hi) const;
};

/// A process model the filters can run. Implementations for other PDEs or
/// discretizations plug in here (docs/model.md "Your own model").
class HeatModel {
 public:
  virtual ~HeatModel() = default;
  /// Number of points a state index can refer to (global ids 0..n-1).
  virtual int num_points() const = 0;
  /// Global ids of the points in the state, in state order.
  virtual const std::vector<int>& active() const = 0;
  /// Advances from t0 to t1 given the current state mean (size active()).
  virtual ModelStep step(double t0, double t1, const Eigen::VectorXd& mean) = 0;
  /// The parameters whose values the steps depend on and that are to be
  /// estimated (their prior); none by default.
  virtual std::vector<ModelParameter> parameters() const { return {}; }
  /// Their values for the following steps (size parameters().size()).
  virtual void set_parameters(const Eigen::VectorXd& theta);

  /// What the model carries from step to step besides CVODE's history
  /// (ModelCheckpoint). restore() puts it back (for resuming a run) and
  /// starts CVODE afresh at the next step, which is what a step after a
  /// measurement update does anyway (the mean it is given differs from
  /// CVODE's last output).
  virtual ModelCheckpoint checkpoint() const = 0;
  /// Throws InputError when the checkpoint does not fit this model's part
  /// (naming the entry: a size, a missing or out-of-range value).
  virtual void restore(const ModelCheckpoint& c) = 0;
};

}  // namespace fieldsense::model
