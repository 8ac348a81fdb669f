// fieldsense run: the active-perception loop (paper Algorithm 1). The
// deposition and the filter go on step by step (predict, and a metrics row
// against the truth); between steps the loop plans the next view on the
// belief predicted to the camera's arrival, moves Robot B there while the
// filter keeps predicting, captures an IR frame, maps it to the control
// points and updates the belief.
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <future>
#include <limits>
#include <optional>
#include <random>
#include <sstream>
#include <thread>

#include "fieldsense/error.h"
#include "fieldsense/estimator.h"
#include "fieldsense/filter/innovation.h"
#include "fieldsense/filter/noise_adaptation.h"
#include "fieldsense/filter/parameter_filter.h"
#include "fieldsense/geometry/point_index.h"
#include "fieldsense/planning/planner.h"
#include "fieldsense/planning/policy.h"
#include "fieldsense/runner/camera/thermal_camera.h"
#include "fieldsense/runner/experiment/experiment.h"
#include "fieldsense/runner/experiment/run_statistics.h"
#include "fieldsense/runner/experiment/stop_request.h"
#include "fieldsense/runner/robot/robot_driver.h"
#include "fieldsense/sensing/visibility.h"
#include "fieldsense/version.h"
#include "experiment/run_checkpoint.h"
#include "experiment/run_directory.h"
#include "experiment/run_outputs.h"
#include "experiment/scenario_part.h"

