#include "fieldsense/runner/experiment/experiment.h"

#include <hdf5.h>
#include <nlohmann/json.hpp>


#include <algorithm>
#include <limits>
#include <map>
#include <optional>
#include <thread>
#include <cmath>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <future>
#include <random>
#include <sstream>

#include "fieldsense/error.h"
#include "fieldsense/estimator.h"
#include "fieldsense/filter/innovation.h"
#include "fieldsense/filter/noise_adaptation.h"
#include "fieldsense/geometry/am_part.h"
#include "fieldsense/model/heat_model.h"
#include "fieldsense/planning/planner.h"
#include "fieldsense/planning/policy.h"
#include "fieldsense/runner/camera/thermal_camera.h"
#include "fieldsense/runner/experiment/run_statistics.h"
#include "fieldsense/runner/io/vtk_writer.h"
#include "fieldsense/runner/process/ground_truth_cache.h"
#include "fieldsense/runner/process/voxel_simulator.h"
#include "fieldsense/runner/robot/robot_driver.h"
#include "fieldsense/sensing/visibility.h"
#include "fieldsense/version.h"
#include "experiment/belief_file.h"
#include "experiment/run_outputs.h"
#include "experiment/run_checkpoint.h"
#include "fieldsense/runner/experiment/stop_request.h"
#include "experiment/run_directory.h"
#include "experiment/scenario_part.h"

