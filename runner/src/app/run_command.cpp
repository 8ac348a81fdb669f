// `fieldsense run [CONFIG]` (the experiment, docs/outputs.md) and
// `fieldsense report DIR` (re-draws the figure and report of a run).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <ostream>

#include <nlohmann/json.hpp>

#include <spdlog/logger.h>

#include "commands.h"
#include "log.h"
#include "fieldsense/error.h"
#include "fieldsense/runner/experiment/experiment.h"
#include "fieldsense/runner/experiment/stop_request.h"
#include "experiment/run_directory.h"

namespace fieldsense::runner {

CLI::Validator finite_in(double lo, double hi, bool lo_open) {
  const auto show = [](double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%g", v);
    return std::string(b);
  };
  const std::string range = std::string(lo_open ? "(" : "[") + (lo <= -1e300 ? "-inf" : show(lo)) + ", " + (hi >= 1e300 ? "inf" : show(hi)) + "]";
  return CLI::Validator(
      [lo, hi, lo_open, range](std::string& text) -> std::string {
        char* end = nullptr;
        const double v = std::strtod(text.c_str(), &end);
        if (text.empty() || !end || *end != 0) return "'" + text + "' is not a number";
        if (!std::isfinite(v)) return "'" + text + "' is not a finite number";
        if (v < lo || v > hi || (lo_open && v == lo)) return text + " is outside " + range;
        return "";
      },
      "FINITE in " + range);
}

std::string utc_stamp() {
  const std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y%m%dT%H%M%SZ", std::gmtime(&now));
  return stamp;
}

void add_run_command(CLI::App& app, CommandContext& ctx) {
  struct Args {
    std::string config, out;
    std::vector<std::string> set;
    bool quiet = false, overwrite = false;
    double realtime = 0;
    std::string resume;
    double until = 0;
  };
  auto args = std::make_shared<Args>();
  CLI::App* run = app.add_subcommand("run", "Run the active-perception experiment (default: the paper's §IV scenario)");
  run->add_option("CONFIG", args->config, "Scenario YAML (default: the embedded default scenario = configs/default.yaml)");
  run->add_option("--set", args->set, "Override a config key: key.path=value (repeatable), e.g. --set run.policy=max_uncertainty");
  run->add_option("-o,--output", args->out, "Run directory (default runs/<UTC time>-<name>)");
  run->add_flag("-q,--quiet", args->quiet, "No progress lines");
  run->add_option("--realtime", args->realtime,
                  "Pace virtual time to the wall clock at RATE simulated s per wall s (alone: 1, real time, for hardware in the loop). "
                  "Without it: as fast as possible")
      ->check(finite_positive())
      ->expected(0, 1)
      ->default_str("1")
      ->option_text("[RATE]");
  run->add_option("--resume", args->resume,
                  "Continue the interrupted run in DIR from its last checkpoint, with its config.yaml (no CONFIG, --set or -o)");
  run->add_flag("--overwrite", args->overwrite, "Replace the run in -o DIR if it holds one (complete or interrupted); without it that is refused");
  run->add_option("--until", args->until, "Stop at this virtual time (s) as if interrupted; the run directory stays resumable")
      ->check(finite_positive());
  run->callback([&ctx, args] {
    ctx.action = [&ctx, args] {
      const Args& a = *args;
      if (!a.resume.empty() && (!a.config.empty() || !a.set.empty() || !a.out.empty()))
        throw InputError("run --resume " + a.resume + ": the run's own config.yaml is used; CONFIG, --set and -o are not allowed with it");
      if (!a.resume.empty() && a.overwrite)
        throw InputError("run --resume " + a.resume + " --overwrite: a resume continues the run, --overwrite replaces it; give one of them");
      if (!a.resume.empty() && !std::filesystem::exists(std::filesystem::path(a.resume) / "config.yaml"))
        throw InputError("run --resume " + a.resume + ": no config.yaml there (not a run directory)");
      const ScenarioConfig config = load_scenario(a.resume.empty() ? a.config : (std::filesystem::path(a.resume) / "config.yaml").string(), a.set);
      std::string dir = a.resume.empty() ? a.out : a.resume;
      if (dir.empty()) dir = "runs/" + utc_stamp() + "-" + config.name;
      check_run_directory(dir, !a.resume.empty(), a.overwrite);  // before the ground truth, which may take long
      clear_stop_request();
      install_stop_handlers();  // SIGINT/SIGTERM: stop at the next step, resumable (a second one ends the process)
      const auto truth = [&] {
        LogStream log(ctx.log);
        return scenario_ground_truth(config, log, a.quiet);
      }();
      ctx.log->info(std::string(a.resume.empty() ? "running " : "resuming ") + config.name + " (policy " + config.run.policy +
                    ", filter " + enum_name(kFilterKindNames, config.filter_kind) + ") into " + dir);
      // On a terminal: one line redrawn in place with a bar; otherwise (a log
      // file, CI) plain lines every 5 simulated seconds.
      const bool tty = &ctx.err == &std::cerr && ::isatty(2);
      bool drew = false;
      const RunSummary s = run_experiment(config, dir, truth, [&](double t, double t_end, const std::string& line) {
        if (a.quiet) return;
        if (tty) {
          const int width = 24, done = static_cast<int>(width * std::clamp(t / std::max(1e-9, t_end), 0.0, 1.0));
          ctx.err << "\r\033[K[" << std::string(static_cast<size_t>(done), '#') << std::string(static_cast<size_t>(width - done), '.')
                  << "] " << line;
          drew = true;
          ctx.err.flush();
        } else {
          ctx.log->info(line);
        }
      }, RunPacing{a.realtime}, RunControl{!a.resume.empty(), a.until, true, 1000, a.overwrite});
      if (drew) ctx.err << "\n";
      if (!s.complete) {
        char buf[400];
        if (s.stop_signal != 0) {
          std::snprintf(buf, sizeof buf,
                        "%s: stopped by %s at %.2f s simulated (%ld captures), the rows so far written; a resume continues from %.2f s: "
                        "fieldsense run --resume %s\n",
                        s.directory.c_str(), signal_name(s.stop_signal).c_str(), s.simulated_seconds, s.captures, s.checkpoint_time,
                        s.directory.c_str());
          ctx.err << buf;
          return 128 + s.stop_signal;
        }
        std::snprintf(buf, sizeof buf, "%s: stopped at %.2f s simulated (%ld captures); continue with: fieldsense run --resume %s\n",
                      s.directory.c_str(), s.simulated_seconds, s.captures, s.directory.c_str());
        ctx.out << buf;
        return 0;
      }
      char buf[400];
      if (std::isfinite(s.mean_abs_err_ext) || std::isfinite(s.mean_abs_err_int))
        std::snprintf(buf, sizeof buf,
                      "%s: %.1f s simulated in %.1f s wall (%.1f× real time), %ld captures; after initialization: mean abs error "
                      "%.2f K exterior, %.2f K interior, mean variance %.2f K²\n",
                      s.directory.c_str(), s.simulated_seconds, s.wall_seconds, s.simulated_seconds / std::max(1e-9, s.wall_seconds),
                      s.captures, s.mean_abs_err_ext, s.mean_abs_err_int, s.mean_var);
      else
        std::snprintf(buf, sizeof buf, "%s: %.1f s simulated in %.1f s wall (%.1f× real time), %ld captures; no averages after initialization\n",
                      s.directory.c_str(), s.simulated_seconds, s.wall_seconds, s.simulated_seconds / std::max(1e-9, s.wall_seconds),
                      s.captures);
      ctx.out << buf;
      const RunConsistency& c = s.consistency;
      if (std::isfinite(c.nees_per_dof) || std::isfinite(c.nis_per_dof)) {
        std::string line = "consistency after initialization:";
        if (std::isfinite(c.nees_per_dof)) {
          std::snprintf(buf, sizeof buf, " NEES/dof %.2f (median %.2f) against the truth", c.nees_per_dof, c.nees_per_dof_median);
          line += buf;
        }
        if (std::isfinite(c.nis_per_dof) && c.nis_captures > 0) {
          std::snprintf(buf, sizeof buf, "%s NIS/dof %.2f over %ld captures (%.2f–%.2f when consistent)", std::isfinite(c.nees_per_dof) ? "," : "",
                        c.nis_per_dof, c.nis_captures, c.nis_band_low, c.nis_band_high);
          line += buf;
          if (std::isfinite(c.nis_gated_per_dof)) {
            std::snprintf(buf, sizeof buf, "; each reading's own square within the gate %.2f (%.1f %% of the readings beyond it)", c.nis_gated_per_dof, 100 * c.beyond_gate);
            line += buf;
          }
        } else {
          line += std::string(std::isfinite(c.nees_per_dof) ? "," : "") + " no captures for NIS";
        }
        ctx.out << line << "\n";
      }
      const std::string w = consistency_warning(c);
      if (!w.empty()) ctx.log->warn(w);
      const std::string short_note = short_run_note(s.init_end_time, s.simulated_seconds);
      if (!short_note.empty()) ctx.log->warn(short_note);
      return 0;
    };
  });
  auto cal = std::make_shared<Args>();
  CLI::App* calibrate = app.add_subcommand("calibrate", "Measure the estimator model's process noise and deposition prior against the ground truth");
  calibrate->add_option("CONFIG", cal->config, "Scenario YAML (default: the embedded default scenario)");
  calibrate->add_option("--set", cal->set, "Override a config key: key.path=value (repeatable)");
  calibrate->add_flag("-q,--quiet", cal->quiet, "No progress lines");
  calibrate->callback([&ctx, cal] {
    ctx.action = [&ctx, cal] {
      const ScenarioConfig config = load_scenario(cal->config, cal->set);
      const auto truth = [&] {
        LogStream log(ctx.log);
        return scenario_ground_truth(config, log, cal->quiet);
      }();
      const NoiseCalibration c = calibrate_noise(config, *truth);
      nlohmann::json j = {{"steps", c.steps},
                          {"residuals", c.residuals},
                          {"process_noise_K2_per_s", c.process_noise},
                          {"process_noise_exterior_K2_per_s", c.process_noise_exterior},
                          {"process_noise_interior_K2_per_s", c.process_noise_interior},
                          {"fit_process_noise_K2_per_s", c.torch_fit_noise},
                          {"fit_torch_noise_K2_per_s", c.torch_fit_extra},
                          {"fit_torch_noise_radius_m", c.torch_fit_radius},
                          {"residual_mean_K", c.residual_mean},
                          {"entering", c.entering},
                          {"deposition_mean_K", c.deposition_mean},
                          {"deposition_std_K", c.deposition_std}};
      for (const auto& b : c.by_distance)
        j["by_torch_distance"].push_back({{"up_to_m", b.edge}, {"count", b.count}, {"q_K2_per_s", b.q}, {"mean_K", b.mean}});
      for (const auto& b : c.by_age)
        j["by_age"].push_back({{"up_to_s", b.edge}, {"count", b.count}, {"q_K2_per_s", b.q}, {"mean_K", b.mean}});
      ctx.out << j.dump() << "\n";
      return 0;
    };
  });
  auto dir = std::make_shared<std::string>();
  CLI::App* report = app.add_subcommand("report", "Re-draw figure.png/.svg and report.md of a run directory");
  report->add_option("DIR", *dir, "Run directory")->required();
  report->callback([&ctx, dir] {
    ctx.action = [&ctx, dir] {
      write_report(*dir);
      ctx.out << *dir << "/figure.png, " << *dir << "/report.md\n";
      return 0;
    };
  });
}

}  // namespace fieldsense::runner
