// `fieldsense compare [CONFIG] --policies ... --seeds N`: every
// policy × seed as its own `fieldsense run` on the same ground truth — child
// processes, as many at once as there are cores (--jobs), each with its share
// of the OpenMP threads — then compare.csv, compare.md and compare.png/.svg.
// Runs already complete in the output directory are reused and interrupted
// ones with a checkpoint resumed (`run --resume`), so an interrupted
// comparison continues where it stopped.
//
// `fixed_best` is the strongest passive peer, chosen in hindsight: `fixed`
// at each of the planning.fixed_search hemisphere views (planning.fixed_view
// = 0, 1, ...), every seed, and its row the one view whose mean exterior
// error over the seeds is lowest.
#include <fcntl.h>
#include <omp.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <algorithm>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <nlohmann/json.hpp>

#include <spdlog/logger.h>

#include "commands.h"
#include "log.h"
#include "fieldsense/error.h"
#include "fieldsense/planning/policy.h"
#include "fieldsense/runner/cli.h"
#include "fieldsense/runner/experiment/experiment.h"

extern char** environ;

namespace fieldsense::runner {
namespace {

namespace fs = std::filesystem;

const std::vector<std::string>& kPolicies = planning::policy_names();
const std::string kFixedBest = "fixed_best";

struct Job {
  std::string config_yaml;  ///< the run's resolved config
  std::vector<std::string> sets;  ///< the --set overrides it runs with
  std::string policy;  ///< as run (fixed_best's runs are `fixed`)
  int fixed_view = -1;  ///< fixed_best: the hemisphere view of this run
  std::string filter;  ///< the filter.kind set for this run; empty: the config's
  std::string label;   ///< policy, or policy/filter when the filters vary
  int seed = 0;
  fs::path dir, log;
  bool reused = false;
  bool resume = false;  ///< an interrupted run of this config with a checkpoint
  int status = -1;  ///< exit status, -1 not run
  nlohmann::json summary;
};

std::string self_executable() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw Error("compare: cannot find the fieldsense executable (/proc/self/exe): " + ec.message());
  return p.string();
}

// The run in `dir` is of exactly this config (its resolved config.yaml
// equal to `config_yaml`).
bool same_config(const fs::path& dir, const std::string& config_yaml) {
  if (!fs::exists(dir / "config.yaml")) return false;
  try {
    return to_yaml(load_scenario((dir / "config.yaml").string())) == config_yaml;
  } catch (const Error&) {
    return false;
  }
}

// An interrupted run of this config that `run --resume` can continue.
bool resumable_run(const fs::path& dir, const std::string& config_yaml) {
  return !fs::exists(dir / "summary.json") && fs::exists(dir / "checkpoint.h5") && same_config(dir, config_yaml);
}

// A finished run of exactly this config: reused; anything else is run again
// (or resumed).
bool complete_run(const fs::path& dir, const std::string& config_yaml, nlohmann::json& summary) {
  const fs::path f = dir / "summary.json";
  if (!fs::exists(f) || !same_config(dir, config_yaml)) return false;
  try {
    summary = nlohmann::json::parse(std::ifstream(f));
    return summary.contains("after_initialization");
  } catch (const nlohmann::json::exception&) {
    return false;
  }
}

pid_t spawn_run(const std::string& exe, const std::vector<std::string>& argv, const fs::path& log, int threads) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  std::vector<std::string> env_s;
  for (char** e = environ; *e; ++e)
    if (std::string(*e).rfind("OMP_NUM_THREADS=", 0) != 0) env_s.emplace_back(*e);
  env_s.push_back("OMP_NUM_THREADS=" + std::to_string(threads));
  std::vector<char*> env, args;
  for (auto& s : env_s) env.push_back(s.data());
  env.push_back(nullptr);
  std::vector<std::string> argv_copy = argv;
  for (auto& s : argv_copy) args.push_back(s.data());
  args.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, exe.c_str(), &fa, nullptr, args.data(), env.data());
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) throw Error("compare: cannot start " + exe + ": " + std::strerror(rc));
  return pid;
}

struct Stat {
  double mean = NAN, std = NAN;
  int n = 0;
};

