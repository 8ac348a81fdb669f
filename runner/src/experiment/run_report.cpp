// `fieldsense report DIR` and the end of every run: figure.png/.svg
// (gnuplot) and report.md from a run directory's files.
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "fieldsense/error.h"
#include "fieldsense/runner/experiment/experiment.h"

namespace fieldsense::runner {
namespace fs = std::filesystem;
namespace {

double number(const nlohmann::json& j, const char* key, double otherwise = NAN) {
  return j.is_object() && j.contains(key) && j[key].is_number() ? j[key].get<double>() : otherwise;
}
std::string text(const nlohmann::json& j, const char* key) {
  return j.is_object() && j.contains(key) && j[key].is_string() ? j[key].get<std::string>() : "";
}
// A number for people: `digits` significant digits, a unit, "–" when unknown.
std::string fmt(double v, const char* unit = "", int digits = 3) {
  if (!std::isfinite(v)) return "–";
  char buf[64];
  const double a = std::abs(v);
  if (a >= 1e5 || (a > 0 && a < 1e-3)) std::snprintf(buf, sizeof buf, "%.*e", digits - 1, v);
  else if (a >= std::pow(10.0, digits - 1)) std::snprintf(buf, sizeof buf, "%.0f", v);
  else std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  std::string s = buf;
  if (*unit) s += std::string(" ") + unit;
  return s;
}

}  // namespace

void write_report(const std::string& directory) {
  const fs::path dir(directory);
  if (!fs::exists(dir / "metrics.csv")) throw InputError(directory + ": no metrics.csv (not a run directory)");
  nlohmann::json summary;
  if (fs::exists(dir / "summary.json")) {
    std::ifstream in(dir / "summary.json");
    summary = nlohmann::json::parse(in, nullptr, false);
    if (!summary.is_object()) throw InputError(directory + "/summary.json: not a JSON object");
  }
  const double init_end = number(summary, "initialization_end_s", 0.0);
  const double t_end = number(summary, "simulated_s", NAN);
  const std::string scenario = text(summary, "scenario"), policy = text(summary, "policy"), filter = text(summary, "filter");
  std::string title = scenario.empty() ? dir.filename().string() : scenario;
  if (!policy.empty()) title += " — policy " + policy;
  if (!filter.empty()) title += ", filter " + filter;
  const bool views = fs::exists(dir / "views.csv");
  // The paper's figure: errors at exterior and interior active points, the
  // mean variance, and the belief's consistency (NEES/dof against the
  // truth, NIS/dof at the captures; 1 when consistent); the
  // initialization period shaded, the captures marked, one time axis.
  const std::string script = (dir / "figure.gp").string();
  {
    std::ofstream g(script);
    g << "set datafile separator ','\nset datafile missing 'nan'\nset key top right\nset grid\n"
      << "init = " << init_end << "\n";
    if (std::isfinite(t_end)) g << "set xrange [0:" << t_end << "]\n";
    g << "set lmargin at screen 0.09\nset rmargin at screen 0.97\n"
      << "do for [fmt in 'png svg'] {\n"
      << "  if (fmt eq 'png') { set terminal pngcairo size 1000,1000 } else { set terminal svg size 1000,1000 }\n"
      << "  set output 'figure.'.fmt\n"
      << "  set multiplot layout 3,1 title \"" << title << "\" noenhanced\n"
      << "  set object 1 rect from graph 0, graph 0 to first init, graph 1 fc rgb '#dddddd' fs solid 0.5 noborder behind\n"
      << "  set ylabel 'absolute error [K]'\n  unset xlabel\n  set format x ''\n"
      << "  plot 'metrics.csv' every ::1 using 1:3 with lines lw 1 title 'max, exterior', "
         "'' every ::1 using 1:4 with lines lw 2 title 'mean, exterior', "
         "'' every ::1 using 1:5 with lines lw 1 title 'max, interior', "
         "'' every ::1 using 1:6 with lines lw 2 title 'mean, interior'"
      << (views ? ", 'views.csv' every ::1 using 2:(0) with points pt 9 ps 1 lc rgb '#444444' title 'capture'" : "") << "\n"
      << "  set ylabel 'mean variance [K^2]'\n  set logscale y\n"
      << "  plot 'metrics.csv' every ::1 using 1:7 with lines lw 2 title 'mean variance over the state'\n"
      << "  set ylabel 'consistency (1: consistent)'\n  set xlabel 'time [s]'\n  set format x '%g'\n"
      << "  set object 2 rect from graph 0, first 0.5 to graph 1, first 2 fc rgb '#d8ecd8' fs solid 0.5 noborder behind\n"
      << "  plot 'metrics.csv' every ::1 using 1:($9 > 0 ? $8/$9 : 1/0) with lines lw 1 title 'NEES/dof (against the truth)'"
      << (views ? ", 'views.csv' every ::1 using 2:($23 > 0 ? $22/$23 : 1/0) with points pt 7 ps 0.8 title 'NIS/dof (at each capture)'" : "")
      << ", 1 with lines dt 2 lc rgb '#000000' notitle\n"
      << "  unset logscale y\n  unset object 1\n  unset object 2\n  unset multiplot\n}\n";
  }
  const std::string cmd = "cd '" + dir.string() + "' && gnuplot figure.gp 2> figure.log";
  if (std::system(cmd.c_str()) != 0)
    throw InputError(directory + ": gnuplot failed (see figure.log; scripts/setup.sh installs gnuplot-nox)");

  std::ofstream md(dir / "report.md");
  md << "# " << title << "\n\n![errors, variance and consistency](figure.png)\n\n";
  if (summary.empty()) {
    md << "The run is not complete (no summary.json): the figure shows what it wrote so far.\n";
    return;
  }
  md << "| | |\n|---|---|\n"
     << "| simulated | " << fmt(t_end, "s") << " in " << fmt(number(summary, "wall_s"), "s") << " wall (" << fmt(number(summary, "real_time_factor"))
     << "× real time) |\n"
     << "| steps, captures | " << number(summary, "steps", 0) << ", " << number(summary, "captures", 0) << " |\n"
     << "| initialization ends | " << fmt(init_end, "s") << " |\n";
  const nlohmann::json& a = summary.contains("after_initialization") ? summary["after_initialization"] : nlohmann::json::object();
  const double rows = number(a, "rows", 0);
  const std::string short_note = short_run_note(init_end, t_end);
  md << "\n## Errors after initialization (time averages over " << rows << " steps, " << fmt(std::max(0.0, t_end - init_end), "s") << ")\n\n";
  if (!short_note.empty()) md << "**Too short:** " << short_note << ".\n";
  if (rows > 0) {
    md << "| | exterior | interior |\n|---|---|---|\n"
       << "| mean absolute error | " << fmt(number(a, "mean_abs_err_ext_K"), "K") << " | " << fmt(number(a, "mean_abs_err_int_K"), "K") << " |\n"
       << "| max absolute error | " << fmt(number(a, "max_abs_err_ext_K"), "K") << " | " << fmt(number(a, "max_abs_err_int_K"), "K") << " |\n"
       << "\nMean variance over the state: " << fmt(number(a, "mean_var_K2"), "K²") << ".\n";
  }
  if (summary.contains("consistency")) {
    const nlohmann::json& c = summary["consistency"];
    md << "\n## Consistency\n\n"
       << "| measure | value | when consistent |\n|---|---|---|\n"
       << "| NEES/dof against the truth, time average (median) | " << fmt(number(c, "nees_per_dof")) << " (" << fmt(number(c, "nees_per_dof_median"))
       << ") | 1 |\n"
       << "| steps outside their 95 % χ² band | " << fmt(100 * number(c, "nees_outside_band"), "%") << " | 5 % |\n"
       << "| NIS/dof over the captures (no truth needed) | " << fmt(number(c, "nis_per_dof")) << " | "
       << (c.contains("nis_band_95") && c["nis_band_95"].is_array() && c["nis_band_95"][0].is_number()
               ? fmt(c["nis_band_95"][0].get<double>()) + "–" + fmt(c["nis_band_95"][1].get<double>())
               : std::string("–"))
       << " (95 %) |\n"
       << "| captures outside their 95 % χ² band | " << fmt(100 * number(c, "nis_outside_band"), "%") << " | 5 % |\n"
       << "| each reading's own normalized square within the gate (" << fmt(100 * number(c, "readings_beyond_gate"), "%")
       << " of the readings beyond it) | " << fmt(number(c, "nis_gated_per_dof")) << " | 1 |\n"
       << "| mean innovation (the model's bias where it is measured) | " << fmt(number(c, "innovation_mean_K"), "K") << " | 0 |\n"
       << "\nLearned from the captures: process noise × " << fmt(number(c, "noise_scale")) << " (white), × " << fmt(number(c, "torch_noise_scale"))
       << " (at the torch); measurement variance beyond the camera's " << fmt(number(c, "measurement_variance_K2"), "K²") << ".\n";
    const std::string w = text(c, "warning");
    if (!w.empty()) md << "\n**Warning:** " << w << ".\n";
  }
  if (summary.contains("parameters")) {
    md << "\n## Estimated model parameters\n\n| parameter | prior | estimate |\n|---|---|---|\n";
    for (const auto& p : summary["parameters"]) {
      const std::string u = text(p, "unit");
      md << "| `" << text(p, "name") << "` | " << fmt(number(p, "prior_mean"), u.c_str(), 4) << " ± " << fmt(number(p, "prior_std"), u.c_str())
         << " | " << fmt(number(p, "estimate"), u.c_str(), 4) << " ± " << fmt(number(p, "std"), u.c_str()) << " |\n";
    }
  }
  if (summary.contains("error_budget") && summary["error_budget"].is_array() && !summary["error_budget"].empty()) {
    md << "\n## Error budget after initialization\n\n"
       << "Where the error is, by when a point was last measured (share of the point-steps; the mean and mean signed error there; "
          "the share of the total absolute error; z² = error²/variance, 1 when consistent):\n\n"
       << "| last measured | points | share | mean abs error | mean error | share of the error | z² |\n|---|---|---|---|---|---|---|\n";
    for (const auto& b : summary["error_budget"])
      md << "| " << text(b, "last_measured") << " | " << text(b, "points") << " | " << fmt(100 * number(b, "share"), "%", 2) << " | "
         << fmt(number(b, "mean_abs_err_K"), "K") << " | " << fmt(number(b, "mean_err_K"), "K") << " | " << fmt(100 * number(b, "share_of_abs_err"), "%", 2)
         << " | " << fmt(number(b, "mean_z2")) << " |\n";
  }
}

}  // namespace fieldsense::runner
