// `fieldsense run` end to end on configs/small.yaml:
// the run directory's files and columns, the loop's timing against the
// robot's travel times (the captures' count and times follow from them),
// virtual time monotone, the filter's dimension equal to the active-layer
// window counted independently from the part, finite errors, a bounded
// error after initialization, NEES logged.
#include <gtest/gtest.h>

#include <hdf5.h>

#include <cmath>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <unistd.h>
#include <tuple>
#include <vector>

#include "build_paths.h"
#include "fieldsense/error.h"
#include "fieldsense/geometry/am_part.h"
#include "cli_runner.h"
#include "fieldsense/runner/experiment/experiment.h"
#include "fieldsense/runner/experiment/scenario_config.h"
#include "fieldsense/runner/experiment/stop_request.h"
#include "experiment/run_directory.h"
#include "experiment/scenario_part.h"
#include "fieldsense/runner/robot/robot_driver.h"

namespace fs = std::filesystem;

namespace fieldsense::runner {
namespace {

struct Csv {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  int column(const std::string& name) const {
    for (size_t i = 0; i < header.size(); ++i)
      if (header[i] == name) return static_cast<int>(i);
    return -1;
  }
  double at(size_t r, const std::string& name) const { return std::stod(rows[r][static_cast<size_t>(column(name))]); }
};

std::string file_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

Csv read_csv(const fs::path& p) {
  Csv c;
  std::ifstream in(p);
  std::string line;
  const auto split = [](const std::string& l) {
    std::vector<std::string> out;
    std::stringstream ss(l);
    std::string f;
    while (std::getline(ss, f, ',')) out.push_back(f);
    return out;
  };
  if (std::getline(in, line)) c.header = split(line);
  while (std::getline(in, line))
    if (!line.empty()) c.rows.push_back(split(line));
  return c;
}

// One run shared by the checks below (ctest runs each TEST in its own
// process, so the run and its checks are one TEST).
struct SmallRun {
  fs::path dir_;
  ScenarioConfig* config_ = nullptr;
  RunSummary* summary_ = nullptr;
  void writes_the_run_directory();
  void metrics_columns_time_dimension_and_errors();
  void captures_follow_the_travel_times();
  void belief_file_layout();
};

void SmallRun::writes_the_run_directory() {
  const fs::path run = dir_ / "run";
  for (const char* f : {"config.yaml", "metrics.csv", "views.csv", "belief.h5", "belief.pvd", "belief_00001.vtp", "summary.json",
                        "report.md", "figure.png", "figure.svg"})
    EXPECT_TRUE(fs::exists(run / f)) << f;
  // The resolved config reloads to the same config.
  const ScenarioConfig again = load_scenario((run / "config.yaml").string());
  EXPECT_EQ(to_yaml(again), to_yaml(*config_));
  const nlohmann::json j = nlohmann::json::parse(std::ifstream(run / "summary.json"));
  EXPECT_EQ(j["captures"].get<long>(), summary_->captures);
  EXPECT_GT(j["real_time_factor"].get<double>(), 0);
  EXPECT_TRUE(j["after_initialization"]["mean_abs_err_ext_K"].is_number());
  // Consistency with the shipped settings (adaptive noise, estimated
  // parameters), against the truth and against its own captures: the
  // consistency band for the time average, and its error bar.
  const auto& c = j["consistency"];
  std::cout << "small.yaml: NEES/dof " << c["nees_per_dof"] << " (median " << c["nees_per_dof_median"] << "), NIS/dof " << c["nis_per_dof"]
            << ", mean abs error " << j["after_initialization"]["mean_abs_err_ext_K"] << " K exterior\n";
  EXPECT_GE(c["nees_per_dof"].get<double>(), 0.5);
  EXPECT_LE(c["nees_per_dof"].get<double>(), 2.0);
  EXPECT_GE(c["nis_per_dof"].get<double>(), 0.5);
  EXPECT_LE(c["nis_per_dof"].get<double>(), 2.0);
  EXPECT_LE(j["after_initialization"]["mean_abs_err_ext_K"].get<double>(), 70.0);
  EXPECT_EQ(c["warning"].get<std::string>(), "");
  ASSERT_TRUE(j["error_budget"].is_array());
  double share = 0;
  for (const auto& b : j["error_budget"]) share += b["share"].get<double>();
  EXPECT_NEAR(share, 1.0, 1e-9);
  ASSERT_EQ(j["parameters"].size(), 2u);  // the deposition temperature and the heat input's efficiency
  EXPECT_LT(j["parameters"][0]["std"].get<double>(), j["parameters"][0]["prior_std"].get<double>());
  std::ifstream md(run / "report.md");
  const std::string report((std::istreambuf_iterator<char>(md)), {});
  for (const char* section : {"## Consistency", "## Error budget", "## Estimated model parameters"})
    EXPECT_NE(report.find(section), std::string::npos) << section;
  EXPECT_EQ(report.find("\"max_information\""), std::string::npos);  // no quoted JSON strings
}

void SmallRun::metrics_columns_time_dimension_and_errors() {
  const Csv m = read_csv(dir_ / "run" / "metrics.csv");
  for (const char* c : {"time_s", "n_active", "max_abs_err_ext_K", "mean_abs_err_ext_K", "max_abs_err_int_K", "mean_abs_err_int_K",
                        "mean_var_K2", "nees", "measured"})
    EXPECT_GE(m.column(c), 0) << c;
  ASSERT_GT(m.rows.size(), 100u);
  EXPECT_EQ(static_cast<long>(m.rows.size()), summary_->steps + summary_->captures);
  // The window counted from the part: deposited points of the newest
  // active_layers layers.
  const geometry::AmPart part = geometry::make_am_part(config_->part);
  const int L = config_->model.active_layers;
  double prev = -1;
  long measured = 0;
  for (size_t r = 0; r < m.rows.size(); ++r) {
    const double t = m.at(r, "time_s");
    const bool meas = m.at(r, "measured") == 1;
    measured += meas;
    // Virtual time never runs backwards; a capture row repeats its step's time.
    if (meas) EXPECT_NEAR(t, prev, 1e-9) << "row " << r;
    else EXPECT_NEAR(t - prev, r == 0 ? t + 1 : config_->model.dt, 1e-3) << "row " << r;
    prev = t;
    // The window at t (points deposited exactly at a step time may fall on
    // either side of it in floating point: a ±1 µs band).
    const auto window = [&](double tt) {
      int top = -1;
      for (int p = 0; p < part.points.size(); ++p)
        if (part.deposition_time[static_cast<size_t>(p)] <= tt) top = std::max(top, part.layer[static_cast<size_t>(p)]);
      int count = 0;
      for (int p = 0; p < part.points.size(); ++p)
        count += part.deposition_time[static_cast<size_t>(p)] <= tt && part.layer[static_cast<size_t>(p)] >= top - L + 1;
      return count;
    };
    const int lo = std::min(window(t - 1e-6), window(t + 1e-6)), hi = std::max(window(t - 1e-6), window(t + 1e-6));
    const int n = static_cast<int>(m.at(r, "n_active"));
    ASSERT_TRUE(n >= lo && n <= hi) << "t = " << t << ": " << n << " active, the window holds " << lo << "–" << hi;
    const int expect = n;
    if (expect > 0) {
      for (const char* c : {"max_abs_err_ext_K", "mean_abs_err_ext_K", "mean_var_K2", "nees"}) EXPECT_TRUE(std::isfinite(m.at(r, c))) << c;
    }
  }
  EXPECT_EQ(measured, summary_->captures);
  // Bounded error after initialization: the last third of the time after it
  // at most 1.5 × the middle third (mean absolute exterior error).
  const double t0 = summary_->init_end_time, t1 = summary_->simulated_seconds;
  double s2 = 0, s3 = 0;
  long n2 = 0, n3 = 0;
  for (size_t r = 0; r < m.rows.size(); ++r) {
    const double t = m.at(r, "time_s");
    if (t < t0) continue;
    const double f = (t - t0) / (t1 - t0), e = m.at(r, "mean_abs_err_ext_K");
    if (f >= 1.0 / 3 && f < 2.0 / 3) s2 += e, ++n2;
    if (f >= 2.0 / 3) s3 += e, ++n3;
  }
  ASSERT_GT(n2, 10);
  ASSERT_GT(n3, 10);
  EXPECT_LE(s3 / n3, 1.5 * s2 / n2) << "middle third " << s2 / n2 << " K, last third " << s3 / n3 << " K";
}

void SmallRun::captures_follow_the_travel_times() {
  const Csv v = read_csv(dir_ / "run" / "views.csv");
  ASSERT_GE(v.rows.size(), 5u);
  EXPECT_EQ(static_cast<long>(v.rows.size()), summary_->captures);
  const double dt = config_->model.dt, settle = config_->robot.settle_time;
  // Every capture is at the first filter step at or after the previous one
  // plus its travel and settle, plus any waiting for a reachable view
  // (planning takes no virtual time).
  double sum = v.at(0, "time_s");
  for (size_t r = 1; r < v.rows.size(); ++r) {
    const double gap = v.at(r, "time_s") - v.at(r - 1, "time_s");
    const double expect = v.at(r, "waited_s") + std::ceil((v.at(r, "travel_time_s") + settle) / dt - 1e-9) * dt;
    EXPECT_NEAR(gap, expect, 1e-3) << "capture " << r;
    sum += expect;
  }
  // Hence the count: the gaps add up to the last capture's time, and the
  // captures go on until the part is done (the last one within one move of
  // the end).
  EXPECT_NEAR(sum, v.at(v.rows.size() - 1, "time_s"), 1e-2);
  EXPECT_LE(summary_->simulated_seconds - v.at(v.rows.size() - 1, "time_s"), 10.0);
  EXPECT_GE(v.column("predicted_ig"), 0);
  EXPECT_GE(v.column("points_observed"), 0);
}

void SmallRun::belief_file_layout() {
  const hid_t f = H5Fopen((dir_ / "run" / "belief.h5").string().c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  const auto dims = [&](const char* name) {
    std::vector<hsize_t> d(2, 0);
    const hid_t ds = H5Dopen2(f, name, H5P_DEFAULT);
    if (ds < 0) return std::vector<hsize_t>{};
    const hid_t sp = H5Dget_space(ds);
    d.resize(static_cast<size_t>(H5Sget_simple_extent_ndims(sp)));
    H5Sget_simple_extent_dims(sp, d.data(), nullptr);
    H5Sclose(sp);
    H5Dclose(ds);
    return d;
  };
  const geometry::AmPart part = geometry::make_am_part(config_->part);
  const auto N = static_cast<hsize_t>(part.points.size()), T = static_cast<hsize_t>(summary_->captures);
  EXPECT_EQ(dims("/control_points"), (std::vector<hsize_t>{N, 3}));
  EXPECT_EQ(dims("/times"), (std::vector<hsize_t>{T}));
  for (const char* name : {"/mean", "/std", "/truth"}) EXPECT_EQ(dims(name), (std::vector<hsize_t>{T, N})) << name;
  H5Fclose(f);
}

// The ground truth's cache: the key's directory when set, else the XDG
// user cache (an absolute $XDG_CACHE_HOME, else ~/.cache), whatever the
// working directory.
TEST(Run, GroundTruthCacheIsTheUsersByDefault) {
  const char* xdg0 = std::getenv("XDG_CACHE_HOME");
  const char* home0 = std::getenv("HOME");
  const std::string xdg_saved = xdg0 ? xdg0 : "", home_saved = home0 ? home0 : "";
  ScenarioConfig c;
  ::setenv("XDG_CACHE_HOME", "/x/cache", 1);
  ::setenv("HOME", "/home/u", 1);
  EXPECT_EQ(ground_truth_cache_dir(c), "/x/cache/fieldsense");
  ::setenv("XDG_CACHE_HOME", "relative/cache", 1);  // the XDG rule: not absolute, ignored
  EXPECT_EQ(ground_truth_cache_dir(c), "/home/u/.cache/fieldsense");
  ::unsetenv("XDG_CACHE_HOME");
  EXPECT_EQ(ground_truth_cache_dir(c), "/home/u/.cache/fieldsense");
  EXPECT_EQ(fs::path(ground_truth_cache_file(c)).parent_path(), fs::path("/home/u/.cache/fieldsense"));
  c.ground_truth.cache_dir = "/data/truths";
  EXPECT_EQ(ground_truth_cache_dir(c), "/data/truths");
  EXPECT_EQ(fs::path(ground_truth_cache_file(c)).parent_path(), fs::path("/data/truths"));
  if (xdg0) ::setenv("XDG_CACHE_HOME", xdg_saved.c_str(), 1);
  else ::unsetenv("XDG_CACHE_HOME");
  if (home0) ::setenv("HOME", home_saved.c_str(), 1);
}

// The final lines: the averages and the consistency after initialization;
// a run that ends before the initialization does, or soon after it, says
// why its averages are missing or not statistics.
TEST(Run, CommandEndsWithItsAveragesConsistencyAndShortRunNotes) {
  using testing::run;
  const fs::path dir = fs::temp_directory_path() / ("fieldsense_cli_short_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const auto small = [&](const std::string& end, const std::string& name) {
    return run({"run", std::string(fieldsense::build_paths::source_dir()) + "/configs/small.yaml", "-q", "-o", (dir / name).string(), "--set",
                "run.end_time=" + end, "--set", std::string("ground_truth.cache_dir=") + fieldsense::build_paths::truth_cache()});
  };
  const testing::CliResult full = small("40", "full");
  ASSERT_EQ(full.code, 0) << full.err;
  EXPECT_NE(full.out.find("after initialization: mean abs error"), std::string::npos) << full.out;
  EXPECT_NE(full.out.find("consistency after initialization: NEES/dof"), std::string::npos) << full.out;
  EXPECT_EQ(full.err.find("not statistics"), std::string::npos) << full.err;
  const testing::CliResult early = small("4", "early");
  ASSERT_EQ(early.code, 0) << early.err;
  EXPECT_NE(early.out.find("no averages after initialization"), std::string::npos) << early.out;
  EXPECT_EQ(early.out.find("nan"), std::string::npos) << early.out;
  EXPECT_NE(early.err.find("before the initialization period (the first active layers) ends at 16.8 s"), std::string::npos) << early.err;
  const testing::CliResult brief = small("20", "brief");
  ASSERT_EQ(brief.code, 0) << brief.err;
  EXPECT_NE(brief.err.find("cover only 3.1 s (16.8 to 19.9 s), fewer than 20 s: not statistics of the run; run longer (run.end_time ≥ 37 s)"),
            std::string::npos)
      << brief.err;
  std::ifstream md(dir / "brief" / "report.md");
  const std::string report((std::istreambuf_iterator<char>(md)), {});
  EXPECT_NE(report.find("**Too short:** the averages after initialization cover only 3.1 s"), std::string::npos) << report;
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
}

// One run per directory: a run into a directory another holds is refused
// before it touches a file; a directory that holds a run is not
// overwritten unless asked, and then the old run's files (its VTK series
// included) go; what is not a run's stays.
TEST(Run, RunDirectoryBelongsToOneRun) {
  const fs::path dir = fs::temp_directory_path() / ("fieldsense_rundir_test_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const ScenarioConfig config = load_scenario(std::string(fieldsense::build_paths::source_dir()) + "/configs/small.yaml",
                                              {std::string("ground_truth.cache_dir=") + fieldsense::build_paths::truth_cache(), "run.end_time=20"});
  std::ostringstream log;
  const auto truth = scenario_ground_truth(config, log, true);
  const auto message = [&](const RunControl& control) {
    try {
      run_experiment(config, dir.string(), truth, {}, {}, control);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  ASSERT_EQ(message({}), "");
  const std::string metrics = file_text(dir / "metrics.csv");
  std::ofstream(dir / "notes.txt") << "mine\n";
  std::ofstream(dir / "belief_09999.vtp") << "stale\n";
  EXPECT_NE(message({}).find("holds a complete run (summary.json); choose another -o, or --overwrite to replace it"), std::string::npos);
  EXPECT_EQ(file_text(dir / "metrics.csv"), metrics);  // untouched
  {
    const RunDirectoryLock other(dir.string());  // as if another process were writing there
    EXPECT_NE(message({}).find("another fieldsense run is writing there (pid "), std::string::npos);
    RunControl overwrite;
    overwrite.overwrite = true;
    EXPECT_NE(message(overwrite).find("another fieldsense run is writing there"), std::string::npos);
    EXPECT_THROW(check_run_directory(dir.string(), false, true), InputError);
  }
  EXPECT_EQ(file_text(dir / "metrics.csv"), metrics);
  RunControl overwrite;
  overwrite.overwrite = true;
  EXPECT_EQ(message(overwrite), "");
  EXPECT_EQ(file_text(dir / "metrics.csv"), metrics);  // the same run again
  EXPECT_FALSE(fs::exists(dir / "belief_09999.vtp"));   // the old series is gone
  EXPECT_EQ(file_text(dir / "notes.txt"), "mine\n");    // not a run's file
  // An interrupted run is pointed to --resume.
  RunControl stop;
  stop.until = 6, stop.overwrite = true;
  EXPECT_EQ(message(stop), "");
  check_run_directory(dir.string(), true, false);  // resumable: fine
  EXPECT_THROW(check_run_directory(dir.string(), false, false), InputError);
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
}

// A ground-truth table that does not describe the scenario is refused
// before the run writes anything, with the figures: a block's table for the
// small part (no material at most of its points), a simulation stopped
// before the run's end.
TEST(Run, AGroundTruthOfAnotherScenarioIsRefused) {
  const fs::path dir = fs::temp_directory_path() / ("fieldsense_wrongtruth_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const auto cli = [](const std::vector<std::string>& args) {
    const testing::CliResult r = testing::run(args);
    return std::make_pair(r.code, r.err);
  };
  const std::string small = std::string(fieldsense::build_paths::source_dir()) + "/configs/small.yaml";
  ASSERT_EQ(cli({"simulate", "--domain", "box", "--box-min", "0.1,0.1,0", "--box-max", "0.12,0.12,0.01", "--cell", "0.002", "--duration", "60",
                 "-q", "-o", (dir / "box.h5").string()})
                .first,
            0);
  auto r = cli({"run", small, "--set", "ground_truth.file=" + (dir / "box.h5").string(), "-q", "-o", (dir / "a").string()});
  EXPECT_EQ(r.first, 1);
  EXPECT_NE(r.second.find("box.h5: it has a temperature at 0 of the part's"), std::string::npos) << r.second;
  EXPECT_NE(r.second.find("its nodes do not describe this part"), std::string::npos) << r.second;
  EXPECT_FALSE(fs::exists(dir / "a" / "config.yaml"));
  ASSERT_EQ(cli({"simulate", small, "--until", "5", "-q", "-o", (dir / "early.h5").string()}).first, 0);
  r = cli({"run", small, "--set", "ground_truth.file=" + (dir / "early.h5").string(), "-q", "-o", (dir / "b").string()});
  EXPECT_EQ(r.first, 1);
  EXPECT_NE(r.second.find("early.h5: it ends at "), std::string::npos) << r.second;
  EXPECT_NE(r.second.find(", the run at 51.15 s"), std::string::npos) << r.second;
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
}

// A resume continues only under the config the run ran under: an edited
// config.yaml is refused (before any output is cut back), the original
// resumes.
TEST(Run, ResumeRefusesAnEditedConfig) {
  const fs::path dir = fs::temp_directory_path() / ("fieldsense_resume_edit_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const auto cli = [](const std::vector<std::string>& args) {
    const testing::CliResult r = testing::run(args);
    return std::make_pair(r.code, r.err);
  };
  ASSERT_EQ(cli({"run", std::string(fieldsense::build_paths::source_dir()) + "/configs/small.yaml", "--set",
                 std::string("ground_truth.cache_dir=") + fieldsense::build_paths::truth_cache(), "--set", "run.checkpoint_every=2", "--until", "25",
                 "-q", "-o", dir.string()})
                .first,
            0);
  ASSERT_TRUE(fs::exists(dir / "checkpoint.h5"));
  const std::string original = file_text(dir / "config.yaml"), metrics = file_text(dir / "metrics.csv");
  std::string edited = original;
  const size_t at = edited.find("  seed: 1");  // run.seed
  ASSERT_NE(at, std::string::npos);
  edited.replace(at, 9, "  seed: 2");
  std::ofstream(dir / "config.yaml", std::ios::trunc) << edited;
  const auto refused = cli({"run", "--resume", dir.string(), "-q"});
  EXPECT_EQ(refused.first, 1);
  EXPECT_NE(refused.second.find("config.yaml: changed since the checkpoint was written"), std::string::npos) << refused.second;
  EXPECT_EQ(file_text(dir / "metrics.csv"), metrics);  // nothing cut back
  std::ofstream(dir / "config.yaml", std::ios::trunc) << original;
  EXPECT_EQ(cli({"run", "--resume", dir.string(), "-q"}).first, 0);
  EXPECT_TRUE(fs::exists(dir / "summary.json"));
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
}

// A cached table that cannot be read is not simulated over in silence: it
// is moved aside with a message naming why, then simulated anew.
TEST(Run, AnUnreadableCachedTruthIsMovedAsideAndSaidSo) {
  const fs::path cache = fs::temp_directory_path() / ("fieldsense_badcache_" + std::to_string(::getpid()));
  fs::remove_all(cache);
  const ScenarioConfig config = load_scenario(std::string(fieldsense::build_paths::source_dir()) + "/configs/bunny.yaml",
                                              {"ground_truth.cache_dir=" + cache.string(), "part.control_point_spacing=0.024",
                                               "process.voxel=0.012", "part.duration=3"});
  const std::string file = ground_truth_cache_file(config);
  fs::create_directories(cache);
  std::ofstream(file) << "not an HDF5 file\n";
  std::ostringstream log;
  const auto truth = scenario_ground_truth(config, log, true);
  EXPECT_NE(log.str().find("the cached table " + file + " cannot be resumed ("), std::string::npos) << log.str();
  const std::string aside = file + ".unreadable-" + std::to_string(::getpid());
  EXPECT_NE(log.str().find("moved aside to " + aside + ", simulating it anew"), std::string::npos) << log.str();
  EXPECT_EQ(file_text(aside), "not an HDF5 file\n");
  EXPECT_GE(truth->end_time(), 3.0);  // simulated anew: the spot's whole path (25.8 s here, longer than part.duration)
  EXPECT_TRUE(process::TableGroundTruth(file).complete());
  if (!::testing::Test::HasFailure()) fs::remove_all(cache);
}

TEST(Run, SmallConfigEndToEnd) {
  SmallRun r;
  r.dir_ = fs::temp_directory_path() / ("fieldsense_run_test_" + std::to_string(::getpid()));
  fs::remove_all(r.dir_);
  fs::create_directories(r.dir_);
  ScenarioConfig config = load_scenario(std::string(fieldsense::build_paths::source_dir()) + "/configs/small.yaml",
                                        {std::string("ground_truth.cache_dir=") + fieldsense::build_paths::truth_cache()});
  std::ostringstream log;
  const auto truth = scenario_ground_truth(config, log, true);
  RunSummary summary = run_experiment(config, (r.dir_ / "run").string(), truth);
  r.config_ = &config;
  r.summary_ = &summary;
  {
    SCOPED_TRACE("run directory");
    r.writes_the_run_directory();
  }
  {
    SCOPED_TRACE("metrics.csv");
    r.metrics_columns_time_dimension_and_errors();
  }
  {
    SCOPED_TRACE("views.csv");
    r.captures_follow_the_travel_times();
  }
  {
    SCOPED_TRACE("belief.h5");
    r.belief_file_layout();
  }
  {
    // calibrate on the same truth: every residual lands in exactly one bin
    // of each split, and the bins' count-weighted intensities add up to
    // the overall one; every point of the part enters the state once.
    SCOPED_TRACE("calibrate");
    const NoiseCalibration c = calibrate_noise(config, *truth);
    ASSERT_GT(c.residuals, 1000);
    for (const auto* bins : {&c.by_distance, &c.by_age}) {
      long count = 0;
      double q = 0;
      for (const auto& b : *bins) count += b.count, q += b.q * static_cast<double>(b.count);
      EXPECT_EQ(count, c.residuals);
      EXPECT_NEAR(q / static_cast<double>(count), c.process_noise, 1e-9 * c.process_noise);
    }
    const geometry::AmPart part = geometry::make_am_part(config.part);
    EXPECT_GT(c.entering, part.points.size() / 2);
    EXPECT_LE(c.entering, part.points.size());
    EXPECT_GT(c.torch_fit_noise, 0);
    EXPECT_TRUE(std::isfinite(c.residual_mean));
  }
  if (!::testing::Test::HasFailure()) fs::remove_all(r.dir_);
}

// The resume criterion: a run stopped mid-way (here at a virtual time
// between two checkpoints, with a torn last line as a kill would leave) and
// resumed writes exactly what the uninterrupted run with the same seed
// writes — metrics, views and belief.h5 bit for bit, the same summary.

std::vector<double> h5_doubles(const fs::path& file, const char* name) {
  const hid_t f = H5Fopen(file.string().c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f < 0) return {};
  const hid_t d = H5Dopen2(f, name, H5P_DEFAULT);
  const hid_t sp = H5Dget_space(d);
  std::vector<double> v(static_cast<size_t>(H5Sget_simple_extent_npoints(sp)));
  if (!v.empty()) H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
  H5Sclose(sp), H5Dclose(d), H5Fclose(f);
  return v;
}

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

// The model's next step computed on a second thread while the filter
// predicts, and each step's row computed from a snapshot of the belief
// while the next step is predicted (RunControl::pipeline, the default),
// give the serial order's numbers, bit for bit.
TEST(Run, PipelinedStepsEqualTheSerialOrder) {
  const fs::path dir = fs::temp_directory_path() / ("fieldsense_pipeline_test_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const ScenarioConfig config = load_scenario(std::string(fieldsense::build_paths::source_dir()) + "/configs/small.yaml",
                                              {std::string("ground_truth.cache_dir=") + fieldsense::build_paths::truth_cache(), "run.end_time=30"});
  std::ostringstream log;
  const auto truth = scenario_ground_truth(config, log, true);
  RunControl serial;
  serial.pipeline = false;
  RunControl pipelined;
  pipelined.overlap_rows_from = 0;  // every row overlapped (the small state is below the default)
  const RunSummary a = run_experiment(config, (dir / "serial").string(), truth, {}, {}, serial);
  const RunSummary b = run_experiment(config, (dir / "pipelined").string(), truth, {}, {}, pipelined);
  ASSERT_TRUE(a.complete && b.complete);
  EXPECT_GT(a.steps, 150);
  EXPECT_GT(a.captures, 3);
  EXPECT_EQ(b.steps, a.steps);
  EXPECT_EQ(b.captures, a.captures);
  EXPECT_EQ(file_text(dir / "pipelined" / "metrics.csv"), file_text(dir / "serial" / "metrics.csv"));
  EXPECT_EQ(file_text(dir / "pipelined" / "views.csv"), file_text(dir / "serial" / "views.csv"));
  fs::remove_all(dir);
}

// sensing.correlation_time: the same fixed camera with and without
// persistent errors reads the same points at the same times; a point's
// first reading counts in full (the first capture's predicted innovation
// spread is the same), each re-reading less, so the belief stays wider
// (with the noise as configured: learned, it would differ between them).
TEST(Run, PersistentReadingsWeighLessWhenReadAgain) {
  const fs::path base = fs::temp_directory_path() / ("fieldsense_persistent_test_" + std::to_string(::getpid()));
  fs::remove_all(base);
  RunSummary summary[2];
  Csv views[2];
  for (int k = 0; k < 2; ++k) {
    const ScenarioConfig config = load_scenario(std::string(fieldsense::build_paths::source_dir()) + "/configs/small.yaml",
                                                {std::string("ground_truth.cache_dir=") + fieldsense::build_paths::truth_cache(), "run.end_time=25",
                                                 "run.policy=fixed", "model.adaptive=false", std::string("sensing.correlation_time=") + (k ? "5" : "0")});
    std::ostringstream log;
    summary[k] = run_experiment(config, (base / std::to_string(k)).string(), scenario_ground_truth(config, log, true));
    ASSERT_TRUE(summary[k].complete);
    views[k] = read_csv(base / std::to_string(k) / "views.csv");
  }
  ASSERT_EQ(views[0].rows.size(), views[1].rows.size());
  ASSERT_GE(views[0].rows.size(), 5u);
  size_t first = 0;  // the first capture that measures anything
  while (first < views[0].rows.size() && std::isnan(views[0].at(first, "predicted_rms_K"))) ++first;
  ASSERT_LT(first + 4, views[0].rows.size());
  EXPECT_NEAR(views[1].at(first, "predicted_rms_K"), views[0].at(first, "predicted_rms_K"), 1e-9);
  EXPECT_EQ(views[1].at(first, "points_measured"), views[0].at(first, "points_measured"));
  int wider = 0;
  for (size_t r = first + 1; r < views[0].rows.size(); ++r) {
    EXPECT_EQ(views[1].at(r, "time_s"), views[0].at(r, "time_s"));
    const double a = views[0].at(r, "predicted_rms_K"), b = views[1].at(r, "predicted_rms_K");
    EXPECT_EQ(std::isnan(a), std::isnan(b)) << "capture " << r + 1;  // nothing measured in both
    if (std::isnan(a)) continue;
    EXPECT_GE(b, a * (1 - 1e-12)) << "capture " << r + 1;
    wider += b > a * 1.01;
  }
  EXPECT_GE(wider, 3);
  EXPECT_GT(summary[1].mean_var, summary[0].mean_var);
  fs::remove_all(base);
}

// Static cameras (run.static_views): one at the very view the fixed robot
// camera holds sees what it sees, so it adds as many readings at every
// capture (a saturated pixel aside); the capture times stay, the variance
// falls. A view beyond planning.fixed_search is refused, naming the key.
TEST(Run, StaticCamerasAddTheirReadingsToTheUpdate) {
  const fs::path base = fs::temp_directory_path() / ("fieldsense_static_test_" + std::to_string(::getpid()));
  fs::remove_all(base);
  const std::string cfg = std::string(fieldsense::build_paths::source_dir()) + "/configs/small.yaml";
  const std::string cache = std::string("ground_truth.cache_dir=") + fieldsense::build_paths::truth_cache();
  RunSummary summary[2];
  Csv views[2];
  for (int k = 0; k < 2; ++k) {
    const ScenarioConfig config = load_scenario(cfg, {cache, "run.end_time=25", "run.policy=fixed", "planning.fixed_view=2",
                                                      k ? "run.static_views=[2]" : "run.static_views=[]"});
    std::ostringstream log;
    summary[k] = run_experiment(config, (base / std::to_string(k)).string(), scenario_ground_truth(config, log, true));
    ASSERT_TRUE(summary[k].complete);
    views[k] = read_csv(base / std::to_string(k) / "views.csv");
  }
  ASSERT_EQ(views[0].rows.size(), views[1].rows.size());
  long added = 0;
  for (size_t r = 0; r < views[1].rows.size(); ++r) {
    EXPECT_EQ(views[1].at(r, "time_s"), views[0].at(r, "time_s"));
    EXPECT_EQ(views[0].at(r, "static_points_measured"), 0);
    EXPECT_NEAR(views[1].at(r, "static_points_measured"), views[1].at(r, "points_measured"), views[1].at(r, "points_saturated") + 2) << r;
    added += static_cast<long>(views[1].at(r, "static_points_measured"));
  }
  EXPECT_GT(added, 100);
  EXPECT_LT(summary[1].mean_var, summary[0].mean_var);
  try {
    load_scenario(cfg, {"run.static_views=[0, 40]", "planning.fixed_search=12"});
    ADD_FAILURE() << "a static view beyond planning.fixed_search was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("run.static_views[1] = 40: must be < planning.fixed_search = 12"), std::string::npos) << e.what();
  }
  try {
    load_scenario(cfg, {"run.static_views=[top]"});
    ADD_FAILURE() << "a non-integer static view was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("run.static_views[0] = 'top': expected an integer"), std::string::npos) << e.what();
  }
  if (!::testing::Test::HasFailure()) fs::remove_all(base);
}

// Captures on the move (camera.moving_capture_period): every such frame is
// at the period's filter steps after the move's start, from the camera pose
// forward kinematics gives for the joints the moveJ trapezoid has at that
// instant (computed here from the move's ends, the settled captures before
// and after it); the settled capture comes as it would without them.
TEST(Run, CapturesOnTheMoveUseThePoseAtTheirInstant) {
  const fs::path dir = fs::temp_directory_path() / ("fieldsense_moving_test_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const ScenarioConfig config = load_scenario(std::string(fieldsense::build_paths::source_dir()) + "/configs/small.yaml",
                                              {std::string("ground_truth.cache_dir=") + fieldsense::build_paths::truth_cache(),
                                               "run.end_time=40", "run.policy=max_uncertainty", "camera.moving_capture_period=0.3"});
  std::ostringstream log;
  const auto truth = scenario_ground_truth(config, log, true);
  const RunSummary summary = run_experiment(config, dir.string(), truth);
  ASSERT_TRUE(summary.complete);
  const Csv v = read_csv(dir / "views.csv");
  ASSERT_GE(v.column("moving"), 0);
  const robot::EmulatedUrOptions ro = robot_options(config, *make_scenario_part(config));
  const robot::UrModel model = robot::UrModel::by_name(ro.model);
  const double dt = config.model.dt, speed = ro.limits.joint_speed, accel = ro.limits.joint_accel;
  const auto joints = [&](size_t r) {
    robot::Joints q;
    for (size_t i = 0; i < 6; ++i) q[i] = v.at(r, "q" + std::to_string(i + 1));
    return q;
  };
  int checked = 0, moving = 0;
  constexpr size_t kNone = static_cast<size_t>(-1);
  size_t settled = kNone;  // the last capture after a move (the arm at rest there)
  for (size_t r = 0; r < v.rows.size(); ++r) {
    if (v.at(r, "moving") == 0) {
      settled = r;
      continue;
    }
    ++moving;
    // The pose is forward kinematics of the joints logged with it.
    const robot::Joints q = joints(r);
    const Eigen::Isometry3d X = ro.X_WBase * robot::forward_kinematics(model, q) * ro.X_FlangeCamera;
    EXPECT_NEAR((X.translation() - Eigen::Vector3d(v.at(r, "x_m"), v.at(r, "y_m"), v.at(r, "z_m"))).norm(), 0, 1e-5) << "capture " << r;
    EXPECT_NEAR((robot::rotation_vector(X.linear()) - Eigen::Vector3d(v.at(r, "rx"), v.at(r, "ry"), v.at(r, "rz"))).norm(), 0, 1e-5);
    if (settled == kNone) continue;  // on the first move, from the home posture
    // The move's end: the next settled capture.
    size_t end = r;
    while (end < v.rows.size() && v.at(end, "moving") != 0) ++end;
    if (end == v.rows.size()) break;  // the run ended on the way
    const robot::Joints q0 = joints(settled), q1 = joints(end);
    double lead = 0;
    for (size_t i = 0; i < 6; ++i) lead = std::max(lead, std::abs(q1[i] - q0[i]));
    const double T = v.at(r, "travel_time_s");
    const bool direct = std::abs(T - robot::trapezoid_time(lead, speed, accel)) < 1e-6;  // no via points
    // The move starts at the settled capture (planning takes no virtual time).
    // (Any wait for a reachable view comes before it: the move's first frame logs it.)
    const double waited = v.at(settled + 1, "waited_s");
    const double t0 = v.at(settled, "time_s") + waited, s = v.at(r, "time_s") - t0;
    const double steps = s / dt;
    EXPECT_GT(s, 0);
    EXPECT_LT(s, T);
    if (r == settled + 1) {
      EXPECT_NEAR(steps, 2, 1e-3) << "the first frame on the way, one period (2 steps) after the start";
    } else {
      EXPECT_NEAR(v.at(r, "time_s") - v.at(r - 1, "time_s"), 2 * dt, 1e-3);
    }
    if (!direct) continue;
    // The trapezoid by hand: accelerate, cruise, brake.
    const double peak = std::min(speed, std::sqrt(lead * accel)), ramp = peak / accel;
    const double d = s <= ramp ? 0.5 * accel * s * s
                   : s <= T - ramp ? 0.5 * accel * ramp * ramp + peak * (s - ramp)
                                   : lead - 0.5 * accel * (T - s) * (T - s);
    for (size_t i = 0; i < 6; ++i) EXPECT_NEAR(q[i], q0[i] + d / lead * (q1[i] - q0[i]), 1e-5) << "capture " << r << ", joint " << i;
    // Truly on the way: away from both ends.
    const Eigen::Vector3d p0 = (ro.X_WBase * robot::forward_kinematics(model, q0) * ro.X_FlangeCamera).translation();
    const Eigen::Vector3d p1 = (ro.X_WBase * robot::forward_kinematics(model, q1) * ro.X_FlangeCamera).translation();
    if ((p1 - p0).norm() > 0.05) {
      EXPECT_GT((X.translation() - p0).norm(), 1e-3);
      EXPECT_GT((X.translation() - p1).norm(), 1e-3);
    }
    ++checked;
  }
  EXPECT_GE(moving, 5);
  EXPECT_GE(checked, 3);
  // They measure and update: points mapped on the way.
  double measured = 0;
  for (size_t r = 0; r < v.rows.size(); ++r)
    if (v.at(r, "moving") != 0) measured += v.at(r, "points_measured");
  EXPECT_GT(measured, 0);
  fs::remove_all(dir);
}

TEST(Run, ResumeEqualsAnUninterruptedRun) {
  const fs::path dir = fs::temp_directory_path() / ("fieldsense_resume_test_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  // The low-rank filter at a looser tolerance: its increments dominate the
  // test's time, and resuming is as exact at any tolerance.
  for (const auto& [kind, policy, extra] :
       {std::tuple{"sparse", "max_information", ""}, std::tuple{"dense", "random", ""},
        std::tuple{"ensemble", "max_information", ""}, std::tuple{"lowrank", "max_information", "filter.lowrank_tolerance=1e-3"},
        std::tuple{"sparse", "information_rate", "run.static_views=[0, 3]"}}) {
    SCOPED_TRACE(std::string(kind) + " filter, policy " + policy + " " + extra);
    std::vector<std::string> overrides{std::string("ground_truth.cache_dir=") + fieldsense::build_paths::truth_cache(),
                                       std::string("filter.kind=") + kind, std::string("run.policy=") + policy,
                                       "run.checkpoint_every=4"};
    if (*extra) overrides.emplace_back(extra);
    const ScenarioConfig config =
        load_scenario(std::string(fieldsense::build_paths::source_dir()) + "/configs/small.yaml", overrides);
    std::ostringstream log;
    const auto truth = scenario_ground_truth(config, log, true);
    const std::string tag = std::string(kind) + (*extra == 'r' ? "_static" : "");
    const fs::path full = dir / (tag + "_full"), part = dir / (tag + "_part");
    const RunSummary a = run_experiment(config, full.string(), truth);
    ASSERT_TRUE(a.complete);
    EXPECT_FALSE(fs::exists(full / "checkpoint.h5"));  // removed when complete
    const RunSummary stopped = run_experiment(config, part.string(), truth, {}, {}, RunControl{false, 26.0});
    ASSERT_FALSE(stopped.complete);
    EXPECT_NEAR(stopped.simulated_seconds, 26.0, config.model.dt);
    EXPECT_FALSE(fs::exists(part / "summary.json"));
    ASSERT_TRUE(fs::exists(part / "checkpoint.h5"));
    // Captures after the last checkpoint exist, so resuming must cut them.
    ASSERT_GT(stopped.captures, 4);
    EXPECT_NE(stopped.captures % 4, 0) << "the stop falls on a checkpoint: pick another --until";
    std::ofstream(part / "metrics.csv", std::ios::app) << "26.15,12";  // a torn row
    // Resumed with the config reloaded from the run directory, as `run --resume` does.
    const ScenarioConfig again = load_scenario((part / "config.yaml").string());
    const RunSummary b = run_experiment(again, part.string(), truth, {}, {}, RunControl{true, 0});
    ASSERT_TRUE(b.complete);
    EXPECT_EQ(b.captures, a.captures);
    EXPECT_EQ(b.steps, a.steps);
    EXPECT_EQ(b.simulated_seconds, a.simulated_seconds);
    EXPECT_EQ(b.mean_abs_err_ext, a.mean_abs_err_ext);
    EXPECT_EQ(b.mean_abs_err_int, a.mean_abs_err_int);
    EXPECT_EQ(b.mean_var, a.mean_var);
    EXPECT_EQ(file_text(part / "metrics.csv"), file_text(full / "metrics.csv"));
    EXPECT_EQ(file_text(part / "views.csv"), file_text(full / "views.csv"));
    EXPECT_EQ(file_text(part / "belief.pvd"), file_text(full / "belief.pvd"));
    for (const char* name : {"/times", "/mean", "/std", "/truth"})
      EXPECT_TRUE(same_bits(h5_doubles(part / "belief.h5", name), h5_doubles(full / "belief.h5", name))) << name;
    EXPECT_FALSE(fs::exists(part / "checkpoint.h5"));
    // A complete run is not resumed.
    EXPECT_THROW(run_experiment(again, part.string(), truth, {}, {}, RunControl{true, 0}), InputError);
  }
  // A damaged checkpoint is named, with what is wrong in it; nothing is written.
  {
    const ScenarioConfig config = load_scenario(std::string(fieldsense::build_paths::source_dir()) + "/configs/small.yaml",
                                                {std::string("ground_truth.cache_dir=") + fieldsense::build_paths::truth_cache(), "run.checkpoint_every=4"});
    std::ostringstream log;
    const auto truth = scenario_ground_truth(config, log, true);
    const fs::path bad = dir / "damaged";
    run_experiment(config, bad.string(), truth, {}, {}, RunControl{false, 33.0});
    const std::string metrics = file_text(bad / "metrics.csv");
    const auto message = [&] {
      try {
        run_experiment(config, bad.string(), truth, {}, {}, RunControl{true, 0});
      } catch (const InputError& e) {
        return std::string(e.what());
      }
      return std::string("no error");
    };
    std::ofstream(bad / "checkpoint.h5", std::ios::trunc) << "not HDF5";
    std::string m = message();
    EXPECT_NE(m.find("checkpoint.h5: not an HDF5 file"), std::string::npos) << m;
    // An HDF5 file with the right format attribute but no datasets.
    const hid_t f = H5Fcreate((bad / "checkpoint.h5").string().c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    const hid_t t = H5Tcopy(H5T_C_S1);
    H5Tset_size(t, 25);
    const hid_t sp = H5Screate(H5S_SCALAR);
    const hid_t a = H5Acreate2(f, "format", t, sp, H5P_DEFAULT, H5P_DEFAULT);
    H5Awrite(a, t, "fieldsense-run-checkpoint");
    H5Aclose(a), H5Sclose(sp), H5Tclose(t), H5Fclose(f);
    m = message();
    EXPECT_NE(m.find("checkpoint.h5: dataset t is missing"), std::string::npos) << m;
    EXPECT_EQ(file_text(bad / "metrics.csv"), metrics);  // the outputs so far stay as they were
  }
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
}

// SIGINT/SIGTERM reach the loop as a stop request: the run stops at the
// next step with its rows flushed and resumes to the uninterrupted result
// (the executable's handlers: tests/stop_signal.sh). A belief.h5 damaged
// meanwhile is named on resuming.
TEST(Run, AStopRequestEndsTheRunResumably) {
  const fs::path dir = fs::temp_directory_path() / ("fieldsense_stop_test_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const ScenarioConfig config = load_scenario(build_paths::source_dir() + "/configs/small.yaml",
                                              {"ground_truth.cache_dir=" + build_paths::truth_cache(), "run.checkpoint_every=2"});
  std::ostringstream log;
  const auto truth = scenario_ground_truth(config, log, true);
  const RunSummary full = run_experiment(config, (dir / "full").string(), truth);
  ASSERT_TRUE(full.complete);
  clear_stop_request();
  double asked_at = -1;
  const RunSummary stopped = run_experiment(config, (dir / "part").string(), truth, [&](double t, double, const std::string&) {
    if (t >= 30 && asked_at < 0) asked_at = t, request_stop(SIGINT);
  });
  clear_stop_request();
  ASSERT_FALSE(stopped.complete);
  EXPECT_EQ(stopped.stop_signal, SIGINT);
  EXPECT_NEAR(stopped.simulated_seconds, asked_at, 1e-9) << "stops at the step the request came in";
  EXPECT_GT(stopped.checkpoint_time, 0.0);
  EXPECT_LE(stopped.checkpoint_time, stopped.simulated_seconds);
  EXPECT_FALSE(fs::exists(dir / "part" / "summary.json"));
  // The rows up to the stop are on disk, each one whole.
  const std::string rows = file_text(dir / "part" / "metrics.csv");
  ASSERT_FALSE(rows.empty());
  EXPECT_EQ(rows.back(), '\n');
  EXPECT_EQ(file_text(dir / "full" / "metrics.csv").substr(0, rows.size()), rows);
  // Resumed, it is the uninterrupted run.
  fs::copy(dir / "part", dir / "damaged", fs::copy_options::recursive);
  const RunSummary resumed = run_experiment(load_scenario((dir / "part" / "config.yaml").string()), (dir / "part").string(), truth, {}, {},
                                            RunControl{true, 0});
  ASSERT_TRUE(resumed.complete);
  EXPECT_EQ(resumed.stop_signal, 0);
  EXPECT_EQ(file_text(dir / "part" / "metrics.csv"), file_text(dir / "full" / "metrics.csv"));
  EXPECT_EQ(file_text(dir / "part" / "views.csv"), file_text(dir / "full" / "views.csv"));
  // A belief.h5 cut short in the meantime: named, nothing else touched.
  const fs::path belief = dir / "damaged" / "belief.h5";
  fs::resize_file(belief, fs::file_size(belief) / 3);
  const std::string metrics = file_text(dir / "damaged" / "metrics.csv");
  try {
    run_experiment(config, (dir / "damaged").string(), truth, {}, {}, RunControl{true, 0});
    ADD_FAILURE() << "a damaged belief.h5 was resumed";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find((dir / "damaged" / "belief.h5").string()), std::string::npos) << e.what();
  }
  EXPECT_EQ(file_text(dir / "damaged" / "metrics.csv"), metrics);
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
}

// The large-mesh experiment, coarse: configs/bunny.yaml with 12 mm control
// points and 6 mm voxels over 14 s, every point in the state — the whole
// pipeline on a mesh part (mesh ground truth, mesh heat model,
// surface/interior metrics).
TEST(Run, BunnyMeshPartEndToEnd) {
  const fs::path dir = fs::temp_directory_path() / ("fieldsense_bunny_test_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const ScenarioConfig config =
      load_scenario(std::string(fieldsense::build_paths::source_dir()) + "/configs/bunny.yaml",
                    {std::string("ground_truth.cache_dir=") + fieldsense::build_paths::truth_cache(), "part.control_point_spacing=0.012",
                     "process.voxel=0.006", "part.duration=14", "run.end_time=14", "model.active_radius=0"});
  ASSERT_EQ(config.part_kind, PartKind::kMesh);
  ASSERT_TRUE(fs::path(config.mesh.file).is_absolute()) << config.mesh.file;  // resolved against configs/
  std::ostringstream log;
  const auto truth = scenario_ground_truth(config, log, true);
  const RunSummary s = run_experiment(config, dir.string(), truth);
  ASSERT_TRUE(s.complete);
  EXPECT_NEAR(s.simulated_seconds, 14.0, config.model.dt);
  ASSERT_GE(s.captures, 2);
  for (const char* f : {"config.yaml", "metrics.csv", "views.csv", "belief.h5", "belief.pvd", "summary.json", "figure.png"})
    EXPECT_TRUE(fs::exists(dir / f)) << f;
  const Csv m = read_csv(dir / "metrics.csv");
  ASSERT_GT(m.rows.size(), 40u);
  // Every control point is in the state from the first step on.
  const int n = static_cast<int>(m.at(0, "n_active"));
  EXPECT_GT(n, 200);
  for (size_t r = 0; r < m.rows.size(); ++r) EXPECT_EQ(static_cast<int>(m.at(r, "n_active")), n) << r;
  // Errors finite everywhere. A capture pulls the points it measures
  // towards the camera's values: the exterior error after it (the row
  // before is the prediction to the same time) is no worse than before by
  // more than the measurements' own error, which for a prior already
  // within a kelvin or two of the truth can be larger than the prior's.
  const Csv v = read_csv(dir / "views.csv");
  int captures = 0;
  for (size_t r = 1; r < m.rows.size(); ++r) {
    EXPECT_TRUE(std::isfinite(m.at(r, "mean_abs_err_ext_K")) && std::isfinite(m.at(r, "mean_abs_err_int_K"))) << r;
    if (m.at(r, "measured") == 1) {
      ASSERT_LT(static_cast<size_t>(captures), v.rows.size());
      const double measurement_rms = v.at(static_cast<size_t>(captures), "measurement_error_rms_K");
      ++captures;
      EXPECT_LT(measurement_rms, 5.0) << "capture " << captures;
      EXPECT_LE(m.at(r, "mean_abs_err_ext_K"), m.at(r - 1, "mean_abs_err_ext_K") + measurement_rms)
          << "capture at row " << r;
    }
  }
  EXPECT_EQ(captures, s.captures);
  // The NEES marginalizes the points the truth does not cover: finite in
  // every row, with that many fewer degrees of freedom.
  int short_rows = 0;
  for (size_t r = 0; r < m.rows.size(); ++r) {
    EXPECT_TRUE(std::isfinite(m.at(r, "nees")) && m.at(r, "nees") > 0) << "row " << r;
    EXPECT_LE(m.at(r, "nees_dof"), n) << r;
    EXPECT_GT(m.at(r, "nees_dof"), 0.95 * n) << r;
    short_rows += m.at(r, "nees_dof") < n;
  }
  std::printf("bunny (coarse): NEES over fewer than all %d points in %d of %zu rows\n", n, short_rows, m.rows.size());
  // The voxelized truth covers almost every control point (thin features
  // the 6 mm cells miss have none: their errors skip them).
  const std::vector<double> tr = h5_doubles(dir / "belief.h5", "/truth");
  ASSERT_EQ(static_cast<long>(tr.size()), s.captures * n);
  long finite = 0;
  for (double t : tr) finite += std::isfinite(t) ? 1 : 0;
  EXPECT_GT(static_cast<double>(finite), 0.95 * static_cast<double>(tr.size()));
  const nlohmann::json j = nlohmann::json::parse(std::ifstream(dir / "summary.json"));
  std::printf("bunny (coarse): %d points, %ld captures, mean abs error %.2f K ext / %.2f K int, max %.1f / %.1f K\n", n, s.captures,
              j["after_initialization"]["mean_abs_err_ext_K"].get<double>(), j["after_initialization"]["mean_abs_err_int_K"].get<double>(),
              j["after_initialization"]["max_abs_err_ext_K"].get<double>(), j["after_initialization"]["max_abs_err_int_K"].get<double>());
  EXPECT_LT(j["after_initialization"]["mean_abs_err_ext_K"].get<double>(), 30.0);
  for (size_t r = 0; r < v.rows.size(); ++r) {
    EXPECT_GT(v.at(r, "points_measured"), 10) << r;
    EXPECT_EQ(v.at(r, "points_saturated"), 0) << r;  // the bunny's camera range covers it
    EXPECT_LE(v.at(r, "points_measured") + v.at(r, "points_saturated"), v.at(r, "points_observed")) << r;
  }
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
}

// The estimated region on the coarse bunny (model.active_radius): the state
// follows the spot, the outputs carry NaN outside it, and a run stopped and
// resumed equals the uninterrupted one (the checkpoint holds the points'
// last estimates outside the state).
TEST(Run, BunnyRegionFollowsTheSpotAndResumes) {
  const fs::path dir = fs::temp_directory_path() / ("fieldsense_bunny_region_test_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const ScenarioConfig config =
      load_scenario(std::string(fieldsense::build_paths::source_dir()) + "/configs/bunny.yaml",
                    {std::string("ground_truth.cache_dir=") + fieldsense::build_paths::truth_cache(), "part.control_point_spacing=0.012",
                     "process.voxel=0.006", "part.duration=14", "run.end_time=14", "model.active_radius=0.03",
                     "model.active_hold=3", "run.checkpoint_every=1"});
  std::ostringstream log;
  const auto truth = scenario_ground_truth(config, log, true);
  const fs::path full = dir / "full", part = dir / "part";
  const RunSummary a = run_experiment(config, full.string(), truth);
  ASSERT_TRUE(a.complete);
  ASSERT_GE(a.captures, 3);
  const int points = static_cast<int>(h5_doubles(full / "belief.h5", "/control_points").size() / 3);
  const Csv m = read_csv(full / "metrics.csv");
  int lo = points, hi = 0;
  for (size_t r = 0; r < m.rows.size(); ++r) {
    const int n = static_cast<int>(m.at(r, "n_active"));
    lo = std::min(lo, n), hi = std::max(hi, n);
    if (n > 0) {
      EXPECT_TRUE(std::isfinite(m.at(r, "mean_abs_err_ext_K")) && std::isfinite(m.at(r, "nees"))) << r;
    }
  }
  std::printf("bunny region: %d to %d of %d points in the state, %ld captures\n", lo, hi, points, a.captures);
  EXPECT_GT(lo, 0);
  EXPECT_LT(hi, points / 2);
  EXPECT_LT(lo, hi);  // it moves with the spot
  // belief.h5: NaN outside the state, numbers inside.
  const std::vector<double> mean = h5_doubles(full / "belief.h5", "/mean");
  ASSERT_EQ(static_cast<long>(mean.size()), a.captures * points);
  long finite = 0;
  for (double v : mean) finite += std::isfinite(v);
  EXPECT_GT(finite, 0);
  EXPECT_LT(finite, static_cast<long>(mean.size()) / 2);
  // Stopped after the second capture's checkpoint, resumed.
  const RunSummary stopped = run_experiment(config, part.string(), truth, {}, {}, RunControl{false, 9.0});
  ASSERT_FALSE(stopped.complete);
  ASSERT_GE(stopped.captures, 1);
  const RunSummary b = run_experiment(load_scenario((part / "config.yaml").string()), part.string(), truth, {}, {},
                                      RunControl{true, 0});
  ASSERT_TRUE(b.complete);
  EXPECT_EQ(b.captures, a.captures);
  EXPECT_EQ(file_text(part / "metrics.csv"), file_text(full / "metrics.csv"));
  EXPECT_EQ(file_text(part / "views.csv"), file_text(full / "views.csv"));
  EXPECT_TRUE(same_bits(h5_doubles(part / "belief.h5", "/mean"), mean));
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
}

}  // namespace
}  // namespace fieldsense::runner