Stat stat(const std::vector<double>& v) {
  Stat s;
  std::vector<double> f;
  for (double x : v)
    if (std::isfinite(x)) f.push_back(x);
  s.n = static_cast<int>(f.size());
  if (f.empty()) return s;
  double sum = 0;
  for (double x : f) sum += x;
  s.mean = sum / static_cast<double>(f.size());
  double ss = 0;
  for (double x : f) ss += (x - s.mean) * (x - s.mean);
  s.std = f.size() > 1 ? std::sqrt(ss / static_cast<double>(f.size() - 1)) : 0.0;
  return s;
}

double field(const nlohmann::json& summary, const char* key) {
  if (!summary.contains("after_initialization")) return NAN;
  const auto& a = summary["after_initialization"];
  return a.contains(key) && a[key].is_number() ? a[key].get<double>() : NAN;
}

// mean ± std over the seeds (the mean alone for one seed).
std::string pm(const Stat& s, int digits = 2) {
  if (s.n == 0 || !std::isfinite(s.mean)) return "–";
  char b[64];
  if (s.n == 1) std::snprintf(b, sizeof b, "%.*f", digits, s.mean);
  else std::snprintf(b, sizeof b, "%.*f ± %.*f", digits, s.mean, digits, s.std);
  return b;
}

double consistency(const nlohmann::json& summary, const char* key) {
  if (!summary.contains("consistency")) return NAN;
  const auto& c = summary["consistency"];
  return c.contains(key) && c[key].is_number() ? c[key].get<double>() : NAN;
}

// <stem>.png and <stem>.svg by gnuplot: grouped bars with error bars, the
// script's own settings and plot command after the common style.
void draw_bars(CommandContext& ctx, const fs::path& stem, int width, const std::string& script) {
  for (const std::string fmt : {"png", "svg"}) {
    std::ostringstream gp;
    gp << "set terminal " << (fmt == "png" ? "pngcairo" : "svg") << " size " << width << ",500\n"
       << "set output '" << stem.string() << "." << fmt << "'\n"
       << "set style data histograms\nset style histogram errorbars gap 2 lw 1\nset style fill solid 0.6 border -1\n"
       << "set boxwidth 0.9\nset grid ytics\n"
       << script;
    FILE* g = ::popen("gnuplot", "w");
    if (!g) throw Error("compare: cannot start gnuplot");
    std::fputs(gp.str().c_str(), g);
    if (::pclose(g) != 0) ctx.log->warn("compare: gnuplot failed drawing " + stem.filename().string() + "." + fmt);
  }
}

struct CompareArgs {
  std::vector<std::string> configs;
  std::string out, policies = "fixed,random,max_value,max_uncertainty,max_information,information_rate,error_rate", filters;
  std::vector<std::string> set;
  int seeds = 3, jobs = 0;
  bool quiet = false, allow_short = false;
};

struct PolicyStats {
  Stat ext, in, var, captures, nees, nis;
};

// One scenario's comparison, as tabled.
struct ScenarioResult {
  std::string name;
  fs::path dir;
  std::vector<std::string> labels;
  std::map<std::string, PolicyStats> stats;
  std::map<std::string, int> best_view;  // fixed_best's view per label
  int failed = 0;
  std::string not_ranked;  // why the runs are too short to rank (empty: ranked)
};

