// Ground-truth tables made by simulation: running a simulator into a table
// (resumable, finished when it reaches its end), and a table cached under a
// name that hashes what it depends on, simulated once and read by every
// later run of the same part and process.
#pragma once

#include <functional>
#include <memory>
#include <ostream>
#include <string>

#include "fieldsense/runner/process/ground_truth.h"
#include "fieldsense/runner/process/voxel_simulator.h"

namespace fieldsense::runner::process {

/// Runs `sim` from `resume` (the table's last frame; null: from the start)
/// to `until` (0: the scenario's end), appending every frame to `writer`,
/// and finishes the table when the simulation reaches its end (a table
/// stopped before stays resumable). `progress(t, t_end)` is called as the
/// simulator goes and may throw to stop it (the frames so far are kept).
ProcessSummary simulate_into(VoxelSimulator& sim, TableWriter& writer, const ProcessFrame* resume, double until,
                             const std::function<void(double t, double t_end)>& progress);

/// How to make a table when the cache does not hold it complete.
struct TruthRecipe {
  std::function<VoxelSimulator()> simulator;  ///< the scenario's simulator
  std::vector<TableParameter> parameters;     ///< stored with the table (table_parameters)
  std::string config_yaml;                    ///< stored with the table (the resolved config)
};

/// The complete table `file`: read if it is complete; otherwise simulated
/// into it — continuing a partial table, or (unreadable: moved aside,
/// named in `log`) from the start. One simulation per file: a second
/// process asking for the same file waits on its lock. Progress goes to
/// `log` every 10 s unless `quiet`; `check_stop(t)` is called as the
/// simulator goes and may throw to stop it, the frames so far kept for the
/// next call.
std::shared_ptr<const GroundTruth> ensure_ground_truth(const std::string& file, const TruthRecipe& recipe, std::ostream& log, bool quiet,
                                                       const std::function<void(double t)>& check_stop);

}  // namespace fieldsense::runner::process
