// The files a run writes as it goes (docs/outputs.md): metrics.csv (a row
// per step), views.csv and parameters.csv (a row per capture), belief.h5
// and the VTK series (the belief over every control point at each
// capture). Every write is checked: a failed one is an IoError naming the
// file, and what was written before it stays valid. A resumed run's files
// are cut back to its checkpoint, after all of them were checked.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "fieldsense/geometry/mesh.h"
#include "fieldsense/model/heat_model.h"
#include "fieldsense/sensing/camera.h"
#include "experiment/belief_file.h"

namespace fieldsense::runner {

struct RunState;

/// One row of views.csv: a capture, where it was taken from, how it was
/// chosen and what it measured.
struct ViewRecord {
  long capture = 0;
  double t = 0;  ///< s
  std::string policy;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();         ///< of the camera, m
  Eigen::Vector3d rotation_vector = Eigen::Vector3d::Zero();  ///< of the camera's orientation, rad
  std::array<double, 6> joints{};
  double travel_time = 0, waited = 0, predicted_gain = 0;
  size_t points_observed = 0, points_measured = 0;
  int points_saturated = 0;
  // The innovation (NaN / 0 without measurements).
  double nis = 0;
  int nis_dof = 0;
  double innovation_mean = 0, innovation_rms = 0, predicted_rms = 0;
  double noise_scale = 0, torch_noise_scale = 0, measurement_variance = 0;
  double measurement_error_mean = 0, measurement_error_rms = 0;  ///< against the truth, K
  bool moving = false;  ///< taken on the way to a view (camera.moving_capture_period), not after settling
  size_t static_points_measured = 0;  ///< readings the static cameras (run.static_views) added to this update
  /// Σ νᵢ²/Sᵢᵢ over the readings within the gate (νᵢ² < gate² Sᵢᵢ), divided
  /// by that ratio's mean under the gate for a consistent belief, and their count.
  double nis_gated = 0;
  int nis_gated_dof = 0;
};

/// The belief at one capture over every control point (NaN where a point
/// is not laid or not in the state).
struct CaptureBelief {
  double t = 0;
  std::vector<double> mean, sd, truth;  ///< K, one per control point
};

class RunOutputs {
 public:
  /// A new run's files in `dir` (headers written), or a resumed one's cut
  /// back to `resume` (its rows and captures).
  RunOutputs(const std::filesystem::path& dir, const geometry::Vertices& points, const std::vector<model::ModelParameter>& parameters,
             const RunState* resume);
  ~RunOutputs();

  void metrics_row(const std::string& line);
  void view_row(const ViewRecord& v);
  /// The parameters' estimate and standard deviation after a capture (no-op without parameters).
  void parameters_row(long capture, double t, const Eigen::VectorXd& theta, const Eigen::MatrixXd& P_theta);
  /// belief.h5's row and the VTK frame: the part's surface, the control
  /// points with the belief, and the camera's frustum out to `frustum_length`.
  void belief(long capture, const CaptureBelief& b, const geometry::TriangleMesh& surface, const Eigen::Isometry3d& X_WC,
              const sensing::PinholeCamera& camera, double frustum_length);
  /// The capture times so far (the VTK series' index, for the checkpoint).
  std::vector<double> capture_times() const;
  /// Closes metrics.csv and views.csv (read back for the run's statistics).
  void close_tables();
  /// summary.json (a complete run).
  void summary(const std::string& json);

 private:
  std::filesystem::path dir_;
  geometry::Vertices points_;
  std::ofstream metrics_, views_, parameters_;
  bool with_parameters_ = false;
  std::unique_ptr<BeliefFile> belief_;
  std::vector<std::pair<double, std::string>> pvd_;
};

/// A write that failed is an IoError naming the file (a full disk, a
/// file-size limit), not a silently short output.
void check_written(const std::ostream& s, const std::filesystem::path& p);

}  // namespace fieldsense::runner