// Every policy × filter × seed of one scenario into `out_dir` (empty:
// runs/<UTC time>-compare-<name>): compare.csv, compare.md, compare.png.
int compare_scenario(CommandContext& ctx, const CompareArgs& a, const std::string& config_path, const fs::path& out_dir,
                     ScenarioResult* result) {
  std::vector<std::string> policies;
  {
    std::stringstream ss(a.policies);
    std::string p;
    while (std::getline(ss, p, ','))
      if (!p.empty()) policies.push_back(p);
  }
  if (policies.empty()) throw InputError("compare --policies: empty (expected some of fixed,random,...)");
  for (const auto& p : policies)
    if (p != kFixedBest && std::find(kPolicies.begin(), kPolicies.end(), p) == kPolicies.end())
      throw InputError("compare --policies: '" + p + "' is not a policy (expected fixed, fixed_best, random, max_value, "
                       "max_uncertainty, max_information or information_rate)");
  std::vector<std::string> filters;
  {
    std::stringstream ss(a.filters);
    std::string f;
    while (std::getline(ss, f, ','))
      if (!f.empty()) {
        bool known = false;
        for (const auto& [kind, name] : kFilterKindNames) known = known || name == f;
        if (!known) throw InputError("compare --filters: '" + f + "' is not a filter kind (expected sparse, dense or ensemble)");
        filters.push_back(f);
      }
  }
  const bool vary_filters = !filters.empty();
  if (!vary_filters) filters.push_back("");
  const auto label = [](const std::string& p, const std::string& f) { return f.empty() ? p : p + "/" + f; };
  std::vector<std::string> labels;
  for (const auto& p : policies)
    for (const auto& f : filters) labels.push_back(label(p, f));
  // Validates the config and the overrides once, before any run starts,
  // and makes sure the ground truth exists (the runs then share its cache).
  const ScenarioConfig config = load_scenario(config_path, a.set);
  {
    LogStream log(ctx.log);
    scenario_ground_truth(config, log, a.quiet);
  }
  fs::path dir = out_dir;
  if (dir.empty()) dir = fs::path("runs") / (utc_stamp() + "-compare-" + config.name);
  fs::create_directories(dir / "logs");

  std::vector<Job> jobs;
  for (const auto& p : policies)
    for (const auto& f : filters) {
      const bool best = p == kFixedBest;
      for (int k = best ? 0 : -1; k < (best ? config.planning.fixed_search : 0); ++k)
        for (int s = 1; s <= a.seeds; ++s) {
          Job j;
          j.policy = best ? "fixed" : p, j.fixed_view = k, j.filter = f, j.label = label(p, f), j.seed = s;
          const std::string stem =
              (best ? "fixed-view" + std::to_string(k) : p) + (f.empty() ? "" : "-" + f) + "-seed" + std::to_string(s);
          j.dir = dir / stem;
          j.log = dir / "logs" / (stem + ".log");
          j.sets = a.set;
          j.sets.insert(j.sets.end(), {"run.policy=" + j.policy, "run.seed=" + std::to_string(s)});
          if (best) j.sets.push_back("planning.fixed_view=" + std::to_string(k));
          if (!f.empty()) j.sets.push_back("filter.kind=" + f);
          j.config_yaml = to_yaml(load_scenario(config_path, j.sets));
          j.reused = complete_run(j.dir, j.config_yaml, j.summary);
          if (j.reused) j.status = 0;
          else j.resume = resumable_run(j.dir, j.config_yaml);
          jobs.push_back(std::move(j));
        }
    }
  const int procs = std::max(1, omp_get_num_procs());
  int todo = 0;
  int resumed = 0;
  for (const auto& j : jobs) todo += j.reused ? 0 : 1, resumed += j.resume ? 1 : 0;
  const int parallel = std::max(1, std::min(a.jobs > 0 ? a.jobs : procs, std::max(1, todo)));
  const int threads = std::max(1, procs / parallel);
  {
    std::ostringstream m;
    m << "compare " << policies.size() << " policies × " << (vary_filters ? std::to_string(filters.size()) + " filters × " : "")
      << a.seeds << " seeds into " << dir.string() << " (" << todo << " to run ("
      << resumed << " resumed), " << jobs.size() - static_cast<size_t>(todo) << " reused; " << parallel << " at once, " << threads
      << " thread" << (threads > 1 ? "s" : "") << " each)";
    ctx.log->info(m.str());
  }

  const std::string exe = self_executable();
  std::map<pid_t, size_t> running;
  size_t next = 0;
  int done = 0;
  const auto t0 = std::chrono::steady_clock::now();
  const auto launch = [&](size_t i) {
    Job& j = jobs[i];
    if (j.resume) {
      running[spawn_run(exe, {exe, "run", "--resume", j.dir.string(), "-q"}, j.log, threads)] = i;
      return;
    }
    fs::remove_all(j.dir);  // an interrupted run without a checkpoint: start it again
    std::vector<std::string> argv = {exe, "run"};
    if (!config_path.empty()) argv.push_back(config_path);
    for (const auto& s : j.sets) argv.insert(argv.end(), {"--set", s});
    argv.insert(argv.end(), {"-o", j.dir.string(), "-q"});
    running[spawn_run(exe, argv, j.log, threads)] = i;
  };
  while (true) {
    while (static_cast<int>(running.size()) < parallel && next < jobs.size()) {
      if (!jobs[next].reused) launch(next);
      ++next;
    }
    if (running.empty()) break;
    int wstatus = 0;
    const pid_t pid = ::waitpid(-1, &wstatus, 0);
    if (pid < 0) throw Error(std::string("compare: waitpid: ") + std::strerror(errno));
    const auto it = running.find(pid);
    if (it == running.end()) continue;
    Job& j = jobs[it->second];
    running.erase(it);
    j.status = WIFEXITED(wstatus) ? WEXITSTATUS(wstatus) : 128 + (WIFSIGNALED(wstatus) ? WTERMSIG(wstatus) : 0);
    if (j.status == 0 && !complete_run(j.dir, j.config_yaml, j.summary)) j.status = 1;
    ++done;
    if (!a.quiet) {
      const double w = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      char b[300];
      const std::string what = j.fixed_view >= 0 ? j.label + " view " + std::to_string(j.fixed_view) : j.label;
      std::snprintf(b, sizeof b, "compare [%d/%d] %s seed %d %s after %.0f s wall", done, todo, what.c_str(), j.seed,
                    j.status == 0 ? "done" : "FAILED", w);
      std::ostringstream m;
      m << b;
      if (j.status == 0)
        m << " (mean abs error " << field(j.summary, "mean_abs_err_ext_K") << " K ext, " << field(j.summary, "mean_abs_err_int_K")
          << " K int)";
      else
        m << " (exit " << j.status << ", log " << j.log.string() << ")";
      if (j.status == 0) ctx.log->info(m.str());
      else ctx.log->error(m.str());
    }
  }

  // compare.csv: one row per run.
  {
    std::ofstream csv(dir / "compare.csv");
    csv << "policy,fixed_view,filter,seed,status,mean_abs_err_ext_K,mean_abs_err_int_K,max_abs_err_ext_K,max_abs_err_int_K,mean_var_K2,"
           "nees_per_dof,nees_per_dof_median,nis_per_dof,captures,wall_s,real_time_factor,run_dir\n";
    for (const auto& j : jobs) {
      const auto num = [&](const char* k) {
        return j.summary.contains(k) && j.summary[k].is_number() ? j.summary[k].get<double>() : NAN;
      };
      csv << j.policy << "," << (j.fixed_view >= 0 ? std::to_string(j.fixed_view) : "") << "," << (j.filter.empty() ? enum_name(kFilterKindNames, config.filter_kind) : j.filter) << "," << j.seed << "," << (j.status == 0 ? "ok" : "failed") << "," << field(j.summary, "mean_abs_err_ext_K")
          << "," << field(j.summary, "mean_abs_err_int_K") << "," << field(j.summary, "max_abs_err_ext_K") << ","
          << field(j.summary, "max_abs_err_int_K") << "," << field(j.summary, "mean_var_K2") << ","
          << consistency(j.summary, "nees_per_dof") << "," << consistency(j.summary, "nees_per_dof_median") << ","
          << consistency(j.summary, "nis_per_dof") << "," << num("captures") << ","
          << num("wall_s") << "," << num("real_time_factor") << "," << j.dir.filename().string() << "\n";
    }
  }
  // compare.md and the plot's data: mean ± std over seeds per policy (and filter).
  // fixed_best's view per label: the lowest mean exterior error over the
  // seeds among the views whose every run succeeded (−1: none did).
  std::map<std::string, int> best_view;
  for (const auto& p : labels) {
    std::map<int, std::vector<double>> by_view;
    std::map<int, bool> failed_view;
    for (const auto& j : jobs)
      if (j.label == p && j.fixed_view >= 0) {
        if (j.status == 0) by_view[j.fixed_view].push_back(field(j.summary, "mean_abs_err_ext_K"));
        else failed_view[j.fixed_view] = true;
      }
    int best = -1;
    double best_err = INFINITY;
    for (const auto& [k, errs] : by_view) {
      const Stat e = stat(errs);
      if (failed_view.count(k) || e.n != static_cast<int>(errs.size()) || !(e.mean < best_err)) continue;
      best = k, best_err = e.mean;
    }
    if (!by_view.empty() || failed_view.size()) best_view[p] = best;
  }
  const auto counts = [&](const Job& j) {
    const auto it = best_view.find(j.label);
    return j.status == 0 && (it == best_view.end() || j.fixed_view == it->second);
  };
  std::map<std::string, PolicyStats> st;
  for (const auto& p : labels) {
    std::vector<double> e, i, v, c, ne, ni;
    for (const auto& j : jobs)
      if (j.label == p && counts(j)) {
        e.push_back(field(j.summary, "mean_abs_err_ext_K"));
        i.push_back(field(j.summary, "mean_abs_err_int_K"));
        v.push_back(field(j.summary, "mean_var_K2"));
        c.push_back(j.summary.value("captures", NAN));
        ne.push_back(consistency(j.summary, "nees_per_dof"));
        ni.push_back(consistency(j.summary, "nis_per_dof"));
      }
    st[p] = {stat(e), stat(i), stat(v), stat(c), stat(ne), stat(ni)};
  }
  std::ostringstream md;
  md << "# Policy comparison: " << config.name << "\n\n"
     << "`fieldsense compare" << (config_path.empty() ? "" : " " + config_path) << " --policies " << a.policies
     << (vary_filters ? " --filters " + a.filters : "") << " --seeds " << a.seeds;
  for (const auto& s : a.set) md << " --set " << s;
  md << "`: every run on the same ground truth; seeds 1.." << a.seeds
     << " seed the camera noise and the random policy. Time averages after the initialization period (the first "
     << config.model.active_layers << " layers), mean ± standard deviation over the seeds.\n\n"
     << "| " << (vary_filters ? "policy/filter" : "policy") << " | runs | mean abs error, exterior (K) | mean abs error, interior (K) | mean variance (K²) | NEES/dof | NIS/dof | captures |\n"
     << "|---|---|---|---|---|---|---|---|\n";
  for (const auto& p : labels) {
    const PolicyStats& s = st[p];
    const auto bv = best_view.find(p);
    md << "| " << p << (bv != best_view.end() && bv->second >= 0 ? " (view " + std::to_string(bv->second) + ")" : "") << " | " << s.ext.n << " | " << pm(s.ext) << " | " << pm(s.in) << " | " << pm(s.var, 1) << " | " << pm(s.nees) << " | "
       << pm(s.nis) << " | " << pm(s.captures, 1) << " |\n";
  }
  md << "\nNEES/dof against the truth and NIS/dof at the captures are 1 for a consistent belief (`docs/outputs.md`).\n";
  if (!best_view.empty()) {
    md << "\n**fixed_best** is `fixed` at the one of the " << config.planning.fixed_search
       << " hemisphere views (`planning.fixed_view` 0.." << config.planning.fixed_search - 1
       << ", from the top down) whose mean exterior error over the seeds is lowest: the best static camera in hindsight. "
          "Mean exterior error per view:";
    for (const auto& p : labels) {
      if (!best_view.count(p)) continue;
      std::map<int, std::vector<double>> by_view;
      for (const auto& j : jobs)
        if (j.label == p && j.fixed_view >= 0) by_view[j.fixed_view].push_back(j.status == 0 ? field(j.summary, "mean_abs_err_ext_K") : NAN);
      md << (vary_filters ? " " + p + ":" : "");
      const char* sep = " ";
      for (const auto& [k, errs] : by_view) {
        const Stat e = stat(errs);
        char b[64];
        if (e.n == static_cast<int>(errs.size())) std::snprintf(b, sizeof b, "%s%d: %.2f K", sep, k, e.mean);
        else std::snprintf(b, sizeof b, "%s%d: failed", sep, k);
        md << b;
        sep = "; ";
      }
      md << ".";
    }
    md << "\n";
  }
  // The information policies against the paper's max_uncertainty and
  // against the fixed camera.
  const auto reduction = [&](const std::string& p, const std::string& base, bool ext) -> double {
    if (!st.count(p) || !st.count(base)) return NAN;
    const double x = ext ? st[p].ext.mean : st[p].in.mean, b = ext ? st[base].ext.mean : st[base].in.mean;
    return 100.0 * (b - x) / b;
  };
  bool any = false;
  std::ostringstream red;
  for (const std::string& f : filters)
  for (const std::string policy : {"max_information", "information_rate", "error_rate"}) {
    const std::string p = label(policy, f);
    if (!st.count(p)) continue;
    for (const std::string base_policy : {"max_uncertainty", "fixed", "fixed_best"}) {
      const std::string base = label(base_policy, f);
      if (!st.count(base)) continue;
      any = true;
      const double re = reduction(p, base, true), ri = reduction(p, base, false);
      char b[300];
      std::snprintf(b, sizeof b, "| %s | %s | %.1f%% | %.1f%% |\n", p.c_str(), base.c_str(), re, ri);
      red << b;
    }
  }
  // Runs too short for their averages are not ranked unless asked.
  std::string short_note;
  for (const auto& j : jobs)
    if (j.status == 0 && short_note.empty())
      short_note = short_run_note(j.summary.value("initialization_end_s", 0.0), j.summary.value("simulated_s", 0.0));
  if (!short_note.empty() && !a.allow_short) {
    md << "\n## Not ranked\n\nThe runs are too short to rank the policies: " << short_note
       << ". `--allow-short` ranks them anyway.\n";
    ctx.log->warn("compare: not ranked: " + short_note + " (--allow-short ranks them anyway)");
  } else if (any) {
    if (!short_note.empty()) md << "\n**Too short** (ranked with --allow-short): " << short_note << ".\n";
    md << "\n## Reduction of the mean error\n\n| policy | against | exterior | interior |\n|---|---|---|---|\n" << red.str();
  }
  int failed = 0;
  for (const auto& j : jobs) failed += j.status == 0 ? 0 : 1;
  if (failed) {
    md << "\n## Failed runs\n\n";
    for (const auto& j : jobs)
      if (j.status != 0)
        md << "- " << j.label << (j.fixed_view >= 0 ? " view " + std::to_string(j.fixed_view) : "") << " seed " << j.seed << ": exit " << j.status << ", log `logs/" << j.log.filename().string() << "`\n";
  }
  md << "\n![errors by policy](compare.png)\n";
  std::ofstream(dir / "compare.md") << md.str();

  // compare.png/.svg: grouped bars with error bars (gnuplot).
  {
    std::ofstream dat(dir / "compare.dat");
    dat << "# policy ext ext_std int int_std\n";
    for (const auto& p : labels) {
      const PolicyStats& s = st[p];
      if (s.ext.n == 0) continue;
      dat << p << " " << s.ext.mean << " " << s.ext.std << " " << s.in.mean << " " << s.in.std << "\n";
    }
  }
  {
    std::ostringstream gp;
    gp << "set yrange [0:*]\nset ylabel 'mean abs error after initialization, K'\n"
       << "set title '" << config.name << ": " << a.seeds << " seed(s) per policy, mean ± std' noenhanced\nset xtics noenhanced\n"
       << "plot '" << (dir / "compare.dat").string() << "' using 2:3:xtic(1) title 'exterior', '' using 4:5 title 'interior'\n";
    draw_bars(ctx, dir / "compare", 900, gp.str());
  }
  ctx.out << (dir / "compare.md").string() << ", " << (dir / "compare.csv").string() << ", " << (dir / "compare.png").string() << "\n";
  if (result) {
    result->name = config.name;
    result->dir = dir;
    result->labels = labels;
    result->stats = st;
    result->best_view = best_view;
    result->failed = failed;
    result->not_ranked = a.allow_short ? "" : short_note;
  }
  if (failed) {
    ctx.log->error("compare: " + std::to_string(failed) + " run(s) failed (logs in " + (dir / "logs").string() + ")");
    return kExitError;
  }
  return kExitOk;
}