namespace fieldsense::runner {
namespace fs = std::filesystem;
using SpMat = Eigen::SparseMatrix<double>;

namespace {

// One run per directory, and a new run does not overwrite an old one
// unless asked: checked under the run's lock, before any file is touched.
// The checkpoint to resume from, if any.
std::optional<RunState> prepare_directory(const std::string& directory, const ScenarioConfig& config, const RunControl& control) {
  const fs::path dir(directory);
  check_run_directory(directory, control.resume, control.overwrite, true);
  if (!control.resume && control.overwrite) remove_run_files(directory);
  std::optional<RunState> resume_from;
  if (control.resume) {
    if (!fs::is_directory(dir)) throw InputError(directory + ": no such run directory to resume");
    if (fs::exists(dir / "summary.json")) throw InputError(directory + ": the run is complete (summary.json exists); nothing to resume");
    if (fs::exists(dir / "checkpoint.h5")) resume_from = read_run_checkpoint((dir / "checkpoint.h5").string());
    if (resume_from && resume_from->filter.kind != enum_name(kFilterKindNames, config.filter_kind))  // before any output is touched
      throw InputError(directory + "/checkpoint.h5: filter " + resume_from->filter.kind + ", the config says " +
                       enum_name(kFilterKindNames, config.filter_kind));
    if (resume_from && !resume_from->config_hash.empty() && resume_from->config_hash != hex_hash(to_yaml(config)))
      throw InputError(directory + "/config.yaml: changed since the checkpoint was written (the run so far ran under another config); "
                       "restore it to resume, or start a new run");
  }
  fs::create_directories(directory);
  return resume_from;
}

// config.yaml, written whole or not at all: a cut one would resume as
// another config (its missing keys at their defaults).
void write_config(const fs::path& dir, const ScenarioConfig& config) {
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
std::unique_ptr<filter::ParameterFilter> make_belief(const ScenarioConfig& config, const std::vector<model::ModelParameter>& params) {
  const auto np = static_cast<Eigen::Index>(params.size());
  Eigen::VectorXd theta0(np);
  Eigen::MatrixXd P_theta0 = Eigen::MatrixXd::Zero(np, np);
  for (Eigen::Index k = 0; k < np; ++k)
    theta0[k] = params[static_cast<size_t>(k)].prior_mean, P_theta0(k, k) = std::pow(params[static_cast<size_t>(k)].prior_std, 2);
  return std::make_unique<filter::ParameterFilter>(make_state_filter(config), theta0, P_theta0);
}

// What summary.json holds beyond the RunSummary.
struct RunSummaryInputs {
  const ScenarioConfig* config = nullptr;
  double paced_rate = 0;
  long after_init_rows = 0;
  const ErrorBudget* budget = nullptr;
  const std::vector<model::ModelParameter>* parameters = nullptr;
  Eigen::VectorXd estimates;
  Eigen::MatrixXd estimate_covariance;
};

// summary.json (docs/outputs.md).
nlohmann::json summary_json(const RunSummary& s, const RunSummaryInputs& in) {
  nlohmann::json j;
  j["fieldsense_version"] = version();
  j["git_commit"] = git_commit();
  j["scenario"] = in.config->name;
  j["policy"] = in.config->run.policy;
  j["filter"] = enum_name(kFilterKindNames, in.config->filter_kind);
  j["simulated_s"] = s.simulated_seconds;
  j["wall_s"] = s.wall_seconds;
  j["real_time_factor"] = s.simulated_seconds / std::max(1e-9, s.wall_seconds);
  j["paced_rate"] = in.paced_rate;
  if (in.paced_rate > 0) j["max_lateness_s"] = s.max_lateness;
  j["steps"] = s.steps;
  j["captures"] = s.captures;
  j["initialization_end_s"] = s.init_end_time;
  const auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  j["after_initialization"] = {{"mean_abs_err_ext_K", num(s.mean_abs_err_ext)}, {"mean_abs_err_int_K", num(s.mean_abs_err_int)},
                               {"max_abs_err_ext_K", num(s.max_abs_err_ext)},   {"max_abs_err_int_K", num(s.max_abs_err_int)},
                               {"mean_var_K2", num(s.mean_var)},               {"rows", in.after_init_rows},
                               {"seconds", std::max(0.0, s.simulated_seconds - s.init_end_time)},
                               {"note", short_run_note(s.init_end_time, s.simulated_seconds)}};
  // Consistency and the error budget, after initialization.
  const RunConsistency& rc = s.consistency;
  j["consistency"] = {{"nees_per_dof", num(rc.nees_per_dof)},
                      {"nees_per_dof_median", num(rc.nees_per_dof_median)},
                      {"nees_rows", rc.nees_rows},
                      {"nees_outside_band", num(rc.nees_outside)},
                      {"nis_per_dof", num(rc.nis_per_dof)},
                      {"nis_per_dof_median", num(rc.nis_per_dof_median)},
                      {"nis_band_95", {num(rc.nis_band_low), num(rc.nis_band_high)}},
                      {"nis_captures", rc.nis_captures},
                      {"nis_outside_band", num(rc.nis_outside)},
                      {"nis_gated_per_dof", num(rc.nis_gated_per_dof)},
                      {"readings_beyond_gate", num(rc.beyond_gate)},
                      {"innovation_mean_K", num(rc.innovation_mean)},
                      {"noise_scale", num(rc.noise_scale)},
                      {"torch_noise_scale", num(rc.torch_noise_scale)},
                      {"measurement_variance_K2", num(rc.measurement_variance)},
                      {"warning", consistency_warning(rc)}};
  nlohmann::json eb = nlohmann::json::array();
  double total_points = 0;
  for (const auto& row : in.budget->cells)
    for (const auto& c : row) total_points += c.points;
  for (int a = 0; a < ErrorBudget::kAges; ++a)
    for (int e = 1; e >= 0; --e) {
      const ErrorBudget::Cell& c = in.budget->cells[static_cast<size_t>(a)][static_cast<size_t>(e)];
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
  for (const auto& row : in.budget->cells)
    for (const auto& c : row) total_abs += c.abs_err;
  for (auto& cell : eb)
    cell["share_of_abs_err"] = total_abs > 0 ? cell["mean_abs_err_K"].get<double>() * cell["share"].get<double>() * total_points / total_abs : 0.0;
  j["error_budget"] = eb;
  if (!in.parameters->empty()) {
    nlohmann::json pj = nlohmann::json::array();
    for (Eigen::Index k = 0; k < static_cast<Eigen::Index>(in.parameters->size()); ++k)
      pj.push_back({{"name", (*in.parameters)[static_cast<size_t>(k)].name},
                    {"unit", (*in.parameters)[static_cast<size_t>(k)].unit},
                    {"prior_mean", (*in.parameters)[static_cast<size_t>(k)].prior_mean},
                    {"prior_std", (*in.parameters)[static_cast<size_t>(k)].prior_std},
                    {"estimate", in.estimates[k]},
                    {"std", std::sqrt(in.estimate_covariance(k, k))}});
    j["parameters"] = pj;
  }
  return j;
}

// Metrics of the belief against the truth at one step.
struct Err {
  double max_ext = NAN, mean_ext = NAN, max_int = NAN, mean_int = NAN, mean_var = NAN;
  int present = 0;  // points of the state that exist at that time
};

// One row of metrics.csv: computed from a snapshot of the belief (any
// thread), then committed in order (the calling thread).
struct Row {
  Err e;
  bool counts = false;  // after initialization, with both kinds of points: into the time averages
  ErrorBudget budget;   // this row's points, by class
  std::string line;
};

// The state's geometry at a planning instant.
struct Scene {
  geometry::Vertices p;        // positions of the state's points
  geometry::Vertices normals;  // of the exposed points (zero elsewhere)
  std::vector<int> eligible;   // state indices of the exposed points (view targets)
  Eigen::Vector3d center = Eigen::Vector3d::Zero();  // of the present points
};

class RunLoop {
 public:
  RunLoop(const ScenarioConfig& config, const std::string& directory, std::shared_ptr<const process::GroundTruth> truth,
          const std::function<void(double, double, const std::string&)>& progress, const RunPacing& pacing, const RunControl& control);
  ~RunLoop();
  RunLoop(const RunLoop&) = delete;
  RunLoop& operator=(const RunLoop&) = delete;

  // Paper Algorithm 1: plan, move, capture, update, until the part is done.
  RunSummary run() {
    while (!stop_ && loop_.t + dt_ <= t_end_ + 1e-9) {
      const std::optional<Scene> scene = scene_now();  // nothing present yet: a step has passed
      if (!scene) continue;
      const std::optional<planning::ViewChoice> choice = plan(*scene);  // nothing reachable: 1 s has passed
      if (!choice) continue;
      const std::optional<robot::MoveResult> move = move_to(choice->view);  // refused: 1 s has passed
      if (!move) continue;
      if (!settle(*move)) break;  // the run ends before the camera is there
      capture_and_update(choice->predicted_gain, move->duration);
    }
    return finish();
  }

 private:
  // Setup.
  void resume(const RunState& c);
  void checkpoint();
  // Time.
  void step_to(double target);
  void wait(double seconds) {
    const double t_before = loop_.t;
    step_to(loop_.t + seconds);
    waited_ += loop_.t - t_before;
  }
  double wall_elapsed() const {
    return wall_before_ + std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0_).count();
  }
  // The loop's phases.
  std::optional<Scene> scene_now();
  std::optional<planning::ViewChoice> plan(const Scene& scene);
  std::optional<robot::MoveResult> move_to(const planning::CandidateView& view);
  bool settle(const robot::MoveResult& move);
  // One capture from where the camera is (moving_: on the way).
  void capture_and_update(double predicted_gain, double travel_time);
  // When a move of this duration captures on the way, s after its start.
  std::vector<double> moving_capture_offsets(double duration) const;
  RunSummary finish();
  // What a camera pose sees of the state's points at t.
  // At time t (NaN: now); the planner looks at the scene of the camera's expected arrival.
  sensing::Observation observe(const Eigen::Isometry3d& X_WC, const geometry::Vertices& p, const geometry::Vertices& normals,
                               double t = std::nan(""));
  std::shared_ptr<const sensing::RaycastScene> raycast_scene(double t);
  // metrics.csv.
  Eigen::Matrix<double, Eigen::Dynamic, 3> active_positions() const;
  template <typename Belief>
  Row compute_row(const Belief& b, const std::vector<int>& ids, const Eigen::VectorXd& T_at, double t, bool measured, bool with_nees,
                  const std::vector<double>& measured_at, double capture_at) const;
  void commit_row(const Row& row);
  void flush_row() {
    if (pending_row_.valid()) commit_row(pending_row_.get());
  }
  void log_row(double t, bool measured, bool with_nees, bool overlap = false);

  const ScenarioConfig& config_;
  const std::string directory_;
  const fs::path dir_;
  const std::shared_ptr<const process::GroundTruth> truth_;
  const std::function<void(double, double, const std::string&)>& progress_;
  const RunPacing pacing_;
  const RunControl control_;
  const std::chrono::steady_clock::time_point wall0_;
  const RunDirectoryLock lock_;
  const std::optional<RunState> resume_from_;
  const std::unique_ptr<const ScenarioPart> part_;
  const std::unique_ptr<model::HeatModel> model_;
  const std::vector<model::ModelParameter> params_;
  const Eigen::Index np_;
  const std::unique_ptr<filter::ParameterFilter> belief_;
  const bool nees_every_step_;  // the sparse filter's NEES is cheap; the others' at the captures only
  filter::NoiseAdaptation adaptation_;
  // Each noise component's W summed per point since the last capture: the
  // component that dominates a measured point's prior is the one whose
  // scale its innovation informs.
  Eigen::MatrixXd noise_since_;
  const double dt_, t_end_;
  const double init_end_;  // the initialization period (AM: until the first `active_layers` layers are laid)
  const std::unique_ptr<planning::Policy> policy_;
  // Robot B and its camera.
  const Eigen::AlignedBox3d cell_box_;
  robot::EmulatedUr ur_;
  const camera::IrCameraOptions camera_options_;
  double scene_time_ = -1;
  std::shared_ptr<const sensing::RaycastScene> scene_;
  camera::EmulatedIrCamera cam_;
  // Static cameras (run.static_views): placed at the first scene, like the
  // fixed policy's camera; each frames with the robot's.
  std::vector<Eigen::Isometry3d> static_poses_;
  std::vector<std::unique_ptr<camera::EmulatedIrCamera>> static_cams_;
  const sensing::RaycastOptions vis_;
  std::mt19937_64 rng_;
  const planning::ReachabilityFn reach_;
  std::unique_ptr<RunOutputs> outputs_;
  // The arm's joints at a capture on the way to a view (nothing: it is
  // where its last move ended).
  std::optional<robot::Joints> moving_;

  // The loop's state (what a checkpoint holds besides the components').
  LoopState loop_;  // the loop's own state (t, counters, sums, the last linearization, the last view)
  double t_start_ = 0, wall_before_ = 0;  // resumed: where this session started, wall time spent before
  bool stop_ = false;                     // control.until reached or a stop requested
  double last_progress_ = -1e9;
  // The state's point ids as of the belief's time: a copy, so that the
  // model may compute the next step meanwhile (step_to).
  std::vector<int> state_ids_;
  Err last_err_;  // the last logged row's errors, for the progress line
  // When each point was last measured (−inf: never), and the latest capture.
  ErrorBudget budget_;  // the rows after initialization
  // A step's row computed on a second thread while the filter predicts the
  // next step (`overlap`, with RunControl::pipeline): the snapshot shares
  // the belief's covariance on its chordal pattern, and the completion's
  // factor, which only the row's NEES needs, is computed there. The truth
  // is read here (the tables' HDF5 stays on this thread).
  std::future<Row> pending_row_;
  double waited_ = 0;  // virtual time since the last capture spent without a reachable view
  long since_checkpoint_ = 0;
  double checkpoint_t_ = 0;  // where a resume would continue from
};

RunLoop::RunLoop(const ScenarioConfig& config, const std::string& directory, std::shared_ptr<const process::GroundTruth> truth,
                 const std::function<void(double, double, const std::string&)>& progress, const RunPacing& pacing, const RunControl& control)
    : config_(config),
      directory_(directory),
      dir_(directory),
      truth_(std::move(truth)),
      progress_(progress),
      pacing_(pacing),
      control_(control),
      wall0_(std::chrono::steady_clock::now()),
      lock_(directory),
      resume_from_(prepare_directory(directory, config, control)),
      part_(make_scenario_part(config)),
      model_(part_->make_model()),
      params_(model_->parameters()),
      np_(static_cast<Eigen::Index>(params_.size())),
      belief_(make_belief(config, params_)),
      nees_every_step_(config.filter_kind == FilterKind::kSparse),
      adaptation_(config.adaptation),
      noise_since_(Eigen::MatrixXd::Zero(part_->points().size(), adaptation_.components())),
      dt_(config.model.dt),
      t_end_(config.run.end_time > 0 ? std::min(config.run.end_time, part_->end_time()) : part_->end_time()),
      init_end_(part_->init_end()),
      policy_(planning::make_policy(config.run.policy, config.planning)),
      cell_box_(cell_keep_out(config, *part_)),
      ur_(robot_options(config, *part_)),
      camera_options_(camera_options(config)),
      cam_(camera_options_, truth_, [this](double t) { return raycast_scene(t); }, [this] { return ur_.camera_pose(moving_ ? *moving_ : ur_.joints()); }),
      vis_(config.sensing),
      rng_(static_cast<uint64_t>(config.run.seed) * 7919u + 1),
      reach_([this](const Eigen::Isometry3d& X_WC) -> std::optional<double> {
        const robot::MoveResult m = ur_.plan_camera(X_WC);
        if (!m.ok) return std::nullopt;
        return m.duration;
      }),
      state_ids_(model_->active()) {
  loop_.horizon = config.robot.settle_time;
  for (size_t k = 0; k < config.run.static_views.size(); ++k) {
    camera::IrCameraOptions o = camera_options_;
    o.seed = camera_options_.seed + 7919u * static_cast<unsigned>(k + 1);  // its own noise
    static_cams_.push_back(std::make_unique<camera::EmulatedIrCamera>(o, truth_, [this](double t) { return raycast_scene(t); },
                                                                      [this, k] { return static_poses_.at(k); }));
  }
  loop_.last_measured.assign(static_cast<size_t>(part_->points().size()), -std::numeric_limits<double>::infinity());
  check_truth_fits(config, *part_, *truth_);  // before the first output
  if (!resume_from_) write_config(dir_, config);
  // Outputs (resuming: cut back to the checkpoint, then appended to).
  outputs_ = std::make_unique<RunOutputs>(dir_, part_->points().p_WP, params_, resume_from_ ? &*resume_from_ : nullptr);
  if (resume_from_) resume(*resume_from_);
}

// A run that fails after a step still writes that step's row.
RunLoop::~RunLoop() {
  try {
    flush_row();
  } catch (...) {  // the row's own failure: the run's error is already on its way
  }
}

void RunLoop::resume(const RunState& c) {
  const size_t points = loop_.last_measured.size();
  const bool with_budget = !c.budget.empty();  // older checkpoints: no error budget, nothing measured yet
  if (with_budget && c.loop.last_measured.size() != points)
    throw InputError(directory_ + "/checkpoint.h5: last_measured has " + std::to_string(c.loop.last_measured.size()) + " entries for " +
                     std::to_string(points) + " points");
  std::vector<double> never = std::move(loop_.last_measured);
  loop_ = c.loop;
  if (with_budget) {
    budget_ = ErrorBudget::unflatten(c.budget);
  } else {
    loop_.last_measured = std::move(never);
    loop_.last_capture = -std::numeric_limits<double>::infinity();
  }
  t_start_ = loop_.t;
  wall_before_ = c.wall_seconds;
  try {  // the state's own checks: a checkpoint that reads but holds no valid state is named
    model_->restore(c.model);
    state_ids_ = model_->active();
    belief_->restore(c.filter);
    if (np_ > 0) model_->set_parameters(c.filter.parameters);
    adaptation_.restore(c.noise);
  } catch (const Error& e) {
    throw InputError(directory_ + "/checkpoint.h5: holds no valid state (" + e.what() + "); a damaged checkpoint: the run can only start over");
  }
  cam_.set_noise_state(c.camera_noise);
  if (c.static_poses.size() != 16 * (c.static_poses.empty() ? 0 : static_cams_.size()) ||
      c.static_camera_noise.size() != static_cams_.size())
    throw InputError(directory_ + "/checkpoint.h5: holds " + std::to_string(c.static_camera_noise.size()) + " static cameras' states and " +
                     std::to_string(c.static_poses.size() / 16) + " poses; run.static_views has " + std::to_string(static_cams_.size()));
  for (size_t k = 0; k < c.static_poses.size() / 16; ++k)
    static_poses_.emplace_back(Eigen::Map<const Eigen::Matrix4d>(c.static_poses.data() + 16 * k));
  for (size_t k = 0; k < static_cams_.size(); ++k) static_cams_[k]->set_noise_state(c.static_camera_noise[k]);
  std::istringstream(c.policy_rng) >> rng_;
  ur_.set_joints(c.joints);
  policy_->restore(c.policy_state);
  last_progress_ = loop_.t;
  checkpoint_t_ = loop_.t;
}

// After every `run.checkpoint_every` captures with measurements (after
// one, CVODE restarts from the updated mean, so the resumed run computes
// what the uninterrupted one does).
void RunLoop::checkpoint() {
  flush_row();
  checkpoint_t_ = loop_.t;
  RunState c;
  c.loop = loop_;
  c.wall_seconds = wall_elapsed();
  c.capture_times = outputs_->capture_times();
  c.budget = budget_.flatten();
  c.model = model_->checkpoint();
  c.config_hash = hex_hash(to_yaml(config_));
  c.filter = belief_->checkpoint();
  c.noise = adaptation_.state();
  c.camera_noise = cam_.noise_state();
  std::ostringstream r;
  r << rng_;
  c.policy_rng = r.str();
  c.joints = ur_.joints();
  c.policy_state = policy_->state();
  for (const auto& X : static_poses_) c.static_poses.insert(c.static_poses.end(), X.matrix().data(), X.matrix().data() + 16);
  for (const auto& cam : static_cams_) c.static_camera_noise.push_back(cam->noise_state());
  write_run_checkpoint((dir_ / "checkpoint.h5").string(), c);
}

Eigen::Matrix<double, Eigen::Dynamic, 3> RunLoop::active_positions() const {
  const auto& ids = state_ids_;
  const geometry::Vertices& p_WP = part_->points().p_WP;
  Eigen::Matrix<double, Eigen::Dynamic, 3> P(static_cast<Eigen::Index>(ids.size()), 3);
  for (size_t k = 0; k < ids.size(); ++k) P.row(static_cast<Eigen::Index>(k)) = p_WP.row(ids[k]);
  return P;
}

template <typename Belief>
Row RunLoop::compute_row(const Belief& b, const std::vector<int>& ids, const Eigen::VectorXd& T_at, double t, bool measured, bool with_nees,
                         const std::vector<double>& measured_at, double capture_at) const {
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
      if (!part_->present(ids[static_cast<size_t>(k)], t)) {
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
      const bool ext = part_->exterior(ids[static_cast<size_t>(k)], t);
      if (ext) se += err, me = std::max(me, err), ++ne;
      else si += err, mi = std::max(mi, err), ++ni;
      row.budget.add(ErrorBudget::age_of(t, measured_at[static_cast<size_t>(k)], capture_at), ext, x[k] - T[k], var[k]);
    }
    if (ne) e.max_ext = me, e.mean_ext = se / ne;
    if (ni) e.max_int = mi, e.mean_int = si / ni;
    if (n_present) e.mean_var = var_sum / n_present;
    if (with_nees && n_truth > 0) nees = b.nees(T);
    row.counts = t > init_end_ && ne && ni;
    row.budget.rows = 1;
  }
  char buf[300];
  std::snprintf(buf, sizeof buf, "%.4f,%d,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%d,%d\n", t, n_present, e.max_ext, e.mean_ext, e.max_int, e.mean_int,
                e.mean_var, nees, n_truth, measured ? 1 : 0);
  row.line = buf;
  return row;
}

void RunLoop::commit_row(const Row& row) {
  last_err_ = row.e;
  if (row.counts) {
    const Err& e = row.e;
    loop_.sums[0] += e.mean_ext, loop_.sums[1] += e.mean_int, loop_.sums[2] += e.max_ext, loop_.sums[3] += e.max_int, loop_.sums[4] += e.mean_var;
    ++loop_.sum_rows;
    budget_ += row.budget;
  }
  outputs_->metrics_row(row.line);
  ++loop_.metrics_rows;
}

void RunLoop::log_row(double t, bool measured, bool with_nees, bool overlap) {
  flush_row();
  const std::vector<int>& ids = state_ids_;
  const Eigen::VectorXd T = ids.empty() ? Eigen::VectorXd() : truth_->temperatures(active_positions(), t);
  std::vector<double> measured_at(ids.size());
  for (size_t k = 0; k < ids.size(); ++k) measured_at[k] = loop_.last_measured[static_cast<size_t>(ids[k])];
  if (overlap) {
    pending_row_ = std::async(std::launch::async, [this, snap = belief_->snapshot(), ids, T, t, measured, with_nees,
                                                   measured_at = std::move(measured_at), capture_at = loop_.last_capture] {
      return compute_row(*snap, ids, T, t, measured, with_nees, measured_at, capture_at);
    });
  } else {
    commit_row(compute_row(*belief_, ids, T, t, measured, with_nees, measured_at, loop_.last_capture));
  }
}

// The model's step (the mean by CVODE, M and W) depends on the belief only
// through the mean, which the prediction sets to the step's own mean: so
// the next step is computed on a second thread while the filter predicts
// and the row is logged — when the next step is sure to be taken (no
// capture, end or stop before it), since the model's state moves with it.
// The numbers are those of the serial order.
void RunLoop::step_to(double target) {
  std::future<model::ModelStep> ahead;
  const auto will_step = [&](double t0) {
    return t0 + dt_ <= target + 1e-9 && t0 + dt_ <= t_end_ + 1e-9 && !(control_.until > 0 && t0 + 1e-9 >= control_.until) &&
           stop_requested() == 0;
  };
  model::HeatModel& model = *model_;
  if (np_ > 0) model.set_parameters(belief_->parameters());  // they change only at captures
  while (loop_.t + dt_ <= target + 1e-9 && loop_.t + dt_ <= t_end_ + 1e-9) {
    const model::ModelStep s = ahead.valid() ? ahead.get() : model.step(loop_.t, loop_.t + dt_, belief_->mean());
    state_ids_ = model.active();
    if (control_.pipeline && will_step(loop_.t + dt_)) {
      ahead = std::async(std::launch::async, [&model, mean = s.mean, t1 = loop_.t + dt_, dt = dt_] { return model.step(t1, t1 + dt, mean); });
    }
    apply_step(*belief_, s, &adaptation_);
    loop_.last_M = s.M, loop_.last_W = step_noise(s, &adaptation_);
    if (s.W_components.cols() == noise_since_.cols())
      for (size_t k = 0; k < state_ids_.size(); ++k)
        for (int j = 0; j < adaptation_.components(); ++j)
          noise_since_(state_ids_[k], j) += adaptation_.scale(j) * s.W_components(static_cast<Eigen::Index>(k), j);
    loop_.t += dt_;
    ++loop_.steps;
    if (pacing_.realtime_rate > 0) {
      // Hardware in the loop: virtual time t must not run ahead of the wall clock.
      const auto due = wall0_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                    std::chrono::duration<double>((loop_.t - t_start_) / pacing_.realtime_rate));
      const auto now = std::chrono::steady_clock::now();
      if (now < due) std::this_thread::sleep_until(due);
      else loop_.max_lateness = std::max(loop_.max_lateness, std::chrono::duration<double>(now - due).count());
    }
    log_row(loop_.t, false, nees_every_step_, control_.pipeline && belief_->size() >= control_.overlap_rows_from);
    if (progress_ && loop_.t - last_progress_ >= 5) {
      flush_row();  // the line shows this step's errors
      last_progress_ = loop_.t;
      // Simulated vs wall time, the ETA at the rate so far, the current errors.
      const double wall = wall_elapsed();
      const double rate = loop_.t / std::max(1e-9, wall);
      char buf[240];
      std::snprintf(buf, sizeof buf, "t = %.1f / %.1f s (wall %.0f s, %.2f× real time, ETA %.0f s), %d points, %ld captures, mean error %.1f K ext / %.1f K int",
                    loop_.t, t_end_, wall, rate, (t_end_ - loop_.t) / std::max(1e-9, rate), last_err_.present, loop_.captures, last_err_.mean_ext,
                    last_err_.mean_int);
      progress_(loop_.t, t_end_, buf);
    }
    if ((control_.until > 0 && loop_.t + 1e-9 >= control_.until) || stop_requested() != 0) {
      flush_row();
      stop_ = true;
      return;
    }
  }
}

std::shared_ptr<const sensing::RaycastScene> RunLoop::raycast_scene(double t) {
  const double tg = part_->geometry_time(t);
  if (tg != scene_time_ || !scene_) {
    scene_ = raycast_scene_at(*part_, tg);
    scene_time_ = tg;
  }
  return scene_;
}

sensing::Observation RunLoop::observe(const Eigen::Isometry3d& X_WC, const geometry::Vertices& p, const geometry::Vertices& normals,
                                     double t) {
  if (config_.sensing.visibility == Visibility::kPaper) {
    const std::vector<int> sub = sensing::paper_visibility(p, sensing::paper_from_optical(X_WC), config_.sensing.gbar);
    std::vector<int> ext;
    for (int k : sub)
      if (normals.row(k).norm() > 0) ext.push_back(k);
    return sensing::with_variances(ext, p, normals, X_WC.translation(), vis_.noise);
  }
  return sensing::raycast_visibility(*raycast_scene(std::isnan(t) ? loop_.t : t), p, normals, X_WC, cam_.intrinsics(), vis_);
}

// The state's geometry at t, the robot's keep-out boxes set; nothing (a
// step waited) while the state or the part is empty.
std::optional<Scene> RunLoop::scene_now() {
  const auto& ids = model_->active();
  const int n = static_cast<int>(ids.size());
  if (n == 0) {
    wait(dt_);
    return std::nullopt;
  }
  Scene s;
  const Eigen::Matrix<double, Eigen::Dynamic, 3> P = active_positions();
  s.p = P;
  s.normals = geometry::Vertices::Zero(n, 3);
  std::vector<int> present;
  for (int k = 0; k < n; ++k) {
    const int id = ids[static_cast<size_t>(k)];
    if (!part_->present(id, loop_.t)) continue;
    present.push_back(k);
    if (!part_->exterior(id, loop_.t)) continue;
    s.eligible.push_back(k);
    s.normals.row(k) = part_->normal(id, loop_.t);
  }
  if (present.empty()) {
    wait(dt_);
    return std::nullopt;
  }
  s.center = P(present, Eigen::all).colwise().mean().transpose();
  if (static_poses_.empty() && !static_cams_.empty()) {
    const std::vector<planning::CandidateView> views =
        planning::sphere_views(s.center, config_.planning.standoff, config_.planning.fixed_search, true);
    for (int v : config_.run.static_views) static_poses_.push_back(views[static_cast<size_t>(v)].X_WC);
  }
  std::vector<Eigen::AlignedBox3d> keep_out = {cell_box_};
  for (const auto& b : part_->occluders(loop_.t)) keep_out.push_back(b);
  ur_.set_keep_out(keep_out);
  return s;
}

// The policy's choice on the belief predicted to the camera's expected
// arrival; nothing (1 s waited) when no candidate is reachable.
std::optional<planning::ViewChoice> RunLoop::plan(const Scene& scene) {
  const int n = static_cast<int>(scene.p.rows());
  std::unique_ptr<filter::Filter> predicted;
  const filter::Filter* planned = belief_.get();
  if (config_.planning.predict_to_arrival && loop_.horizon > 0 && loop_.last_M.rows() == n && loop_.last_W.size() == n) {
    predicted = planning::predict_to_arrival(*belief_, loop_.last_M, loop_.last_W, dt_, loop_.horizon);
    planned = predicted.get();
  }
  // The scene (Robot A's torch, the deposit) as it will be when the camera
  // arrives, with planning.predict_to_arrival: the torch moves on meanwhile.
  const double t_arrival = config_.planning.predict_to_arrival ? loop_.t + loop_.horizon : loop_.t;
  // The static cameras frame when the robot's camera does: its views are
  // scored on the belief given their readings (of one frame, at arrival).
  if (!static_poses_.empty()) {
    std::vector<sensing::Observation> seen;
    for (const auto& X : static_poses_) seen.push_back(observe(X, scene.p, scene.normals, t_arrival));
    const sensing::Observation all = sensing::combine(seen);
    if (!all.indices.empty()) {
      predicted = planning::given_readings(*planned, all);
      planned = predicted.get();
    }
  }
  planning::PlanningProblem problem;
  problem.belief = planned;
  problem.positions = &scene.p;
  problem.eligible = scene.eligible;
  problem.center = scene.center;
  problem.current_view = loop_.current_view;
  problem.reach = reach_;
  problem.observe = [this, &scene, t_arrival](const Eigen::Isometry3d& X_WC) { return observe(X_WC, scene.p, scene.normals, t_arrival); };
  problem.settle_time = config_.robot.settle_time;
  problem.rng = &rng_;
  problem.now = loop_.t;
  problem.noise = vis_.noise;
  if (vis_.noise.correlation_time > 0) {
    problem.measured_at.resize(static_cast<size_t>(n));
    for (int k = 0; k < n; ++k) problem.measured_at[static_cast<size_t>(k)] = loop_.last_measured[static_cast<size_t>(state_ids_[static_cast<size_t>(k)])];
  }
  if (camera_options_.moving_capture_period > 0)
    problem.on_the_way = [this](const Eigen::Isometry3d& X_WC) {
      std::vector<planning::PathFrame> frames;
      const robot::MoveResult m = ur_.plan_camera(X_WC);
      if (m.ok)
        for (double s : moving_capture_offsets(m.duration)) frames.push_back({s, ur_.camera_pose(ur_.joints_during(m, s))});
      return frames;
    };
  if (config_.planning.lookahead >= 2)
    problem.travel_between = [this](const Eigen::Isometry3d& from, const std::vector<planning::CandidateView>& to) {
      std::vector<std::optional<double>> times(to.size());
      const robot::MoveResult first = ur_.plan_from(ur_.joints(), from);
      if (!first.ok) return times;
      for (size_t j = 0; j < to.size(); ++j) {
        const robot::MoveResult m = ur_.plan_from(first.waypoints.back(), to[j].X_WC);
        if (m.ok) times[j] = m.duration;
      }
      return times;
    };
  std::optional<planning::ViewChoice> choice = policy_->choose(problem);
  if (!choice) wait(1.0);  // nothing reachable now: wait and look again
  return choice;
}

std::optional<robot::MoveResult> RunLoop::move_to(const planning::CandidateView& view) {
  const robot::MoveResult move = ur_.move_camera(view.X_WC);
  if (!move.ok) {
    wait(1.0);
    return std::nullopt;
  }
  loop_.horizon = move.duration + config_.robot.settle_time;
  loop_.current_view = view.X_WC;
  return move;
}

std::vector<double> RunLoop::moving_capture_offsets(double duration) const {
  std::vector<double> offsets;
  const double period = camera_options_.moving_capture_period;
  if (!(period > 0)) return offsets;
  const long every = std::max(1L, static_cast<long>(std::ceil(period / dt_ - 1e-9)));  // filter steps
  for (long k = every; static_cast<double>(k) * dt_ < duration - 1e-9; k += every) offsets.push_back(static_cast<double>(k) * dt_);
  return offsets;
}

// Travel and settle while the deposition and the filter go on; the capture
// is at the first filter step after arrival + settle, and with
// camera.moving_capture_period at that period's steps during the travel,
// from the pose the trajectory has then. False when the run ends (or
// stops) before the camera is there.
bool RunLoop::settle(const robot::MoveResult& move) {
  const double start = loop_.t;
  const double capture_time = start + std::ceil((move.duration + config_.robot.settle_time) / dt_ - 1e-9) * dt_;
  for (double s : moving_capture_offsets(move.duration)) {
    step_to(start + s);
    if (stop_ || loop_.t + 1e-9 < start + s || loop_.t + 1e-9 >= t_end_) return false;
    moving_ = ur_.joints_during(move, loop_.t - start);
    capture_and_update(std::nan(""), move.duration);
    moving_.reset();
  }
  step_to(capture_time);
  return !(stop_ || loop_.t + 1e-9 < capture_time || loop_.t + 1e-9 >= t_end_);
}

// Capture, measure, update; then the capture's rows and files.
void RunLoop::capture_and_update(double predicted_gain, double travel_time) {
  const camera::ThermalFrame frame = cam_.capture(loop_.t);
  const auto& ids = model_->active();
  const int n = static_cast<int>(ids.size());
  const geometry::Vertices p = active_positions();
  geometry::Vertices normals = geometry::Vertices::Zero(n, 3);
  for (int k = 0; k < n; ++k) {
    const int id = ids[static_cast<size_t>(k)];
    if (!part_->exterior(id, loop_.t)) continue;
    normals.row(k) = part_->normal(id, loop_.t);
  }
  sensing::Observation seen = observe(frame.X_WC, p, normals);
  // A reading's error persists (sensing.correlation_time): its variance and
  // the learned one grow with how recently the point was read.
  std::vector<double> persistence(static_cast<size_t>(n), 1.0);
  auto persistence_of = [&](int k) {
    persistence[static_cast<size_t>(k)] = vis_.noise.persistence(loop_.t - loop_.last_measured[static_cast<size_t>(ids[static_cast<size_t>(k)])]);
    return persistence[static_cast<size_t>(k)];
  };
  for (size_t r = 0; r < seen.indices.size(); ++r) seen.variance[static_cast<Eigen::Index>(r)] *= persistence_of(seen.indices[r]);
  // The pixels that see another surface than a point's are not read for
  // it (the frame's scene: what the camera saw).
  const std::shared_ptr<const sensing::RaycastScene> frame_scene = raycast_scene(loop_.t);
  // The static cameras' frames join the same update (a point two cameras
  // read is two rows of C: their information adds).
  std::vector<std::pair<camera::ThermalFrame, sensing::Observation>> statics;
  for (const auto& cam : static_cams_) {
    if (static_poses_.empty()) break;  // not placed before the first scene
    camera::ThermalFrame f = cam->capture(loop_.t);
    sensing::Observation o = observe(f.X_WC, p, normals);
    for (size_t r = 0; r < o.indices.size(); ++r)
      o.variance[static_cast<Eigen::Index>(r)] *= persistence_of(o.indices[r]);
    statics.emplace_back(std::move(f), std::move(o));
  }
  // The belief mean's gradient at the seen points: a reading is taken at
  // the surface, above a point under it (camera.depth_gradient_factor).
  Eigen::VectorXd gradient;
  const bool depth_term = camera_options_.depth_gradient_factor > 0;
  if (depth_term) {
    gradient = Eigen::VectorXd::Zero(n);
    std::vector<int> present, at = seen.indices;
    for (int k = 0; k < n; ++k)
      if (part_->present(ids[static_cast<size_t>(k)], loop_.t)) present.push_back(k);
    for (const auto& s : statics) at.insert(at.end(), s.second.indices.begin(), s.second.indices.end());
    std::sort(at.begin(), at.end());
    at.erase(std::unique(at.begin(), at.end()), at.end());
    gradient(at) = geometry::gradient_norms(p, belief_->mean(), present, at);
  }
  const Eigen::VectorXd* gradient_at = depth_term ? &gradient : nullptr;
  camera::Measurement meas = camera::assemble_measurement(frame, cam_.intrinsics(), p, seen, camera_options_, 0, frame_scene.get(), gradient_at);
  const size_t robot_readings = meas.indices.size();
  const int robot_saturated = meas.saturated;
  for (size_t c = 0; c < statics.size(); ++c)
    camera::append(meas, camera::assemble_measurement(statics[c].first, static_cams_[c]->intrinsics(), p, statics[c].second, camera_options_, 0,
                                                      frame_scene.get(), gradient_at));
  double predicted_ig = predicted_gain;
  if (std::isnan(predicted_ig) && !seen.indices.empty()) predicted_ig = planning::information_gains(*belief_, {seen})[0];
  const SpMat C = sensing::observation_matrix(meas.indices, n);
  // The measurement variance: the sensor's and the learned rest. The
  // innovation before the update gives the NIS (consistency without the
  // truth) and the adaptation's step.
  Eigen::VectorXd r_factor(static_cast<Eigen::Index>(meas.indices.size()));
  for (size_t r = 0; r < meas.indices.size(); ++r) r_factor[static_cast<Eigen::Index>(r)] = persistence[static_cast<size_t>(meas.indices[r])];
  const Eigen::VectorXd V = meas.variance + adaptation_.measurement_variance() * r_factor;
  // What the emulation alone can tell: the measurement's error against the
  // truth at the control points it is mapped to (the surface a pixel sees
  // is not the point's temperature).
  double meas_err_mean = NAN, meas_err_rms = NAN;
  if (!meas.indices.empty()) {
    const Eigen::VectorXd Tm = truth_->temperatures(p(meas.indices, Eigen::all), loop_.t);
    double s1 = 0, s2 = 0;
    int cnt = 0;
    for (Eigen::Index r = 0; r < Tm.size(); ++r)
      if (std::isfinite(Tm[r])) s1 += meas.z[r] - Tm[r], s2 += std::pow(meas.z[r] - Tm[r], 2), ++cnt;
    if (cnt) meas_err_mean = s1 / cnt, meas_err_rms = std::sqrt(s2 / cnt);
  }
  // The innovation with the nominal variances gives the NIS and α's score
  // (NoiseAdaptation: within model.adaptive_gate); with model.robust_dof the
  // update uses per-measurement variances (a pixel far off what the belief
  // and the sensor expect gets a larger one).
  filter::Innovation innov;
  Eigen::VectorXd V_used = V;
  std::vector<int> fresh;
  if (!meas.indices.empty()) {
    innov = filter::innovation(*belief_, C, V, meas.z);
    if (config_.adaptation.robust_dof > 0) V_used = filter::robust_measurement_variances(innov, config_.adaptation.robust_dof);
    // The noise is learned from the fresh readings only (a point's first,
    // or one at least a correlation time after its previous): a persistent
    // error is in the prior too, and its innovation says too little.
    std::vector<int> group(meas.indices.size(), -1);
    for (size_t r = 0; r < meas.indices.size(); ++r) {
      const int id = ids[static_cast<size_t>(meas.indices[r])];
      if (loop_.t - loop_.last_measured[static_cast<size_t>(id)] >= vis_.noise.correlation_time) {
        noise_since_.row(id).maxCoeff(&group[r]);
        fresh.push_back(static_cast<int>(r));
      }
    }
    // The noise is learned against the sensor's variance: the depth term
    // is the readings' own error, not the model's. From here innov.V is
    // that variance (V keeps the full one).
    innov.V -= meas.depth_variance;
    adaptation_.observe(innov, group);
    noise_since_.setZero();
  }
  belief_->update(C, V_used, meas.z);
  if (!meas.indices.empty()) {
    loop_.last_capture = loop_.t;
    for (int k : meas.indices) loop_.last_measured[static_cast<size_t>(ids[static_cast<size_t>(k)])] = loop_.t;
  }
  // r by Desroziers' diagnostic of the fresh readings' nominal update.
  if (!fresh.empty()) {
    filter::Innovation f;
    f.nu = innov.nu(fresh), f.V = innov.V(fresh), f.D = innov.D(fresh, fresh);
    adaptation_.observe_measurement(f, r_factor(fresh));
  }
  ++loop_.captures;
  log_row(loop_.t, true, true);

  ViewRecord rec;
  rec.capture = loop_.captures, rec.t = loop_.t, rec.policy = config_.run.policy;
  rec.position = frame.X_WC.translation(), rec.rotation_vector = robot::rotation_vector(frame.X_WC.linear());
  rec.joints = moving_ ? *moving_ : ur_.joints();
  rec.moving = moving_.has_value();
  rec.static_points_measured = meas.indices.size() - robot_readings;
  rec.travel_time = travel_time, rec.waited = waited_, rec.predicted_gain = predicted_ig;
  rec.points_observed = seen.indices.size(), rec.points_measured = robot_readings, rec.points_saturated = robot_saturated;
  rec.nis = innov.dof() ? innov.nis : NAN, rec.nis_dof = innov.dof();
  {
    // The readings within the gate (model.adaptive_gate; 0: all), each
    // square calibrated by its mean under the gate: 1 per reading when the
    // belief is consistent, whatever the outliers beyond it.
    const double g = config_.adaptation.gate, calibration = g > 0 ? filter::gated_chi_squared_mean(g) : 1.0;
    double sum = 0;
    int kept = 0;
    for (int r = 0; r < innov.dof(); ++r) {
      const double t = innov.nu[r] * innov.nu[r] / (innov.D(r, r) + V[r]);
      if (g > 0 && !(t < g * g)) continue;
      sum += t, ++kept;
    }
    rec.nis_gated = kept ? sum / calibration : NAN, rec.nis_gated_dof = kept;
  }
  rec.innovation_mean = innov.dof() ? innov.nu.mean() : NAN;
  rec.innovation_rms = innov.dof() ? std::sqrt(innov.nu.squaredNorm() / innov.dof()) : NAN;
  rec.predicted_rms = innov.dof() ? std::sqrt((innov.D.diagonal() + V).mean()) : NAN;
  rec.noise_scale = adaptation_.scale(0), rec.torch_noise_scale = adaptation_.scale(1);
  rec.measurement_variance = adaptation_.measurement_variance();
  rec.measurement_error_mean = meas_err_mean, rec.measurement_error_rms = meas_err_rms;
  outputs_->view_row(rec);
  outputs_->parameters_row(loop_.captures, loop_.t, belief_->parameters(), belief_->parameter_covariance());
  waited_ = 0;
  // belief.h5 and the VTK series, over every control point.
  const int Np = part_->points().size();
  CaptureBelief cb;
  cb.t = loop_.t;
  cb.mean.assign(static_cast<size_t>(Np), NAN), cb.sd.assign(static_cast<size_t>(Np), NAN), cb.truth.assign(static_cast<size_t>(Np), NAN);
  const Eigen::VectorXd var = belief_->marginal_variances();
  const Eigen::VectorXd T = truth_->temperatures(p, loop_.t);
  for (int k = 0; k < n; ++k) {
    const int id = ids[static_cast<size_t>(k)];
    if (!part_->present(id, loop_.t)) continue;  // in the state, not laid yet: NaN like a point outside it
    const auto i = static_cast<size_t>(id);
    cb.mean[i] = belief_->mean()[k], cb.sd[i] = std::sqrt(var[k]), cb.truth[i] = T[k];
  }
  outputs_->belief(loop_.captures, cb, part_->surface(loop_.t), frame.X_WC, cam_.intrinsics(), config_.planning.standoff * 1.2);
  // Not on the way: a resumed run plans afresh from where the move ends.
  if (!moving_ && !meas.indices.empty() && config_.run.checkpoint_every > 0 && ++since_checkpoint_ >= config_.run.checkpoint_every) {
    checkpoint();
    since_checkpoint_ = 0;
  }
}

// The run's summary; a complete run's summary.json and report.
RunSummary RunLoop::finish() {
  flush_row();
  RunSummary s;
  s.simulated_seconds = loop_.t;
  s.wall_seconds = wall_elapsed();
  s.steps = loop_.steps;
  s.captures = loop_.captures;
  s.init_end_time = init_end_;
  s.directory = directory_;
  if (stop_) {  // as if killed: no summary.json, resumable from the last checkpoint
    s.complete = false;
    s.stop_signal = stop_requested();
    s.checkpoint_time = checkpoint_t_;
    return s;
  }
  if (loop_.sum_rows > 0) {
    s.mean_abs_err_ext = loop_.sums[0] / loop_.sum_rows, s.mean_abs_err_int = loop_.sums[1] / loop_.sum_rows, s.max_abs_err_ext = loop_.sums[2] / loop_.sum_rows;
    s.max_abs_err_int = loop_.sums[3] / loop_.sum_rows, s.mean_var = loop_.sums[4] / loop_.sum_rows;
  } else {
    s.mean_abs_err_ext = s.mean_abs_err_int = s.max_abs_err_ext = s.max_abs_err_int = s.mean_var = NAN;
  }
  s.max_lateness = loop_.max_lateness;
  outputs_->close_tables();
  s.consistency = run_consistency(directory_, init_end_);
  RunSummaryInputs in;
  in.config = &config_;
  in.paced_rate = pacing_.realtime_rate;
  in.after_init_rows = loop_.sum_rows;
  in.budget = &budget_;
  in.parameters = &params_;
  in.estimates = belief_->parameters();
  in.estimate_covariance = belief_->parameter_covariance();
  outputs_->summary(summary_json(s, in).dump(2) + "\n");
  fs::remove(dir_ / "checkpoint.h5");  // complete: nothing to resume
  write_report(directory_);
  return s;
}

}  // namespace

RunSummary run_experiment(const ScenarioConfig& config, const std::string& directory, std::shared_ptr<const process::GroundTruth> truth,
                          const std::function<void(double, double, const std::string&)>& progress, const RunPacing& pacing,
                          const RunControl& control) {
  RunLoop loop(config, directory, std::move(truth), progress, pacing, control);
  return loop.run();
}

}  // namespace fieldsense::runner
