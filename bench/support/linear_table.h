// A ground-truth table over a box for the process and camera benchmarks: a
// rectilinear grid of cubic cells (edge h, every cell a node, all present
// from t = 0) holding a known linear field at two frames, written in the
// documented layout and read back through TableGroundTruth — the reader the
// camera and the run use, on a table of realistic size.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <unistd.h>

#include "fieldsense/runner/process/ground_truth.h"

namespace fieldsense::bench {

inline double linear_field(const Eigen::Vector3d& p, double t) { return 500 + 1e4 * p.x() - 5e3 * p.y() + 2e4 * p.z() + 3 * t; }

/// Writes the linear field on `grid` (every cell a node, present from
/// t = 0) at t = 0 and t = 1 s into `file`.
inline void write_linear_table(const std::string& file, runner::process::TableGrid grid) {
  using namespace runner::process;
  const long n = static_cast<long>(grid.x.size() * grid.y.size() * grid.z.size());
  Eigen::Matrix<double, Eigen::Dynamic, 3> nodes(n, 3);
  grid.node_of_cell.clear();
  long c = 0;
  for (double z : grid.z)
    for (double y : grid.y)
      for (double x : grid.x) {
        grid.node_of_cell.push_back(static_cast<int>(c));
        nodes.row(c++) << x, y, z;
      }
  TableWriter w(file, nodes, std::vector<double>(static_cast<size_t>(n), 0.0), &grid, {}, "name: linear\n");
  for (int f = 0; f < 2; ++f) {
    ProcessFrame fr;
    fr.time = f;
    fr.index = f;
    fr.enthalpy.assign(static_cast<size_t>(n), 0.0);
    for (long i = 0; i < n; ++i) fr.temperature.push_back(static_cast<float>(linear_field(nodes.row(i).transpose(), fr.time)));
    w.append(fr);
  }
  w.finish(ProcessSummary{});
}

/// A uniform grid of cubic cells (edge h) over [lo, hi] holding the linear
/// field, written to a temporary file (removed once open) and opened.
inline std::shared_ptr<const runner::process::TableGroundTruth> linear_table(const Eigen::Vector3d& lo,
                                                                             const Eigen::Vector3d& hi, double h) {
  runner::process::TableGrid grid;
  const auto axis = [h](double a, double b, std::vector<double>& c) {
    for (double x = a + h / 2; x < b; x += h) c.push_back(x);
  };
  axis(lo.x(), hi.x(), grid.x);
  axis(lo.y(), hi.y(), grid.y);
  axis(lo.z(), hi.z(), grid.z);
  const std::string file =
      (std::filesystem::temp_directory_path() / ("fieldsense_bench_table_" + std::to_string(::getpid()) + ".h5")).string();
  write_linear_table(file, grid);
  auto gt = std::make_shared<const runner::process::TableGroundTruth>(file);
  std::filesystem::remove(file);  // the reader keeps it open (POSIX)
  return gt;
}

}  // namespace fieldsense::bench