// Several scenarios: each compared into its own folder (named by its
// file's stem), then scenarios.csv, scenarios.md and scenarios.png/.svg:
// every policy's mean exterior error ± std per scenario, its NEES/dof, and
// the best active policy's reduction against fixed_best and the paper's
// max_uncertainty on each.
int compare_scenarios(CommandContext& ctx, const CompareArgs& a) {
  std::map<std::string, std::string> stems;
  for (const auto& c : a.configs) {
    const std::string stem = fs::path(c).stem().string();
    if (stems.count(stem)) throw InputError("compare: " + c + " and " + stems[stem] + " would share the folder '" + stem + "' (rename one)");
    stems[stem] = c;
    load_scenario(c, a.set);  // every config and override checked before any run
  }
  fs::path base = a.out;
  if (base.empty()) base = fs::path("runs") / (utc_stamp() + "-compare-scenarios");
  fs::create_directories(base);
  std::vector<ScenarioResult> results;
  int rc = kExitOk;
  for (const auto& c : a.configs) {
    ScenarioResult r;
    const int code = compare_scenario(ctx, a, c, base / fs::path(c).stem(), &r);
    if (code != kExitOk) rc = code;
    results.push_back(std::move(r));
  }
  const std::vector<std::string>& labels = results.front().labels;

  {
    std::ofstream csv(base / "scenarios.csv");
    csv << "scenario,folder,policy,fixed_view,runs,mean_abs_err_ext_K,std_ext_K,mean_abs_err_int_K,std_int_K,nees_per_dof,nis_per_dof,captures\n";
    for (const auto& r : results)
      for (const auto& p : labels) {
        const PolicyStats& s = r.stats.at(p);
        const auto bv = r.best_view.find(p);
        csv << r.name << "," << r.dir.filename().string() << "," << p << "," << (bv != r.best_view.end() ? std::to_string(bv->second) : "") << ","
            << s.ext.n << "," << s.ext.mean << "," << s.ext.std << "," << s.in.mean << "," << s.in.std << "," << s.nees.mean << ","
            << s.nis.mean << "," << s.captures.mean << "\n";
      }
  }
  std::ostringstream md;
  md << "# Policy comparison over " << results.size() << " scenarios\n\n`fieldsense compare";
  for (const auto& c : a.configs) md << " " << c;
  md << " --policies " << a.policies << " --seeds " << a.seeds;
  for (const auto& s : a.set) md << " --set " << s;
  md << "`: each scenario's runs share its ground truth; mean exterior error after initialization (K), mean ± std over the seeds, "
        "NEES/dof in brackets (1 when the belief is consistent). Each scenario's own table is its folder's compare.md.\n\n| policy |";
  for (const auto& r : results) md << " " << r.name << " |";
  md << "\n|---|";
  for (size_t k = 0; k < results.size(); ++k) md << "---|";
  md << "\n";
  for (const auto& p : labels) {
    md << "| " << p << " |";
    for (const auto& r : results) {
      const PolicyStats& s = r.stats.at(p);
      const auto bv = r.best_view.find(p);
      md << " " << pm(s.ext) << (bv != r.best_view.end() && bv->second >= 0 ? " (view " + std::to_string(bv->second) + ")" : "") << " ["
         << pm(s.nees) << "] |";
    }
    md << "\n";
  }
  // The best active policy per scenario against the two bars.
  static const std::vector<std::string> kPassive = {"fixed", kFixedBest};
  md << "\n## The best active policy against the bars\n\n| scenario | best active | its error (K) | below fixed_best | below max_uncertainty |\n"
        "|---|---|---|---|---|\n";
  for (const auto& r : results) {
    if (!r.not_ranked.empty()) {
      md << "| " << r.name << " | not ranked: " << r.not_ranked << " (`--allow-short` ranks it) | – | – | – |\n";
      continue;
    }
    std::string best;
    for (const auto& p : labels) {
      const std::string policy = p.substr(0, p.find('/'));
      if (std::find(kPassive.begin(), kPassive.end(), policy) != kPassive.end() || r.stats.at(p).ext.n == 0) continue;
      if (best.empty() || r.stats.at(p).ext.mean < r.stats.at(best).ext.mean) best = p;
    }
    const auto below = [&](const std::string& bar) -> std::string {
      if (best.empty() || !r.stats.count(bar) || r.stats.at(bar).ext.n == 0) return "–";
      char b[32];
      std::snprintf(b, sizeof b, "%.1f %%", 100.0 * (r.stats.at(bar).ext.mean - r.stats.at(best).ext.mean) / r.stats.at(bar).ext.mean);
      return b;
    };
    md << "| " << r.name << " | " << (best.empty() ? "–" : best) << " | " << (best.empty() ? "–" : pm(r.stats.at(best).ext)) << " | "
       << below(kFixedBest) << " | " << below("max_uncertainty") << " |\n";
  }
  md << "\n![errors by scenario and policy](scenarios.png)\n";
  std::ofstream(base / "scenarios.md") << md.str();
  {
    std::ofstream dat(base / "scenarios.dat");
    dat << "# scenario, then per policy: mean exterior error, std\n";
    for (const auto& r : results) {
      dat << r.name;
      for (const auto& p : labels) {
        const PolicyStats& s = r.stats.at(p);
        dat << " " << (s.ext.n ? s.ext.mean : NAN) << " " << (s.ext.n ? s.ext.std : NAN);
      }
      dat << "\n";
    }
  }
  {
    std::ostringstream gp;
    gp << "set yrange [0:*]\nset key outside right noenhanced\nset xtics noenhanced\n"
       << "set ylabel 'mean abs error after initialization, exterior, K'\n"
       << "set title '" << a.seeds << " seed(s) per policy and scenario, mean ± std' noenhanced\nplot ";
    for (size_t k = 0; k < labels.size(); ++k)
      gp << (k ? ", ''" : "'" + (base / "scenarios.dat").string() + "'") << " using " << 2 + 2 * k << ":" << 3 + 2 * k
         << (k ? "" : ":xtic(1)") << " title '" << labels[k] << "'";
    gp << "\n";
    draw_bars(ctx, base / "scenarios", 1000, gp.str());
  }
  ctx.out << (base / "scenarios.md").string() << ", " << (base / "scenarios.csv").string() << ", " << (base / "scenarios.png").string() << "\n";
  return rc;
}

}  // namespace

