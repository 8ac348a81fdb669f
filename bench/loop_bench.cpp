// The end-to-end loop (`fieldsense run`): plan, move,
// predict every dt, capture, update, write the run directory — timed as
// simulated seconds per wall second (the real-time factor; goal ≥ 20× on
// the default scenario). The ground truth is simulated (or taken from its
// cache) before timing. Small scenario (configs/small.yaml) at 1 and 2
// threads; the default scenario only when its ground truth is already
// cached (simulating it takes tens of minutes: `fieldsense simulate`).
#include "build_paths.h"
#include <benchmark/benchmark.h>
#include <omp.h>

#include <filesystem>
#include <sstream>

#include "fieldsense/runner/experiment/experiment.h"
#include "fieldsense/runner/process/ground_truth.h"
#include "support/rss.h"

namespace {

using namespace fieldsense;
namespace fs = std::filesystem;

void run_loop(benchmark::State& state, const std::string& config_file, std::vector<std::string> overrides, bool need_cache) {
  const int threads = static_cast<int>(state.range(1));
  omp_set_num_threads(threads);
  overrides.push_back("run.end_time=" + std::to_string(state.range(0)));
  const runner::ScenarioConfig config = runner::load_scenario(config_file, overrides);
  if (need_cache) {
    const std::string file = runner::ground_truth_cache_file(config);
    bool complete = false;
    try {
      complete = fs::exists(file) && runner::process::TableGroundTruth(file).complete();
    } catch (const std::exception&) {
    }
    if (!complete) {
      state.SkipWithError(("no complete cached ground truth at " + file + " (run `fieldsense simulate` or `fieldsense run` once)").c_str());
      for (auto _ : state) {
      }
      return;
    }
  }
  std::ostringstream log;
  const auto truth = runner::scenario_ground_truth(config, log, true);
  const fs::path dir = fs::temp_directory_path() / ("fieldsense_loop_bench_" + std::to_string(::getpid()));
  runner::RunSummary s;
  for (auto _ : state) {
    fs::remove_all(dir);
    s = runner::run_experiment(config, dir.string(), truth);
  }
  fs::remove_all(dir);
  state.counters["real_time_factor"] = benchmark::Counter(s.simulated_seconds, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["steps"] = static_cast<double>(s.steps);
  state.counters["captures"] = static_cast<double>(s.captures);
  state.counters["threads"] = threads;
  bench::report_peak_rss(state);
}

// sim_s: simulated seconds (run.end_time), threads
void BM_RunSmall(benchmark::State& state) {
  run_loop(state, fieldsense::build_paths::source_dir() + "/configs/small.yaml", {"ground_truth.cache_dir=" + fieldsense::build_paths::truth_cache()}, false);
}
BENCHMARK(BM_RunSmall)->ArgNames({"sim_s", "threads"})->ArgsProduct({{15, 60}, {1, 2}})
    ->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

// sim_s 0: the whole run (573 simulated s, to the tool path's end). The first
// 120 s hold at most 2.4 layers (≤ 1,148 points), the rest 4 active layers
// (1,400–1,750 points): the whole run's factor is the one the target means.
void BM_RunDefault(benchmark::State& state) { run_loop(state, "", {}, true); }
BENCHMARK(BM_RunDefault)->ArgNames({"sim_s", "threads"})->Args({120, 2})->Args({0, 2})
    ->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