namespace fieldsense::runner {
namespace fs = std::filesystem;
using SpMat = Eigen::SparseMatrix<double>;

std::string ground_truth_cache_dir(const ScenarioConfig& config) {
  if (!config.ground_truth.cache_dir.empty()) return config.ground_truth.cache_dir;
  // The XDG base directory rule: $XDG_CACHE_HOME if set and absolute, else ~/.cache.
  const char* xdg = std::getenv("XDG_CACHE_HOME");
  if (xdg && *xdg && fs::path(xdg).is_absolute()) return (fs::path(xdg) / "fieldsense").string();
  const char* home = std::getenv("HOME");
  if (home && *home) return (fs::path(home) / ".cache" / "fieldsense").string();
  return (fs::current_path() / "runs" / "cache").string();
}

std::string ground_truth_cache_file(const ScenarioConfig& config) {
  const std::string key = "truth model " + std::to_string(process::kTruthModelVersion) + "\n" + ground_truth_yaml(config);
  return (fs::path(ground_truth_cache_dir(config)) / ("truth-" + hex_hash(key) + ".h5")).string();
}

std::shared_ptr<const process::GroundTruth> scenario_ground_truth(const ScenarioConfig& config, std::ostream& log, bool quiet) {
  if (!config.ground_truth.file.empty()) {
    if (!fs::exists(config.ground_truth.file))
      throw InputError("ground_truth.file = " + config.ground_truth.file + ": no such file");
    try {
      return std::make_shared<process::TableGroundTruth>(config.ground_truth.file);
    } catch (const InputError& e) {
      throw InputError(std::string("ground_truth.file: ") + e.what());
    }
  }
  fs::create_directories(ground_truth_cache_dir(config));
  const std::string file = ground_truth_cache_file(config);
  process::TruthRecipe recipe;
  recipe.simulator = [&config] { return process::VoxelSimulator(scenario_process(config), config.process); };
  recipe.parameters = process::table_parameters(config.process);
  recipe.config_yaml = to_yaml(config);
  return process::ensure_ground_truth(file, recipe, log, quiet, [&file](double t) {
    if (const int sig = stop_requested())
      throw StopRequested(sig, "ground truth: stopped by " + signal_name(sig) + " at t = " + std::to_string(t) + " s; the frames so far are kept in " +
                                   file + " and the next run of this part and process continues it");
  });
}

void check_truth_fits(const ScenarioConfig& config, const ScenarioPart& part, const process::GroundTruth& truth) {
  const std::string source =
      config.ground_truth.file.empty() ? "the cached ground truth " + ground_truth_cache_file(config) : "ground_truth.file = " + config.ground_truth.file;
  const double run_end = config.run.end_time > 0 ? std::min(config.run.end_time, part.end_time()) : part.end_time();
  if (truth.end_time() < run_end - 1e-6) {
    char buf[160];
    std::snprintf(buf, sizeof buf, ": it ends at %.2f s, the run at %.2f s (a table of another scenario, or a simulation stopped early)",
                  truth.end_time(), run_end);
    throw InputError(source + buf);
  }
  // The points that exist at the table's check time must be inside its
  // material: a table of another part gives NaN (or nothing) there.
  const double t = run_end;
  const geometry::ControlPointSet& pts = part.points();
  std::vector<int> present;
  for (int i = 0; i < pts.size(); ++i)
    if (part.present(i, t)) present.push_back(i);
  if (present.empty()) return;
  const Eigen::VectorXd T = truth.temperatures(pts.p_WP(present, Eigen::all), t);
  long finite = 0;
  for (Eigen::Index i = 0; i < T.size(); ++i) finite += std::isfinite(T[i]) ? 1 : 0;
  const double coverage = static_cast<double>(finite) / static_cast<double>(present.size());
  constexpr double kMinCoverage = 0.8;
  if (coverage < kMinCoverage) {
    char buf[300];
    std::snprintf(buf, sizeof buf,
                  ": it has a temperature at %ld of the part's %zu control points at t = %.2f s (%.0f %%, at least %.0f %% expected): "
                  "its nodes do not describe this part (another part's table, other units, or all NaN)",
                  finite, present.size(), t, 100 * coverage, 100 * kMinCoverage);
    throw InputError(source + buf);
  }
}

NoiseCalibration calibrate_noise(const ScenarioConfig& config, const process::GroundTruth& truth) {
  if (config.part_kind != PartKind::kAm)
    throw InputError("calibrate: part.kind = " + enum_name(kPartKindNames, config.part_kind) + " is not supported (the calibration follows the AM part's deposition)");
  auto part = std::make_shared<const geometry::AmPart>(geometry::make_am_part(config.part));
  // Points enter when laid: a point held in the state before it is laid
  // has no residual to fit.
  model::HeatModelOptions mo = config.model;
  mo.entering = "deposition";
  model::DepositionHeatModel model(part, mo);
  const double dt = config.model.dt;
  const double t_end = config.run.end_time > 0 ? std::min(config.run.end_time, part->path.end_time()) : part->path.end_time();
  NoiseCalibration c;
  double sum2 = 0, sum = 0, sum2e = 0, sum2i = 0, dsum = 0, dsum2 = 0;
  long ne = 0, ni = 0;
  // Least squares of r² on [dt, dt·g] with g = exp(−d²/r_t²) (the model's
  // torch-noise shape): the normal equations' sums.
  // One set of sums per candidate radius r_t; the best fit is reported.
  const std::vector<double> radii = {0.001, 0.0015, 0.002, 0.003, 0.004, 0.006, 0.008};
  struct Sums {
    double Sg = 0, Sgg = 0, Srg = 0;
  };
  std::vector<Sums> fit(radii.size());
  double Sr = 0, Srr = 0;
  for (double e : {0.002, 0.004, 0.008, 0.016, 0.032, 1e9}) c.by_distance.push_back({e, 0, 0, 0});
  for (double e : {0.5, 1.0, 3.0, 10.0, 30.0, 1e9}) c.by_age.push_back({e, 0, 0, 0});
  const auto truth_of = [&](const std::vector<int>& ids, double t) {
    Eigen::Matrix<double, Eigen::Dynamic, 3> P(static_cast<Eigen::Index>(ids.size()), 3);
    for (size_t k = 0; k < ids.size(); ++k) P.row(static_cast<Eigen::Index>(k)) = part->points.p_WP.row(ids[k]);
    return truth.temperatures(P, t);
  };
  Eigen::VectorXd x(0);
  for (double t = 0; t + dt <= t_end + 1e-9; t += dt) {
    // The state at t is the truth (where the table has material; the model's value elsewhere).
    const std::vector<int> ids = model.active();
    const Eigen::VectorXd T = truth_of(ids, t);
    for (Eigen::Index k = 0; k < x.size(); ++k)
      if (std::isfinite(T[k])) x[k] = T[k];
    const model::ModelStep s = model.step(t, t + dt, x);
    const std::vector<int>& after = model.active();
    const Eigen::VectorXd T1 = truth_of(after, t + dt);
    // Residuals at the points that were in the state before the step (not entering).
    std::vector<char> entering(static_cast<size_t>(part->points.size()), 0);
    for (int g : s.entering) entering[static_cast<size_t>(g)] = 1;
    const Eigen::Vector3d torch = part->path.position(t);
    for (size_t k = 0; k < after.size(); ++k) {
      const int g = after[k];
      const double r = T1[static_cast<Eigen::Index>(k)] - s.mean[static_cast<Eigen::Index>(k)];
      if (!std::isfinite(r)) continue;
      if (entering[static_cast<size_t>(g)]) {
        dsum += T1[static_cast<Eigen::Index>(k)], dsum2 += T1[static_cast<Eigen::Index>(k)] * T1[static_cast<Eigen::Index>(k)];
        ++c.entering;
        continue;
      }
      sum += r, sum2 += r * r, ++c.residuals;
      const double d2 = (part->points.p_WP.row(g).transpose() - torch).squaredNorm();
      const auto add = [r](std::vector<NoiseCalibration::Bin>& bins, double value) {
        for (auto& b : bins)
          if (value <= b.edge) {
            ++b.count, b.q += r * r, b.mean += r;
            return;
          }
      };
      add(c.by_distance, std::sqrt(d2));
      add(c.by_age, t + dt - part->deposition_time[static_cast<size_t>(g)]);
      Sr += r * r, Srr += r * r * r * r;
      for (size_t a = 0; a < radii.size(); ++a) {
        const double gk = std::exp(-d2 / (radii[a] * radii[a]));
        fit[a].Sg += gk, fit[a].Sgg += gk * gk, fit[a].Srg += r * r * gk;
      }
      if (part->exterior(g, t + dt)) sum2e += r * r, ++ne;
      else sum2i += r * r, ++ni;
    }
    x = s.mean;
    ++c.steps;
  }
  if (c.residuals > 0) {
    c.process_noise = sum2 / c.residuals / dt;
    c.residual_mean = sum / c.residuals;
  }
  if (c.residuals > 0) {
    // Least squares of r² ≈ dt·(q + q_t·g) (q, q_t ≥ 0) for each radius;
    // the smallest sum of squared misfits wins.
    const double N = static_cast<double>(c.residuals);
    c.torch_fit_noise = c.process_noise, c.torch_fit_extra = 0, c.torch_fit_radius = config.model.torch_noise_radius;
    double best = Srr - Sr * Sr / N;  // q alone
    for (size_t a = 0; a < radii.size(); ++a) {
      const Sums& f = fit[a];
      const double det = N * f.Sgg - f.Sg * f.Sg;
      if (!(det > 1e-12 * N * f.Sgg)) continue;
      const double A = (f.Sgg * Sr - f.Sg * f.Srg) / det, B = (N * f.Srg - f.Sg * Sr) / det;  // dt·q, dt·q_t
      if (!(A > 0 && B > 0)) continue;
      // Σ (r² − A − B g)² = Srr − 2(A Sr + B Srg) + A² N + 2AB Sg + B² Sgg
      const double misfit = Srr - 2 * (A * Sr + B * f.Srg) + A * A * N + 2 * A * B * f.Sg + B * B * f.Sgg;
      if (misfit < best) best = misfit, c.torch_fit_noise = A / dt, c.torch_fit_extra = B / dt, c.torch_fit_radius = radii[a];
    }
  }
  for (auto* bins : {&c.by_distance, &c.by_age})
    for (auto& b : *bins)
      if (b.count > 0) b.q /= b.count * dt, b.mean /= b.count;
  if (ne > 0) c.process_noise_exterior = sum2e / ne / dt;
  if (ni > 0) c.process_noise_interior = sum2i / ni / dt;
  if (c.entering > 1) {
    c.deposition_mean = dsum / c.entering;
    c.deposition_std = std::sqrt(std::max(0.0, dsum2 / c.entering - c.deposition_mean * c.deposition_mean));
  }
  return c;
}

}  // namespace fieldsense::runner