void add_compare_command(CLI::App& app, CommandContext& ctx) {
  auto a = std::make_shared<CompareArgs>();
  CLI::App* cmd = app.add_subcommand("compare", "Run several policies × seeds on the same ground truth and compare their errors");
  cmd->add_option("CONFIG", a->configs,
                  "Scenario YAML(s) (default: the embedded default scenario); several: each compared into its own folder, "
                  "then scenarios.md/.csv/.png over them all");
  cmd->add_option("--policies", a->policies,
                  "Comma-separated policies; fixed_best: fixed at every one of the planning.fixed_search hemisphere views, "
                  "the best in hindsight")->capture_default_str();
  cmd->add_option("--filters", a->filters,
                  "Comma-separated filter kinds (sparse, dense, ensemble): every policy runs with each (default: the config's filter.kind)");
  cmd->add_option("--seeds", a->seeds, "Seeds per policy (1..N)")->check(CLI::Range(1, 1000))->capture_default_str();
  cmd->add_option("--set", a->set, "Override a config key for every run: key.path=value (repeatable)");
  cmd->add_option("-o,--output", a->out, "Comparison directory (default runs/<UTC time>-compare-<name>)");
  cmd->add_option("-j,--jobs", a->jobs, "Runs at once (default: one per core, at most the number of runs)")->check(CLI::Range(1, 64));
  cmd->add_flag("-q,--quiet", a->quiet, "No progress lines");
  cmd->add_flag("--allow-short", a->allow_short,
                "Rank the policies even when the runs' time after initialization is too short for statistics");
  cmd->callback([&ctx, a] {
    ctx.action = [&ctx, a] {
      if (a->configs.size() <= 1) return compare_scenario(ctx, *a, a->configs.empty() ? "" : a->configs[0], a->out, nullptr);
      return compare_scenarios(ctx, *a);
    };
  });
}


}  // namespace fieldsense::runner
