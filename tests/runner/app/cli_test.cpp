// Reference: the exit-code contract in fieldsense/runner/cli.h.
#include "build_paths.h"
#include "cli_runner.h"
#include "fieldsense/runner/cli.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <unistd.h>

#include "fieldsense/runner/experiment/experiment.h"
#include "fieldsense/runner/experiment/scenario_config.h"
#include "fieldsense/runner/process/ground_truth.h"

namespace fieldsense::runner {
namespace {

using testing::run;
using Result = testing::CliResult;

TEST(Cli, VersionNamesBlasAndThreads) {
  const Result r = run({"--version"});
  EXPECT_EQ(r.code, kExitOk);
  EXPECT_NE(r.out.find("fieldsense " FIELDSENSE_EXPECTED_VERSION), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("BLAS: OpenBLAS"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("OpenMP:"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("commit "), std::string::npos) << r.out;
}

TEST(Cli, HelpExitsZero) {
  const Result r = run({"--help"});
  EXPECT_EQ(r.code, kExitOk);
  EXPECT_NE(r.out.find("--version"), std::string::npos);
}

// `inspect keys` prints one Markdown row per config key, from the option
// structs' own lists: as many rows as keys, defaults and ranges as the
// code states them.
TEST(Cli, InspectKeysPrintsEveryKeyWithDefaultAndRange) {
  const Result r = run({"inspect", "keys"});
  ASSERT_EQ(r.code, kExitOk) << r.err;
  long rows = 0;
  std::istringstream lines(r.out);
  for (std::string line; std::getline(lines, line);) rows += line.rfind("| `", 0) == 0 ? 1 : 0;
  EXPECT_EQ(rows, static_cast<long>(scenario_keys().size()));
  EXPECT_NE(r.out.find("| `model.dt` | 0.15 | 1e-6–100 |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| `filter.kind` | `sparse` | `sparse`, `dense`, `ensemble`, `lowrank` |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| `planning.standoff` | 0.3 | (0, 2] |"), std::string::npos) << r.out;
}

TEST(Cli, UnknownSubcommandIsUsageError) {
  const Result r = run({"frobnicate"});
  EXPECT_EQ(r.code, kExitUsage);
  EXPECT_NE(r.err.find("unknown command 'frobnicate'; the commands: calibrate, compare"), std::string::npos) << r.err;
  const Result typo = run({"rn", "configs/small.yaml"});
  EXPECT_EQ(typo.code, kExitUsage);
  EXPECT_NE(typo.err.find("unknown command 'rn' (did you mean 'run'?)"), std::string::npos) << typo.err;
}

TEST(Cli, UnknownOptionIsUsageError) {
  const Result r = run({"--frobnicate"});
  EXPECT_EQ(r.code, kExitUsage);
  EXPECT_NE(r.err.find("--frobnicate"), std::string::npos) << r.err;
}

TEST(Cli, RunResumeNamesWhatIsWrong) {
  // Not a run directory.
  Result r = run({"run", "--resume", "/nonexistent/fieldsense-run"});
  EXPECT_EQ(r.code, kExitError);
  EXPECT_NE(r.err.find("/nonexistent/fieldsense-run"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("config.yaml"), std::string::npos) << r.err;
  // The run's own config is used: a CONFIG or --set beside --resume is refused.
  r = run({"run", "--resume", "/tmp", "--set", "run.seed=2"});
  EXPECT_EQ(r.code, kExitError);
  EXPECT_NE(r.err.find("not allowed"), std::string::npos) << r.err;
}

TEST(Cli, SimulateAMeshConfigWritesTheTableItsRunCaches) {
  // `fieldsense simulate CONFIG` of a mesh scenario simulates its mesh (it
  // used to build the AM part from the config's AM keys and fail on them):
  // the table is the one `fieldsense run` simulates and caches.
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("fieldsense_cli_simulate_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const std::string config_file = std::string(fieldsense::build_paths::source_dir()) + "/configs/bunny.yaml";
  const std::vector<std::string> sets = {"part.control_point_spacing=0.024", "process.voxel=0.012", "part.duration=1.2",
                                         "ground_truth.cache_dir=" + (dir / "cache").string()};
  std::vector<std::string> args = {"simulate", config_file, "--quiet", "-o", (dir / "truth.h5").string()};
  for (const std::string& kv : sets) args.insert(args.end(), {"--set", kv});
  fs::create_directories(dir);
  const Result r = run(args);
  ASSERT_EQ(r.code, kExitOk) << r.err;
  EXPECT_NE(r.out.find("simulate: bunny,"), std::string::npos) << r.out;
  std::ostringstream log;
  const auto cached = scenario_ground_truth(load_scenario(config_file, sets), log, true);
  const process::TableGroundTruth table((dir / "truth.h5").string());
  const auto& cache = dynamic_cast<const process::TableGroundTruth&>(*cached);
  ASSERT_EQ(table.nodes().rows(), cache.nodes().rows());
  EXPECT_EQ(table.nodes(), cache.nodes());
  EXPECT_EQ(table.times(), cache.times());
  EXPECT_GT(table.nodes().col(2).maxCoeff(), 0.1);  // the bunny's ≈ 0.15 m, not the AM part's 18 mm
  const Eigen::VectorXd a = table.temperatures(table.nodes(), table.end_time()),
                        b = cache.temperatures(cache.nodes(), cache.end_time());
  EXPECT_EQ(a, b);
  EXPECT_GT(a.maxCoeff(), 300.5);  // the spot heated it
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
}

// Numbers that are not numbers, out of range, or sizes beyond memory are
// usage errors or clear errors naming the option — never a fallback to the
// default, a crash or a hang.
TEST(Cli, HostileNumbersAndSizesAreRefusedNamingThem) {
  const std::string bunny = std::string(fieldsense::build_paths::data_dir()) + "/bunny.obj";
  const std::string out = (std::filesystem::temp_directory_path() / ("fs_hostile_" + std::to_string(::getpid()) + ".h5")).string();
  struct Case {
    std::vector<std::string> args;
    int code;
    std::string fragment;
  };
  const std::vector<Case> cases = {
      {{"simulate", "--cell", "nan", "-o", out}, kExitUsage, "--cell: 'nan' is not a finite number"},
      {{"simulate", "--cell", "0", "-o", out}, kExitUsage, "--cell: 0 is outside (0, inf]"},
      {{"simulate", "--until", "-1", "-o", out}, kExitUsage, "--until: -1 is outside (0, inf]"},
      {{"simulate", "--power", "1e30", "-o", out}, kExitUsage, "--power: 1e30 is outside [0, 1e+07]"},
      {{"run", "--until", "nan"}, kExitUsage, "--until: 'nan' is not a finite number"},
      {{"inspect", "controlpoints", bunny, "--spacing", "0"}, kExitUsage, "--spacing: 0 is outside (0, inf]"},
      {{"inspect", "controlpoints", bunny, "--merge-fraction", "nan"}, kExitUsage, "--merge-fraction: 'nan' is not a finite number"},
      {{"inspect", "view", bunny, "--eye", "1,1,1", "--target", "0,0,0", "--count", "-1"}, kExitUsage, "--count"},
      {{"inspect", "view", bunny, "--eye", "inf,1,1", "--target", "0,0,0"}, kExitUsage, "--eye: 'inf' is not a finite number"},
      {{"inspect", "controlpoints", bunny, "--interior", "--interior-spacing", "1e-6"}, kExitError, "would hold 7.22e+20 points, more than 5e+07"},
      {{"simulate", "--domain", "box", "--box-min", "0,0,0", "--box-max", "1e6,1e6,1e6", "--cell", "0.001", "--duration", "1", "-o",
        out},
       kExitError,
       "voxel grid: 1e+06 m at cells of 0.001 m is 1e+09 cells along one axis"},
      {{"simulate", "--domain", "box", "--box-min", "0,0,0", "--box-max", "1,1,1", "--cell", "0.001", "--duration", "1", "-o", out},
       kExitError,
       "voxel grid: 1000 × 1000 × 1000 = 1000000000 cells"},
  };
  for (const Case& c : cases) {
    const Result r = run(c.args);
    std::string line;
    for (const auto& a : c.args) line += a + " ";
    EXPECT_EQ(r.code, c.code) << line << "\n" << r.err;
    EXPECT_NE(r.err.find(c.fragment), std::string::npos) << line << "\n" << r.err;
  }
  EXPECT_FALSE(std::filesystem::exists(out));  // nothing written
}

TEST(Cli, RunLogsThroughSpdlogOneRecordPerLine) {
  // Every line on stderr is one spdlog record ("fieldsense: <message>",
  // "fieldsense: <level>: <message>"), flushed as written: the ground
  // truth's progress (a library function's ostream, through LogStream), the
  // run's start and its periodic progress lines off a terminal, and errors.
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("fieldsense_cli_log_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const Result r = run({"run", std::string(fieldsense::build_paths::source_dir()) + "/configs/bunny.yaml", "-o", (dir / "run").string(), "--set",
                        "part.control_point_spacing=0.024", "--set", "process.voxel=0.012", "--set", "part.duration=10.5", "--set",
                        "ground_truth.cache_dir=" + (dir / "cache").string()});
  ASSERT_EQ(r.code, kExitOk) << r.err;
  std::istringstream lines(r.err);
  int n = 0, truth = 0, progress = 0;
  for (std::string line; std::getline(lines, line); ++n) {
    EXPECT_EQ(line.rfind("fieldsense: ", 0), 0u) << line;
    truth += line.rfind("fieldsense: ground truth ", 0) == 0;
    progress += line.rfind("fieldsense: t = ", 0) == 0;
  }
  EXPECT_GE(truth, 2) << r.err;     // simulating into …, done
  EXPECT_GE(progress, 3) << r.err;  // the first step, then every 5 simulated s (the spot's path takes 25.8 s)
  EXPECT_NE(r.err.find("fieldsense: running bunny (policy max_information, filter sparse) into "), std::string::npos) << r.err;
  EXPECT_EQ(r.err.back(), '\n');
  // An error is one record at level error.
  const Result e = run({"run", "--resume", (dir / "nothing").string()});
  EXPECT_EQ(e.code, kExitError);
  EXPECT_EQ(e.err, "fieldsense: error: run --resume " + (dir / "nothing").string() + ": no config.yaml there (not a run directory)\n");
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
}

}  // namespace
}  // namespace fieldsense::runner
