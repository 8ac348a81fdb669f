#include "fieldsense/runner/process/ground_truth_cache.h"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>

#include "fieldsense/error.h"
#include "fieldsense/runner/process/progress.h"
#include "io/file_lock.h"

namespace fieldsense::runner::process {
namespace fs = std::filesystem;

ProcessSummary simulate_into(VoxelSimulator& sim, TableWriter& writer, const ProcessFrame* resume, double until,
                             const std::function<void(double, double)>& progress) {
  const ProcessSummary s = sim.run([&](const ProcessFrame& f) { writer.append(f); }, resume, until, progress);
  if (s.time >= sim.scenario().end_time - 1e-9) writer.finish(s);
  return s;
}

std::shared_ptr<const GroundTruth> ensure_ground_truth(const std::string& file, const TruthRecipe& recipe, std::ostream& log, bool quiet,
                                                       const std::function<void(double)>& check_stop) {
  // One simulation per table: a second run of the same part (a parallel
  // compare, another terminal) waits for it rather than taking the file
  // for damaged.
  const FileLock lock(file + ".lock", [&](const std::string& holder) {
    log << "ground truth: another fieldsense" << holder << " is simulating " << file << "; waiting for it\n";
    log.flush();
  });
  bool complete = false;
  if (fs::exists(file)) {
    try {
      complete = TableGroundTruth(file).complete();
    } catch (const InputError&) {
      complete = false;
    }
  }
  if (!complete) {
    VoxelSimulator sim = recipe.simulator();
    std::unique_ptr<TableWriter> writer;
    ProcessFrame checkpoint;
    bool resume = false;
    if (fs::exists(file)) {
      try {
        std::string yaml;
        writer = TableWriter::reopen(file, checkpoint, yaml);
        resume = true;
      } catch (const InputError& e) {
        // Unreadable (a crash mid-write, a damaged disk): kept aside, not
        // overwritten without a word.
        writer.reset();
        const std::string aside = file + ".unreadable-" + std::to_string(::getpid());
        std::error_code ec;
        fs::rename(file, aside, ec);
        log << "ground truth: the cached table " << file << " cannot be resumed (" << e.what() << "); "
            << (ec ? "removed" : "moved aside to " + aside) << ", simulating it anew\n";
        if (ec) fs::remove(file, ec);
        log.flush();
      }
    }
    if (!writer) {
      const TableGrid grid = table_grid(sim);
      writer = std::make_unique<TableWriter>(file, sim.node_positions(), sim.node_activation(), &grid, recipe.parameters, recipe.config_yaml);
    }
    const double start = resume ? checkpoint.time : 0.0;
    const SimulationWork work(sim.node_activation());
    log << "ground truth " << (resume ? "resuming" : "simulating") << " into " << file << " ("
        << sim.node_cells().size() << " nodes, " << sim.scenario().end_time << " s; " << work.estimate(start, sim.scenario().end_time)
        << "; once: later runs of the same part and process read it)\n";
    log.flush();
    const auto t0 = std::chrono::steady_clock::now();
    double last = 0;
    const ProcessSummary s = simulate_into(sim, *writer, resume ? &checkpoint : nullptr, 0, [&](double t, double te) {
      check_stop(t);
      const double w = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (quiet || w - last < 10) return;
      last = w;
      log << "ground truth " << work.progress(start, t, te, w) << "\n";
      log.flush();
    });
    writer.reset();
    char buf[200];
    std::snprintf(buf, sizeof buf, "ground truth done: peak %.0f K, energy balance %.1e, %ld CVODE steps\n", s.peak_temperature,
                  s.balance_error(), s.steps);
    log << buf;
  }
  return std::make_shared<TableGroundTruth>(file);
}

}  // namespace fieldsense::runner::process
