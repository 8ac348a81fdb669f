// The ground-truth look-up table (docs/ground_truth.md): HDF5, written
// incrementally by `fieldsense simulate` (SWMR: a killed run leaves a valid
// table of the frames written so far, and --resume continues from the last
// one), read at any point and time by `GroundTruth`.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "fieldsense/runner/process/voxel_simulator.h"

namespace fieldsense::runner::process {

/// One parameter stored as an attribute of /parameters, with its unit.
struct TableParameter {
  std::string key;
  double value = 0;
  std::string unit;
};

/// The rectilinear grid the nodes come from, if any: cell centres per axis
/// and, per cell (x fastest), its node or −1. Lets the reader interpolate
/// trilinearly.
struct TableGrid {
  std::vector<double> x, y, z;
  std::vector<int> node_of_cell;
};

/// The simulator's cells as a table's grid (voxel_simulator.cpp).
TableGrid table_grid(const VoxelSimulator& sim);

class TableWriter {
 public:
  /// Creates (truncates) `file` with the static datasets and attributes.
  TableWriter(const std::string& file, const Eigen::Matrix<double, Eigen::Dynamic, 3>& nodes,
              const std::vector<double>& activation_time, const TableGrid* grid,
              const std::vector<TableParameter>& parameters, const std::string& config_yaml);
  /// Opens an existing table to append to (resume); `checkpoint` receives
  /// the last frame's exact state. Throws InputError if the file is not a
  /// fieldsense table, is complete, or holds no checkpoint.
  static std::unique_ptr<TableWriter> reopen(const std::string& file, ProcessFrame& checkpoint, std::string& config_yaml);
  ~TableWriter();
  TableWriter(const TableWriter&) = delete;
  TableWriter& operator=(const TableWriter&) = delete;

  /// Appends the frame's time and temperatures, overwrites the checkpoint
  /// and flushes.
  void append(const ProcessFrame& frame);
  /// Marks the table complete and stores the run's summary.
  void finish(const ProcessSummary& summary);
  long frames() const { return frames_; }

 private:
  TableWriter() = default;
  int64_t file_ = -1;  // hid_t
  long frames_ = 0;
  long nodes_ = 0;
};

/// Temperatures anywhere, any time: the interface the emulated camera and
/// the run's error metrics read.
class GroundTruth {
 public:
  virtual ~GroundTruth() = default;
  /// K at p_WP (m) and time t (s); NaN where there is no material.
  virtual double temperature(const Eigen::Vector3d& p_WP, double t) const = 0;
  /// Many points at one time (parallel).
  virtual Eigen::VectorXd temperatures(const Eigen::Matrix<double, Eigen::Dynamic, 3>& p_WP, double t) const = 0;
  virtual double start_time() const = 0;
  virtual double end_time() const = 0;
};

/// Reads a table in the documented layout (from `fieldsense simulate` or
/// elsewhere): trilinear in space when /grid is present (inverse-distance
/// over the 8 nearest nodes otherwise), linear in time between frames,
/// frames cached two at a time. Thread-safe queries.
class TableGroundTruth final : public GroundTruth {
 public:
  explicit TableGroundTruth(const std::string& file);
  ~TableGroundTruth() override;
  double temperature(const Eigen::Vector3d& p_WP, double t) const override;
  Eigen::VectorXd temperatures(const Eigen::Matrix<double, Eigen::Dynamic, 3>& p_WP, double t) const override;
  double start_time() const override;
  double end_time() const override;
  const std::vector<double>& times() const;
  const Eigen::Matrix<double, Eigen::Dynamic, 3>& nodes() const;
  const std::vector<double>& activation_time() const;
  bool complete() const;
  /// The stored config YAML (empty for tables from elsewhere).
  std::string config_yaml() const;
  /// Temperatures of every node at frame f.
  std::vector<float> frame(long f) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The default parameters of a run, with units, for /parameters.
std::vector<TableParameter> table_parameters(const ProcessOptions& options);

}  // namespace fieldsense::runner::process
