#include "fieldsense/runner/experiment/experiment.h"

#include <hdf5.h>
#include <nlohmann/json.hpp>

#include <unistd.h>

#include <algorithm>
#include <chrono>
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
#include "fieldsense/runner/process/progress.h"
#include "fieldsense/runner/process/voxel_simulator.h"
#include "fieldsense/runner/robot/robot_driver.h"
#include "fieldsense/sensing/visibility.h"
#include "fieldsense/version.h"
#include "experiment/belief_file.h"
#include "experiment/run_outputs.h"
#include "io/file_lock.h"
#include "experiment/run_checkpoint.h"
#include "fieldsense/runner/experiment/stop_request.h"
#include "experiment/run_directory.h"
#include "experiment/scenario_part.h"

namespace fieldsense::runner {
namespace fs = std::filesystem;
using SpMat = Eigen::SparseMatrix<double>;

namespace {

std::string hex_hash(const std::string& s) {
  uint64_t h = 1469598103934665603ull;  // FNV-1a
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

geometry::TriangleMesh box_mesh(const Eigen::AlignedBox3d& b) { return geometry::union_of_boxes_mesh({b}); }

}  // namespace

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
      complete = process::TableGroundTruth(file).complete();
    } catch (const InputError&) {
      complete = false;
    }
  }
  if (!complete) {
    process::VoxelSimulator sim(scenario_process(config), config.process);
    std::unique_ptr<process::TableWriter> writer;
    process::ProcessFrame checkpoint;
    bool resume = false;
    if (fs::exists(file)) {
      try {
        std::string yaml;
        writer = process::TableWriter::reopen(file, checkpoint, yaml);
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
      const process::TableGrid grid = process::table_grid(sim);
      writer = std::make_unique<process::TableWriter>(file, sim.node_positions(), sim.node_activation(), &grid,
                                                      process::table_parameters(config.process), to_yaml(config));
    }
    const double start = resume ? checkpoint.time : 0.0;
    const process::SimulationWork work(sim.node_activation());
    log << "ground truth " << (resume ? "resuming" : "simulating") << " into " << file << " ("
        << sim.node_cells().size() << " nodes, " << sim.scenario().end_time << " s; " << work.estimate(start, sim.scenario().end_time)
        << "; once: later runs of the same part and process read it)\n";
    log.flush();
    const auto t0 = std::chrono::steady_clock::now();
    double last = 0;
    const process::ProcessSummary s = sim.run([&](const process::ProcessFrame& f) { writer->append(f); }, resume ? &checkpoint : nullptr, 0,
                                              [&](double t, double te) {
                                                if (const int sig = stop_requested())
                                                  throw StopRequested(sig, "ground truth: stopped by " + signal_name(sig) + " at t = " +
                                                                               std::to_string(t) + " s; the frames so far are kept in " +
                                                                               file + " and the next run of this part and process "
                                                                               "continues it");
                                                const double w = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
                                                if (quiet || w - last < 10) return;
                                                last = w;
                                                log << "ground truth " << work.progress(start, t, te, w) << "\n";
                                                log.flush();
                                              });
    writer->finish(s);
    writer.reset();
    char buf[200];
    std::snprintf(buf, sizeof buf, "ground truth done: peak %.0f K, energy balance %.1e, %ld CVODE steps\n",
                  s.peak_temperature, s.balance_error(), s.steps);
    log << buf;
  }
  return std::make_shared<process::TableGroundTruth>(file);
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

RunSummary run_experiment(const ScenarioConfig& config, const std::string& directory,
                          std::shared_ptr<const process::GroundTruth> truth,
                          const std::function<void(double, double, const std::string&)>& progress, const RunPacing& pacing,
                          const RunControl& control) {
  const auto wall0 = std::chrono::steady_clock::now();
  const fs::path dir(directory);
  // One run per directory, and a new run does not overwrite an old one
  // unless asked: checked under the lock, before any file is touched.
  const RunDirectoryLock lock(directory);
  check_run_directory(directory, control.resume, control.overwrite, true);
  if (!control.resume && control.overwrite) remove_run_files(directory);
  std::optional<RunCheckpoint> resume_from;
  if (control.resume) {
    if (!fs::is_directory(dir)) throw InputError(directory + ": no such run directory to resume");
    if (fs::exists(dir / "summary.json")) throw InputError(directory + ": the run is complete (summary.json exists); nothing to resume");
    if (fs::exists(dir / "checkpoint.h5")) resume_from = read_run_checkpoint((dir / "checkpoint.h5").string());
    if (resume_from && resume_from->filter.kind != config.filter_kind)  // before any output is touched
      throw InputError(directory + "/checkpoint.h5: filter " + resume_from->filter.kind + ", the config says " + config.filter_kind);
    if (resume_from && !resume_from->config_hash.empty() && resume_from->config_hash != hex_hash(to_yaml(config)))
      throw InputError(directory + "/config.yaml: changed since the checkpoint was written (the run so far ran under another config); "
                       "restore it to resume, or start a new run");
  }
  fs::create_directories(directory);
  const std::unique_ptr<const ScenarioPart> part = make_scenario_part(config);
  const std::unique_ptr<model::HeatModel> model_owner = part->make_model();
  model::HeatModel& model = *model_owner;
  const geometry::ControlPointSet& points = part->points();
  check_truth_fits(config, *part, *truth);  // before the first output
  if (!resume_from) {
    // Written whole or not at all: a cut config.yaml would resume as
    // another config (its missing keys at their defaults).
    {
      std::ofstream c(dir / "config.yaml.tmp");
      c << "# fieldsense " << version() << " (" << git_commit() << "): the fully resolved config of this run\n" << to_yaml(config);
      c.flush();
      if (!c) {
        const int e = errno;
        c.close();
        std::error_code ec;
        fs::remove(dir / "config.yaml.tmp", ec);
        throw IoError((dir / "config.yaml").string() + ": write failed (" + std::strerror(e) + "; a full disk or a file-size limit?)");
      }
    }
    fs::rename(dir / "config.yaml.tmp", dir / "config.yaml");
  }
  // The belief: the state (sparse or dense) and the model's estimated
  // parameters beside it (none unless their *_std keys are set).
  const std::vector<model::ModelParameter> params = model.parameters();
  const auto np = static_cast<Eigen::Index>(params.size());
  Eigen::VectorXd theta0(np);
  Eigen::MatrixXd P_theta0 = Eigen::MatrixXd::Zero(np, np);
  for (Eigen::Index k = 0; k < np; ++k)
    theta0[k] = params[static_cast<size_t>(k)].prior_mean, P_theta0(k, k) = std::pow(params[static_cast<size_t>(k)].prior_std, 2);
  std::unique_ptr<filter::Filter> state_filter;
  if (config.filter_kind == "dense") state_filter = std::make_unique<filter::DenseKalmanFilter>();
  else state_filter = std::make_unique<filter::InformationFilter>(config.filter);
  const auto belief = std::make_unique<filter::ParameterFilter>(std::move(state_filter), theta0, P_theta0);
  const bool dense = config.filter_kind == "dense";
  filter::NoiseAdaptation adaptation(config.adaptation);
  // Each noise component's W summed per point since the last capture: the
  // component that dominates a measured point's prior is the one whose
  // scale its innovation informs.
  Eigen::MatrixXd noise_since = Eigen::MatrixXd::Zero(part->points().size(), adaptation.components());
  const double dt = config.model.dt;
  const double t_end = config.run.end_time > 0 ? std::min(config.run.end_time, part->end_time()) : part->end_time();
  // The initialization period (AM: until the first `active_layers` layers are laid).
  const double init_end = part->init_end();
  const std::unique_ptr<planning::Policy> policy = planning::make_policy(config.run.policy, config.planning);

  // Robot B and its camera.
  robot::EmulatedUrOptions ro;
  ro.model = config.robot.model;
  ro.X_WBase = Eigen::Isometry3d::Identity();
  ro.X_WBase.translation() << config.robot.base[0], config.robot.base[1], config.robot.base[2];
  ro.X_WBase.linear() = Eigen::AngleAxisd(config.robot.base_yaw_deg * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  ro.X_FlangeCamera = Eigen::Isometry3d::Identity();
  ro.X_FlangeCamera.translation() << 0, 0, config.robot.camera_offset;
  ro.limits.joint_speed = config.robot.joint_speed;
  ro.limits.joint_accel = config.robot.joint_accel;
  const Eigen::AlignedBox3d cell_box(part->cell().min() - Eigen::Vector3d::Constant(config.robot.keep_out_margin),
                                     part->cell().max() + Eigen::Vector3d::Constant(config.robot.keep_out_margin));
  ro.keep_out = {cell_box};
  robot::EmulatedUr ur(ro);
  camera::IrCameraOptions co;
  co.netd = config.camera.netd;
  co.offset_band = config.camera.offset_band;
  co.range_min = config.camera.range_min;
  co.range_max = config.camera.range_max;
  co.seed = static_cast<unsigned>(config.run.seed);
  double scene_time = -1;
  std::shared_ptr<const sensing::RaycastScene> scene;
  const auto scene_at = [&](double t) {
    const double tg = part->geometry_time(t);
    if (tg != scene_time || !scene) {
      std::vector<geometry::TriangleMesh> occluders;
      for (const auto& b : part->occluders(tg)) occluders.push_back(box_mesh(b));
      scene = std::make_shared<const sensing::RaycastScene>(part->surface(tg), occluders);
      scene_time = tg;
    }
    return scene;
  };
  camera::EmulatedIrCamera cam(co, truth, scene_at, [&] { return ur.camera_pose(ur.joints()); });
  sensing::RaycastOptions vis;
  vis.max_incidence_deg = config.sensing.max_incidence_deg;
  vis.surface_tolerance = config.sensing.surface_tolerance;
  vis.noise.sigma = config.sensing.sigma;
  std::mt19937_64 rng(static_cast<uint64_t>(config.run.seed) * 7919u + 1);

  // Outputs (resuming: cut back to the checkpoint, then appended to).
  RunOutputs outputs(dir, points.p_WP, params, resume_from ? &*resume_from : nullptr);
  long metrics_rows = 0;

  // Metrics of the current belief against the truth.
  struct Err {
    double max_ext = NAN, mean_ext = NAN, max_int = NAN, mean_int = NAN, mean_var = NAN;
    int present = 0;  // points of the state that exist at that time
  };
  double sums[5] = {0, 0, 0, 0, 0};
  long sum_rows = 0;
  // The state's point ids as of the belief's time: a copy, so that the
  // model may compute the next step meanwhile (step_to).
  std::vector<int> state_ids = model.active();
  const auto active_positions = [&] {
    const auto& ids = state_ids;
    Eigen::Matrix<double, Eigen::Dynamic, 3> P(static_cast<Eigen::Index>(ids.size()), 3);
    for (size_t k = 0; k < ids.size(); ++k) P.row(static_cast<Eigen::Index>(k)) = points.p_WP.row(ids[k]);
    return P;
  };
  Err last_err;  // the last logged row's errors, for the progress line
  // One row of metrics.csv: computed from a snapshot of the belief (any
  // thread), then committed in order (the calling thread).
  struct Row {
    Err e;
    bool counts = false;  // after initialization, with both kinds of points: into the time averages
    ErrorBudget budget;   // this row's points, by class
    std::string line;
  };
  // When each point was last measured (−inf: never), and the latest capture.
  std::vector<double> last_measured(static_cast<size_t>(points.size()), -std::numeric_limits<double>::infinity());
  double last_capture = -std::numeric_limits<double>::infinity();
  ErrorBudget budget;  // the rows after initialization
  const auto compute_row = [&](const auto& b, const std::vector<int>& ids, const Eigen::VectorXd& T_at, double t,
                               bool measured, bool with_nees, const std::vector<double>& measured_at, double capture_at) {
    const int n = static_cast<int>(ids.size());
    Row row;
    Err& e = row.e;
    double nees = NAN;
    int& n_present = e.present;
    int n_truth = 0;
    if (n > 0) {
      Eigen::VectorXd T = T_at;
      const Eigen::VectorXd var = b.marginal_variances();
      const Eigen::VectorXd& x = b.mean();
      double se = 0, si = 0, me = 0, mi = 0, var_sum = 0;
      int ne = 0, ni = 0;
      for (int k = 0; k < n; ++k) {
        if (!part->present(ids[static_cast<size_t>(k)], t)) {
          // Held in the state before it is laid: uncorrelated with the
          // rest, so with its "truth" at the mean the NEES is the present
          // points' own.
          T[k] = x[k];
          continue;
        }
        ++n_present;
        var_sum += var[k];
        if (!std::isfinite(T[k])) continue;  // no truth here: the NEES marginalizes it out
        ++n_truth;
        const double err = std::abs(x[k] - T[k]);
        const bool ext = part->exterior(ids[static_cast<size_t>(k)], t);
        if (ext) se += err, me = std::max(me, err), ++ne;
        else si += err, mi = std::max(mi, err), ++ni;
        row.budget.add(ErrorBudget::age_of(t, measured_at[static_cast<size_t>(k)], capture_at), ext, x[k] - T[k], var[k]);
      }
      if (ne) e.max_ext = me, e.mean_ext = se / ne;
      if (ni) e.max_int = mi, e.mean_int = si / ni;
      if (n_present) e.mean_var = var_sum / n_present;
      if (with_nees && n_truth > 0) nees = b.nees(T);
      row.counts = t > init_end && ne && ni;
      row.budget.rows = 1;
    }
    char buf[300];
    std::snprintf(buf, sizeof buf, "%.4f,%d,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%d,%d\n", t, n_present, e.max_ext, e.mean_ext, e.max_int, e.mean_int,
                  e.mean_var, nees, n_truth, measured ? 1 : 0);
    row.line = buf;
    return row;
  };
  const auto commit_row = [&](const Row& row) {
    last_err = row.e;
    if (row.counts) {
      const Err& e = row.e;
      sums[0] += e.mean_ext, sums[1] += e.mean_int, sums[2] += e.max_ext, sums[3] += e.max_int, sums[4] += e.mean_var;
      ++sum_rows;
      budget += row.budget;
    }
    outputs.metrics_row(row.line);
    ++metrics_rows;
  };
  // A step's row computed on a second thread while the filter predicts the
  // next step (`overlap`, with RunControl::pipeline): the snapshot shares
  // the belief's covariance on its chordal pattern, and the completion's
  // factor, which only the row's NEES needs, is computed there. The truth
  // is read here (the tables' HDF5 stays on this thread).
  std::future<Row> pending_row;
  const auto flush_row = [&] {
    if (pending_row.valid()) commit_row(pending_row.get());
  };
  // A run that fails after a step still writes that step's row.
  struct RowGuard {
    const decltype(flush_row)& flush;
    ~RowGuard() {
      try {
        flush();
      } catch (...) {  // the row's own failure: the run's error is already on its way
      }
    }
  } row_guard{flush_row};
  const auto log_row = [&](double t, bool measured, bool with_nees, bool overlap = false) {
    flush_row();
    const std::vector<int>& ids = state_ids;
    const Eigen::VectorXd T = ids.empty() ? Eigen::VectorXd() : truth->temperatures(active_positions(), t);
    std::vector<double> measured_at(ids.size());
    for (size_t k = 0; k < ids.size(); ++k) measured_at[k] = last_measured[static_cast<size_t>(ids[k])];
    if (overlap) {
      pending_row = std::async(std::launch::async, [&compute_row, snap = belief->snapshot(), ids, T, t, measured, with_nees,
                                                    measured_at = std::move(measured_at), capture_at = last_capture] {
        return compute_row(*snap, ids, T, t, measured, with_nees, measured_at, capture_at);
      });
    } else {
      commit_row(compute_row(*belief, ids, T, t, measured, with_nees, measured_at, last_capture));
    }
  };

  double t = 0;
  long steps = 0, captures = 0;
  double t_start = 0, wall_before = 0;  // resumed: where this session started, wall time spent before
  const auto wall_elapsed = [&] { return wall_before + std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count(); };
  bool stop = false;                    // control.until reached
  double max_lateness = 0;
  SpMat last_M;            // the last step's linearization, for the prediction to the arrival time
  Eigen::VectorXd last_W;
  double horizon = config.robot.settle_time;  // expected travel + settle of the next move
  double last_progress = -1e9;
  // The model's step (the mean by CVODE, M and W) depends on the belief
  // only through the mean, which the prediction sets to the step's own
  // mean: so the next step is computed on a second thread while the
  // filter predicts and the row is logged — when the next step is sure to
  // be taken (no capture, end or stop before it), since the model's state
  // moves with it. The numbers are those of the serial order.
  const auto step_to = [&](double target) {
    std::future<model::ModelStep> ahead;
    const auto will_step = [&](double t0) {
      return t0 + dt <= target + 1e-9 && t0 + dt <= t_end + 1e-9 && !(control.until > 0 && t0 + 1e-9 >= control.until) &&
             stop_requested() == 0;
    };
    if (np > 0) model.set_parameters(belief->parameters());  // they change only at captures
    while (t + dt <= target + 1e-9 && t + dt <= t_end + 1e-9) {
      const model::ModelStep s = ahead.valid() ? ahead.get() : model.step(t, t + dt, belief->mean());
      state_ids = model.active();
      if (control.pipeline && will_step(t + dt)) {
        ahead = std::async(std::launch::async, [&model, mean = s.mean, t1 = t + dt, dt] { return model.step(t1, t1 + dt, mean); });
      }
      apply_step(*belief, s, &adaptation);
      last_M = s.M, last_W = step_noise(s, &adaptation);
      if (s.W_components.cols() == noise_since.cols())
        for (size_t k = 0; k < state_ids.size(); ++k)
          for (int j = 0; j < adaptation.components(); ++j)
            noise_since(state_ids[k], j) += adaptation.scale(j) * s.W_components(static_cast<Eigen::Index>(k), j);
      t += dt;
      ++steps;
      if (pacing.realtime_rate > 0) {
        // Hardware in the loop: virtual time t must not run ahead of the wall clock.
        const auto due = wall0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                     std::chrono::duration<double>((t - t_start) / pacing.realtime_rate));
        const auto now = std::chrono::steady_clock::now();
        if (now < due) std::this_thread::sleep_until(due);
        else max_lateness = std::max(max_lateness, std::chrono::duration<double>(now - due).count());
      }
      log_row(t, false, !dense, control.pipeline && belief->size() >= control.overlap_rows_from);
      if (progress && t - last_progress >= 5) {
        flush_row();  // the line shows this step's errors
        last_progress = t;
        // Simulated vs wall time, the ETA at the rate so far, the current errors.
        const double wall = wall_elapsed();
        const double rate = t / std::max(1e-9, wall);
        char buf[240];
        std::snprintf(buf, sizeof buf, "t = %.1f / %.1f s (wall %.0f s, %.2f× real time, ETA %.0f s), %d points, %ld captures, mean error %.1f K ext / %.1f K int",
                      t, t_end, wall, rate, (t_end - t) / std::max(1e-9, rate), last_err.present, captures,
                      last_err.mean_ext, last_err.mean_int);
        progress(t, t_end, buf);
      }
      if ((control.until > 0 && t + 1e-9 >= control.until) || stop_requested() != 0) {
        flush_row();
        stop = true;
        return;
      }
    }
  };

  const planning::ReachabilityFn reach = [&](const Eigen::Isometry3d& X_WC) -> std::optional<double> {
    const robot::MoveResult m = ur.plan_camera(X_WC);
    if (!m.ok) return std::nullopt;
    return m.duration;
  };
  std::optional<Eigen::Isometry3d> current_view;  // where the camera looked last: "stay and look again" is a candidate
  double waited = 0;  // virtual time since the last capture spent without a reachable view
  const auto wait = [&](double seconds) {
    const double t_before = t;
    step_to(t + seconds);
    waited += t - t_before;
  };
  if (resume_from) {
    const RunCheckpoint& c = *resume_from;
    t = t_start = c.t;
    steps = c.steps, captures = c.captures, metrics_rows = c.metrics_rows;
    if (!c.budget.empty()) {
      budget = ErrorBudget::unflatten(c.budget);
      if (c.last_measured.size() != last_measured.size())
        throw InputError(directory + "/checkpoint.h5: last_measured has " + std::to_string(c.last_measured.size()) + " entries for " +
                         std::to_string(last_measured.size()) + " points");
      last_measured = c.last_measured, last_capture = c.last_capture;
    }
    std::copy(c.sums.begin(), c.sums.end(), sums);
    sum_rows = c.sum_rows, max_lateness = c.max_lateness, horizon = c.horizon, wall_before = c.wall_seconds;
    last_M = c.last_M, last_W = c.last_W;
    try {  // the state's own checks: a checkpoint that reads but holds no valid state is named
      model.restore(c.model);
      state_ids = model.active();
      belief->restore(c.filter);
      if (np > 0) model.set_parameters(c.filter.parameters);
      adaptation.restore(c.noise);
    } catch (const Error& e) {
      throw InputError(directory + "/checkpoint.h5: holds no valid state (" + e.what() + "); a damaged checkpoint: the run can only start over");
    }
    cam.set_noise_state(c.camera_noise);
    std::istringstream(c.policy_rng) >> rng;
    ur.set_joints(c.joints);
    policy->restore(c.policy_state);
    if (c.current_view) current_view = Eigen::Isometry3d(*c.current_view);
    last_progress = t;
  }
  // A checkpoint after every `run.checkpoint_every` captures with measurements
  // (after one, CVODE restarts from the updated mean, so the resumed run
  // computes what the uninterrupted one does).
  long since_checkpoint = 0;
  double checkpoint_t = resume_from ? resume_from->t : 0.0;  // where a resume would continue from
  const auto checkpoint = [&] {
    flush_row();
    checkpoint_t = t;
    RunCheckpoint c;
    c.t = t, c.steps = steps, c.captures = captures, c.metrics_rows = metrics_rows;
    c.budget = budget.flatten(), c.last_measured = last_measured, c.last_capture = last_capture;
    std::copy(sums, sums + 5, c.sums.begin());
    c.sum_rows = sum_rows, c.max_lateness = max_lateness, c.horizon = horizon;
    c.wall_seconds = wall_elapsed();
    c.last_M = last_M, c.last_W = last_W;
    c.capture_times = outputs.capture_times();
    c.model = model.checkpoint();
    c.config_hash = hex_hash(to_yaml(config));
    c.filter = belief->checkpoint();
    c.noise = adaptation.state();
    c.camera_noise = cam.noise_state();
    std::ostringstream r;
    r << rng;
    c.policy_rng = r.str();
    c.joints = ur.joints();
    c.policy_state = policy->state();
    if (current_view) c.current_view = current_view->matrix();
    write_run_checkpoint((dir / "checkpoint.h5").string(), c);
  };
  while (!stop && t + dt <= t_end + 1e-9) {
    const auto& ids = model.active();
    const int n = static_cast<int>(ids.size());
    if (n == 0) {
      wait(dt);
      continue;
    }
    // The state's geometry at t: positions, and normals of the exposed points.
    const Eigen::Matrix<double, Eigen::Dynamic, 3> P = active_positions();
    geometry::Vertices Pv = P, N = geometry::Vertices::Zero(n, 3);
    std::vector<int> eligible, present;
    for (int k = 0; k < n; ++k) {
      const int id = ids[static_cast<size_t>(k)];
      if (!part->present(id, t)) continue;
      present.push_back(k);
      if (!part->exterior(id, t)) continue;
      eligible.push_back(k);
      N.row(k) = part->normal(id, t);
    }
    if (present.empty()) {
      wait(dt);
      continue;
    }
    const Eigen::Vector3d center = P(present, Eigen::all).colwise().mean().transpose();
    std::vector<Eigen::AlignedBox3d> keep_out = {cell_box};
    for (const auto& b : part->occluders(t)) keep_out.push_back(b);
    ur.set_keep_out(keep_out);
    const auto observe = [&](const Eigen::Isometry3d& X_WC) {
      if (config.sensing.visibility == "paper") {
        const std::vector<int> sub = sensing::paper_visibility(Pv, sensing::paper_from_optical(X_WC), config.sensing.gbar);
        std::vector<int> ext;
        for (int k : sub)
          if (N.row(k).norm() > 0) ext.push_back(k);
        return sensing::with_variances(ext, Pv, N, X_WC.translation(), vis.noise);
      }
      return sensing::raycast_visibility(*scene_at(t), Pv, N, X_WC, cam.intrinsics(), vis);
    };
    // The belief the views are scored on: predicted to the expected arrival.
    std::unique_ptr<filter::Filter> predicted;
    const filter::Filter* planned = belief.get();
    if (config.planning.predict_to_arrival && horizon > 0 && last_M.rows() == n && last_W.size() == n) {
      predicted = planning::predict_to_arrival(*belief, last_M, last_W, dt, horizon);
      planned = predicted.get();
    }
    // The choice.
    planning::PlanningProblem problem;
    problem.belief = planned;
    problem.positions = &Pv;
    problem.eligible = eligible;
    problem.center = center;
    problem.current_view = current_view;
    problem.reach = reach;
    problem.observe = observe;
    problem.settle_time = config.robot.settle_time;
    problem.rng = &rng;
    const std::optional<planning::ViewChoice> choice = policy->choose(problem);
    if (!choice) {
      wait(1.0);  // nothing reachable now: wait and look again
      continue;
    }
    const planning::CandidateView view = choice->view;
    double predicted_ig = choice->predicted_gain;
    const robot::MoveResult move = ur.move_camera(view.X_WC);
    if (!move.ok) {
      wait(1.0);
      continue;
    }
    horizon = move.duration + config.robot.settle_time;
    current_view = view.X_WC;
    // Travel and settle while the deposition and the filter go on; the
    // capture is at the first filter step after arrival + settle.
    const double capture_time = t + std::ceil((move.duration + config.robot.settle_time) / dt - 1e-9) * dt;
    step_to(capture_time);
    if (stop || t + 1e-9 < capture_time || t + 1e-9 >= t_end) break;  // the run ends before the camera is there
    // Capture, measure, update.
    const camera::ThermalFrame frame = cam.capture(t);
    const auto& ids2 = model.active();
    const int n2 = static_cast<int>(ids2.size());
    Pv = active_positions();
    N = geometry::Vertices::Zero(n2, 3);
    for (int k = 0; k < n2; ++k) {
      const int id = ids2[static_cast<size_t>(k)];
      if (!part->exterior(id, t)) continue;
      N.row(k) = part->normal(id, t);
    }
    const sensing::Observation seen = observe(frame.X_WC);
    const camera::Measurement meas = camera::assemble_measurement(frame, cam.intrinsics(), Pv, seen, co);
    if (std::isnan(predicted_ig) && !seen.indices.empty()) predicted_ig = planning::information_gains(*belief, {seen})[0];
    const SpMat C = sensing::observation_matrix(meas.indices, n2);
    // The measurement variance: the sensor's and the learned rest. The
    // innovation before the update gives the NIS (consistency without the
    // truth) and the adaptation's step.
    const Eigen::VectorXd V = meas.variance.array() + adaptation.measurement_variance();
    // What the emulation alone can tell: the measurement's error against
    // the truth at the control points it is mapped to (the surface a pixel
    // sees is not the point's temperature).
    double meas_err_mean = NAN, meas_err_rms = NAN;
    if (!meas.indices.empty()) {
      const Eigen::VectorXd Tm = truth->temperatures(Pv(meas.indices, Eigen::all), t);
      double s1 = 0, s2 = 0;
      int cnt = 0;
      for (Eigen::Index r = 0; r < Tm.size(); ++r)
        if (std::isfinite(Tm[r])) s1 += meas.z[r] - Tm[r], s2 += std::pow(meas.z[r] - Tm[r], 2), ++cnt;
      if (cnt) meas_err_mean = s1 / cnt, meas_err_rms = std::sqrt(s2 / cnt);
    }
    // The innovation with the nominal variances gives the NIS; with
    // model.robust_dof the update and the noise scales use per-measurement
    // variances (a pixel far off what the belief and the sensor expect gets
    // a larger one).
    filter::Innovation innov;
    Eigen::VectorXd V_used = V;
    if (!meas.indices.empty()) {
      innov = filter::innovation(*belief, C, V, meas.z);
      filter::Innovation robust = innov;
      if (config.adaptation.robust_dof > 0) robust.V = V_used = filter::robust_measurement_variances(innov, config.adaptation.robust_dof);
      std::vector<int> group(meas.indices.size(), 0);
      for (size_t r = 0; r < meas.indices.size(); ++r) noise_since.row(ids2[static_cast<size_t>(meas.indices[r])]).maxCoeff(&group[r]);
      adaptation.observe(robust, group);
      noise_since.setZero();
    }
    belief->update(C, V_used, meas.z);
    if (!meas.indices.empty()) {
      last_capture = t;
      for (int k : meas.indices) last_measured[static_cast<size_t>(ids2[static_cast<size_t>(k)])] = t;
    }
    if (innov.dof()) adaptation.observe_update(innov, meas.z - C * belief->mean());
    ++captures;
    log_row(t, true, true);
    ViewRecord rec;
    rec.capture = captures, rec.t = t, rec.policy = config.run.policy;
    rec.position = frame.X_WC.translation(), rec.rotation_vector = robot::rotation_vector(frame.X_WC.linear());
    rec.joints = ur.joints();
    rec.travel_time = move.duration, rec.waited = waited, rec.predicted_gain = predicted_ig;
    rec.points_observed = seen.indices.size(), rec.points_measured = meas.indices.size(), rec.points_saturated = meas.saturated;
    rec.nis = innov.dof() ? innov.nis : NAN, rec.nis_dof = innov.dof();
    rec.innovation_mean = innov.dof() ? innov.nu.mean() : NAN;
    rec.innovation_rms = innov.dof() ? std::sqrt(innov.nu.squaredNorm() / innov.dof()) : NAN;
    rec.predicted_rms = innov.dof() ? std::sqrt((innov.D.diagonal() + innov.V).mean()) : NAN;
    rec.noise_scale = adaptation.scale(0), rec.torch_noise_scale = adaptation.scale(1);
    rec.measurement_variance = adaptation.measurement_variance();
    rec.measurement_error_mean = meas_err_mean, rec.measurement_error_rms = meas_err_rms;
    outputs.view_row(rec);
    outputs.parameters_row(captures, t, belief->parameters(), belief->parameter_covariance());
    waited = 0;
    // belief.h5 and the VTK series, over every control point.
    const int Np = points.size();
    CaptureBelief cb;
    cb.t = t;
    cb.mean.assign(static_cast<size_t>(Np), NAN), cb.sd.assign(static_cast<size_t>(Np), NAN), cb.truth.assign(static_cast<size_t>(Np), NAN);
    const Eigen::VectorXd var = belief->marginal_variances();
    const Eigen::VectorXd T = truth->temperatures(Pv, t);
    for (int k = 0; k < n2; ++k) {
      const int id = ids2[static_cast<size_t>(k)];
      if (!part->present(id, t)) continue;  // in the state, not laid yet: NaN like a point outside it
      const auto i = static_cast<size_t>(id);
      cb.mean[i] = belief->mean()[k], cb.sd[i] = std::sqrt(var[k]), cb.truth[i] = T[k];
    }
    outputs.belief(captures, cb, part->surface(t), frame.X_WC, cam.intrinsics(), config.planning.standoff * 1.2);
    if (!meas.indices.empty() && config.run.checkpoint_every > 0 && ++since_checkpoint >= config.run.checkpoint_every) {
      checkpoint();
      since_checkpoint = 0;
    }
  }
  flush_row();
  RunSummary s;
  s.simulated_seconds = t;
  s.wall_seconds = wall_elapsed();
  s.steps = steps;
  s.captures = captures;
  s.init_end_time = init_end;
  s.directory = directory;
  if (stop) {  // as if killed: no summary.json, resumable from the last checkpoint
    s.complete = false;
    s.stop_signal = stop_requested();
    s.checkpoint_time = checkpoint_t;
    return s;
  }
  if (sum_rows > 0) {
    s.mean_abs_err_ext = sums[0] / sum_rows, s.mean_abs_err_int = sums[1] / sum_rows, s.max_abs_err_ext = sums[2] / sum_rows;
    s.max_abs_err_int = sums[3] / sum_rows, s.mean_var = sums[4] / sum_rows;
  } else {
    s.mean_abs_err_ext = s.mean_abs_err_int = s.max_abs_err_ext = s.max_abs_err_int = s.mean_var = NAN;
  }
  s.max_lateness = max_lateness;
  nlohmann::json j;
  j["fieldsense_version"] = version();
  j["git_commit"] = git_commit();
  j["scenario"] = config.name;
  j["policy"] = config.run.policy;
  j["filter"] = config.filter_kind;
  j["simulated_s"] = s.simulated_seconds;
  j["wall_s"] = s.wall_seconds;
  j["real_time_factor"] = s.simulated_seconds / std::max(1e-9, s.wall_seconds);
  j["paced_rate"] = pacing.realtime_rate;
  if (pacing.realtime_rate > 0) j["max_lateness_s"] = max_lateness;
  j["steps"] = s.steps;
  j["captures"] = s.captures;
  j["initialization_end_s"] = init_end;
  const auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  j["after_initialization"] = {{"mean_abs_err_ext_K", num(s.mean_abs_err_ext)}, {"mean_abs_err_int_K", num(s.mean_abs_err_int)},
                               {"max_abs_err_ext_K", num(s.max_abs_err_ext)},   {"max_abs_err_int_K", num(s.max_abs_err_int)},
                               {"mean_var_K2", num(s.mean_var)},               {"rows", sum_rows},
                               {"seconds", std::max(0.0, s.simulated_seconds - init_end)},
                               {"note", short_run_note(init_end, s.simulated_seconds)}};
  // Consistency and the error budget, after initialization.
  outputs.close_tables();
  const RunConsistency& rc = s.consistency = run_consistency(directory, init_end);
  j["consistency"] = {{"nees_per_dof", num(rc.nees_per_dof)},
                      {"nees_per_dof_median", num(rc.nees_per_dof_median)},
                      {"nees_rows", rc.nees_rows},
                      {"nees_outside_band", num(rc.nees_outside)},
                      {"nis_per_dof", num(rc.nis_per_dof)},
                      {"nis_per_dof_median", num(rc.nis_per_dof_median)},
                      {"nis_band_95", {num(rc.nis_band_low), num(rc.nis_band_high)}},
                      {"nis_captures", rc.nis_captures},
                      {"nis_outside_band", num(rc.nis_outside)},
                      {"innovation_mean_K", num(rc.innovation_mean)},
                      {"noise_scale", num(rc.noise_scale)},
                      {"torch_noise_scale", num(rc.torch_noise_scale)},
                      {"measurement_variance_K2", num(rc.measurement_variance)},
                      {"warning", consistency_warning(rc)}};
  nlohmann::json eb = nlohmann::json::array();
  double total_points = 0;
  for (const auto& row : budget.cells)
    for (const auto& c : row) total_points += c.points;
  for (int a = 0; a < ErrorBudget::kAges; ++a)
    for (int e = 1; e >= 0; --e) {
      const ErrorBudget::Cell& c = budget.cells[static_cast<size_t>(a)][static_cast<size_t>(e)];
      if (!(c.points > 0)) continue;
      eb.push_back({{"last_measured", ErrorBudget::age_name(a)},
                    {"points", e ? "exterior" : "interior"},
                    {"share", c.points / total_points},
                    {"mean_abs_err_K", c.abs_err / c.points},
                    {"mean_err_K", c.err / c.points},
                    {"mean_z2", c.z2 / c.points},
                    {"share_of_abs_err", 0.0}});
    }
  double total_abs = 0;
  for (const auto& row : budget.cells)
    for (const auto& c : row) total_abs += c.abs_err;
  for (auto& cell : eb)
    cell["share_of_abs_err"] = total_abs > 0 ? cell["mean_abs_err_K"].get<double>() * cell["share"].get<double>() * total_points / total_abs : 0.0;
  j["error_budget"] = eb;
  if (np > 0) {
    nlohmann::json pj = nlohmann::json::array();
    for (Eigen::Index k = 0; k < np; ++k)
      pj.push_back({{"name", params[static_cast<size_t>(k)].name},
                    {"unit", params[static_cast<size_t>(k)].unit},
                    {"prior_mean", params[static_cast<size_t>(k)].prior_mean},
                    {"prior_std", params[static_cast<size_t>(k)].prior_std},
                    {"estimate", belief->parameters()[k]},
                    {"std", std::sqrt(belief->parameter_covariance()(k, k))}});
    j["parameters"] = pj;
  }
  outputs.summary(j.dump(2) + "\n");
  fs::remove(dir / "checkpoint.h5");  // complete: nothing to resume
  write_report(directory);
  return s;
}

NoiseCalibration calibrate_noise(const ScenarioConfig& config, const process::GroundTruth& truth) {
  if (config.part_kind != "am")
    throw InputError("calibrate: part.kind = " + config.part_kind + " is not supported (the calibration follows the AM part's deposition)");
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
