// `fieldsense simulate [CONFIG] -o truth.h5`: the ground-truth process of
// the scenario's AM part as an HDF5 look-up table (docs/ground_truth.md).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ostream>

#include <spdlog/logger.h>

#include "fieldsense/runner/experiment/stop_request.h"
#include "commands.h"
#include "log.h"
#include "fieldsense/error.h"
#include "fieldsense/geometry/mesh_io.h"
#include "fieldsense/runner/experiment/scenario_config.h"
#include "fieldsense/runner/process/ground_truth.h"
#include "fieldsense/runner/process/progress.h"
#include "fieldsense/runner/process/ground_truth_cache.h"
#include "fieldsense/runner/process/voxel_simulator.h"
#include "fieldsense/runner/process/vtk_import.h"
#include "experiment/scenario_part.h"

namespace fieldsense::runner {

using process::format_duration;

void add_simulate_command(CLI::App& app, CommandContext& ctx) {
  struct Args {
    std::string config, out = "truth.h5";
    std::vector<std::string> set;
    double until = 0;
    bool resume = false, quiet = false;
    // Domains besides the scenario's own part (the process section still
    // gives the material, the source's shape and the numerics).
    std::string domain = "part", mesh;
    std::vector<double> box_min, box_max, from, to;
    double mesh_scale = 1.0, cell = 0, duration = 0, power = 0, speed = 0;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("simulate", "Simulate the ground-truth process (the scenario's part, a box or a closed mesh) into an HDF5 table");
  cmd->add_option("CONFIG", args->config, "Scenario YAML (default: the embedded default scenario)");
  cmd->add_option("--set", args->set, "Override a config key: key.path=value (repeatable)");
  cmd->add_option("-o,--output", args->out, "The HDF5 table to write (default truth.h5)");
  cmd->add_option("--until", args->until, "Stop at this simulated time (s); the table stays resumable")->check(finite_positive());
  cmd->add_flag("--resume", args->resume, "Continue an interrupted table from its last frame (its stored config is used)");
  cmd->add_flag("-q,--quiet", args->quiet, "No progress lines");
  cmd->add_option("--domain", args->domain,
                  "part (the scenario's own: its AM part, or its mesh for part.kind = mesh; am_part is the same), "
                  "box (a block) or mesh (a closed mesh given here, voxelized)")
      ->check(CLI::IsMember({"part", "am_part", "box", "mesh"}))
      ->capture_default_str();
  cmd->add_option("--box-min", args->box_min, "box: lower corner x,y,z (m)")->delimiter(',')->expected(3)->check(finite_number());
  cmd->add_option("--box-max", args->box_max, "box: upper corner x,y,z (m)")->delimiter(',')->expected(3)->check(finite_number());
  cmd->add_option("--mesh", args->mesh, "mesh: a closed OBJ/PLY/STL mesh");
  cmd->add_option("--mesh-scale", args->mesh_scale, "mesh: metres per file unit")->capture_default_str()->check(finite_positive());
  cmd->add_option("--cell", args->cell, "box/mesh: cell edge (m; default process.voxel)")->check(finite_positive());
  cmd->add_option("--duration", args->duration, "box/mesh: simulated time (s)")->check(finite_positive());
  cmd->add_option("--power", args->power, "box/mesh: source power (W; 0: no source, pure cooling)")->capture_default_str()->check(finite_in(0.0, 1e7));
  cmd->add_option("--speed", args->speed, "box/mesh: source speed (m/s)")->capture_default_str()->check(finite_in(0.0, 10.0));
  cmd->add_option("--from", args->from, "box: source path start x,y,z (m, on the top face)")->delimiter(',')->expected(3)->check(finite_number());
  cmd->add_option("--to", args->to, "box: source path end x,y,z (m)")->delimiter(',')->expected(3)->check(finite_number());
  cmd->callback([&ctx, args] {
    ctx.action = [&ctx, args] {
      const Args& a = *args;
      const bool own_part = a.domain == "part" || a.domain == "am_part";
      if (!own_part) {
        if (a.resume) throw InputError("simulate --resume: supported for the scenario's own part only (--domain part)");
        if (!(a.duration > 0)) throw InputError("simulate --domain " + a.domain + ": --duration must be > 0 s");
        if (a.power < 0 || a.speed < 0) throw InputError("simulate: --power and --speed must be ≥ 0");
      }
      if (a.domain == "box" && (a.box_min.size() != 3 || a.box_max.size() != 3))
        throw InputError("simulate --domain box: needs --box-min x,y,z and --box-max x,y,z");
      if (a.domain == "mesh" && a.mesh.empty()) throw InputError("simulate --domain mesh: needs --mesh FILE");
      std::unique_ptr<process::TableWriter> writer;
      process::ProcessFrame checkpoint;
      ScenarioConfig config;
      if (a.resume) {
        std::string yaml;
        writer = process::TableWriter::reopen(a.out, checkpoint, yaml);
        if (yaml.empty())
          throw InputError(a.out + ": holds no fieldsense config (an imported table?): --resume continues only tables written by simulate");
        if (yaml.rfind("# domain:", 0) == 0)
          throw InputError(a.out + ": a " + yaml.substr(10, yaml.find('\n') - 10) +
                           " table: --resume continues only tables of a scenario's own part");
        config = parse_scenario(yaml, a.out + ":/config");
        if (!a.config.empty() || !a.set.empty())
          ctx.log->warn("--resume uses the config stored in " + a.out + "; CONFIG and --set are ignored");
      } else {
        config = load_scenario(a.config, a.set);
      }
      const double h = a.cell > 0 ? a.cell : config.process.voxel;
      process::ProcessScenario scenario;
      std::string domain_note;
      if (a.domain == "box") {
        const Eigen::Vector3d lo(a.box_min[0], a.box_min[1], a.box_min[2]), hi(a.box_max[0], a.box_max[1], a.box_max[2]);
        for (int k = 0; k < 3; ++k)
          if (!(hi[k] > lo[k]))
            throw InputError("simulate --box-min/--box-max: along " + std::string(1, "xyz"[k]) + " the box runs from " + std::to_string(lo[k]) +
                             " to " + std::to_string(hi[k]) + " m; --box-max must exceed --box-min on every axis");
        const Eigen::Vector3d from = a.from.size() == 3 ? Eigen::Vector3d(a.from[0], a.from[1], a.from[2]) : Eigen::Vector3d::Zero();
        const Eigen::Vector3d to = a.to.size() == 3 ? Eigen::Vector3d(a.to[0], a.to[1], a.to[2]) : Eigen::Vector3d::Zero();
        if (a.power > 0 && (a.from.size() != 3 || a.to.size() != 3 || !(a.speed > 0)))
          throw InputError("simulate --domain box --power > 0: needs --from, --to and --speed > 0");
        scenario = process::box_scenario(lo, hi, h, a.duration, a.power, from, to, a.speed);
        domain_note = "box";
      } else if (a.domain == "mesh") {
        geometry::MeshReadOptions mo;
        mo.scale = a.mesh_scale;
        const geometry::TriangleMesh mesh = geometry::read_mesh(a.mesh, mo).mesh;
        if (a.power > 0 && !(a.speed > 0)) throw InputError("simulate --domain mesh --power > 0: needs --speed > 0");
        scenario = process::mesh_scenario(mesh, h, a.duration, a.power, a.speed);
        domain_note = "mesh " + a.mesh;
      } else {
        scenario = scenario_process(config);
      }
      process::VoxelSimulator sim(std::move(scenario), config.process);
      if (!writer) {
        const process::TableGrid grid = process::table_grid(sim);
        // A box or mesh table keeps its domain in a comment of the stored
        // config; --resume refuses it (the config alone cannot rebuild it).
        writer = std::make_unique<process::TableWriter>(
            a.out, sim.node_positions(), sim.node_activation(), &grid, process::table_parameters(config.process),
            domain_note.empty() ? to_yaml(config) : "# domain: " + domain_note + " (not resumable)\n" + to_yaml(config));
      }
      const auto& g = sim.scenario().grid;
      const double start = a.resume ? checkpoint.time : 0.0;
      const double stop = a.until > 0 ? std::min(a.until, sim.scenario().end_time) : sim.scenario().end_time;
      const process::SimulationWork work(sim.node_activation());
      ctx.out << "simulate: " << (domain_note.empty() ? config.name : domain_note) << ", " << g.nx() << " × " << g.ny() << " × " << g.nz() << " cells, "
              << sim.node_cells().size() << " nodes, until " << stop << " s, frames every " << config.process.output_interval << " s → " << a.out
              << " (" << work.estimate(start, stop) << ")\n";
      ctx.out.flush();
      const auto t0 = std::chrono::steady_clock::now();
      double last_print = -1e9;
      clear_stop_request();
      install_stop_handlers();
      auto progress = [&](double t, double t_end) {
        if (const int sig = stop_requested())
          throw StopRequested(sig, "simulate: stopped by " + signal_name(sig) + " at t = " + std::to_string(t) + " s; " + a.out +
                                       " holds the frames so far (" + std::to_string(writer->frames()) +
                                       "); continue it with the same command and --resume");
        if (a.quiet) return;
        const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (wall - last_print < 5 && t < t_end) return;
        last_print = wall;
        ctx.log->info("simulate: " + work.progress(start, t, t_end, wall));
      };
      const process::ProcessSummary s = process::simulate_into(sim, *writer, a.resume ? &checkpoint : nullptr, a.until, progress);
      const bool done = s.time >= sim.scenario().end_time - 1e-9;
      const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      char buf[400];
      std::snprintf(buf, sizeof buf,
                    "simulate: %s at t = %.2f s in %s: %ld frames, peak %.0f K, energy in %.1f J = lost %.1f J + stored %.1f J "
                    "(balance %.2e), CVODE %ld steps, %ld Newton, %ld linear setups, %ld Krylov iterations, %ld restarts\n",
                    done ? "complete" : "stopped (resumable)", s.time, format_duration(wall).c_str(), writer->frames(),
                    s.peak_temperature, s.energy_in, s.energy_lost, s.energy_stored, s.balance_error(), s.steps, s.newton_iters,
                    s.linear_setups, s.linear_iters, s.restarts);
      ctx.out << buf;
      return 0;
    };
  });
}

void add_import_command(CLI::App& app, CommandContext& ctx) {
  struct Args {
    std::string pvd, out = "truth.h5";
    process::VtkImportOptions o;
  };
  auto a = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("import-vtk", "Convert a VTK XML time series (.pvd + .vtu/.pvtu) into a ground-truth table");
  cmd->add_option("SERIES", a->pvd, "The .pvd collection")->required();
  cmd->add_option("-o,--output", a->out, "The HDF5 table to write (default truth.h5)");
  cmd->add_option("--array", a->o.array, "Point-data array holding the temperature")
      ->capture_default_str()
      ->check(CLI::Validator([](std::string& v) { return v.empty() ? std::string("an array name is needed") : std::string(); }, "NAME"));
  cmd->add_option("--length-scale", a->o.length_scale, "Metres per input length unit (0.001 for mm)")->capture_default_str()->check(finite_positive());
  cmd->add_option("--temperature-offset", a->o.temperature_offset, "Added to every value to give K (273.15 for °C)")->capture_default_str()->check(finite_number());
  cmd->add_option("--merge-tolerance", a->o.merge_tolerance, "Points closer than this (m) are one node")->capture_default_str()->check(finite_non_negative());
  cmd->callback([&ctx, a] {
    ctx.action = [&ctx, a] {
      const process::VtkImportSummary s = process::import_vtk_series(a->pvd, a->out, a->o);
      char buf[300];
      std::snprintf(buf, sizeof buf, "import-vtk: %s → %s: %ld frames (%.6g … %.6g s), %ld nodes, peak %.1f K\n", a->pvd.c_str(),
                    a->out.c_str(), s.frames, s.start_time, s.end_time, s.nodes, s.peak_temperature);
      ctx.out << buf;
      return 0;
    };
  });
}

}  // namespace fieldsense::runner
