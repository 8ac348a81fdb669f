// `fieldsense compare` end to end, as a user runs it (the executable itself,
// child runs and all) on configs/small.yaml cut to 40 s: compare.csv holds
// one row per policy × seed whose numbers are the runs' own summary.json;
// compare.md's mean ± std are recomputed here from those rows; a second
// call reuses every complete run of the same config (and reruns them for
// another); a bad policy is named. fixed_best against brute force over
// its runs.
#include "build_paths.h"
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <nlohmann/json.hpp>

namespace {

namespace fs = std::filesystem;

struct Result {
  int code = 0;
  std::string output;
};

Result sh(const std::string& cmd) {
  Result r;
  FILE* p = ::popen((cmd + " 2>&1").c_str(), "r");
  char buf[4096];
  while (p && std::fgets(buf, sizeof buf, p)) r.output += buf;
  const int st = p ? ::pclose(p) : -1;
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

std::vector<std::vector<std::string>> csv(const fs::path& p) {
  std::vector<std::vector<std::string>> rows;
  std::ifstream in(p);
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string x;
    while (std::getline(ss, x, ',')) f.push_back(x);
    rows.push_back(f);
  }
  return rows;
}

TEST(Compare, RunsPoliciesTimesSeedsAggregatesAndResumes) {
  const fs::path dir = fs::temp_directory_path() / ("fs_compare_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const std::string base = std::string(fieldsense::build_paths::executable()) + " compare " + fieldsense::build_paths::source_dir() +
                           "/configs/small.yaml --policies fixed,max_information --seeds 2 --set run.end_time=40 --set run.checkpoint_every=2"
                           " --set ground_truth.cache_dir=" + fieldsense::build_paths::truth_cache() + " -o " + dir.string();
  // -j 1: every run on the machine's threads, as the resumed run below
  // gets (alone, it gets them all); the same thread count, the same result.
  const Result first = sh(base + " -j 1");
  ASSERT_EQ(first.code, 0) << first.output;
  EXPECT_NE(first.output.find("4 to run (0 resumed), 0 reused"), std::string::npos) << first.output;
  for (const char* f : {"compare.csv", "compare.md", "compare.png", "compare.svg"}) EXPECT_TRUE(fs::exists(dir / f)) << f;

  const auto rows = csv(dir / "compare.csv");
  ASSERT_EQ(rows.size(), 5u);  // header + 2 policies × 2 seeds
  const auto& h = rows[0];
  const auto col = [&](const std::string& name) { return static_cast<size_t>(std::find(h.begin(), h.end(), name) - h.begin()); };
  std::map<std::string, std::vector<double>> ext;
  for (size_t r = 1; r < rows.size(); ++r) {
    EXPECT_EQ(rows[r][col("status")], "ok");
    // The row is the run's own summary.
    const nlohmann::json s = nlohmann::json::parse(std::ifstream(dir / rows[r][col("run_dir")] / "summary.json"));
    EXPECT_EQ(s["policy"].get<std::string>(), rows[r][col("policy")]);
    const double e = std::stod(rows[r][col("mean_abs_err_ext_K")]);
    EXPECT_NEAR(e, s["after_initialization"]["mean_abs_err_ext_K"].get<double>(), 1e-3 * std::abs(e));
    EXPECT_GT(e, 0);
    ext[rows[r][col("policy")]].push_back(e);
  }
  // compare.md's mean ± std, recomputed from compare.csv's (rounded)
  // values: equal to the table's two decimals, ± one unit of the last
  // printed digit of either (a string match failed when the recomputed sd
  // fell on the other side of a rounding boundary: 0.025 → 0.02 vs 0.03).
  std::ifstream md_in(dir / "compare.md");
  const std::string md((std::istreambuf_iterator<char>(md_in)), std::istreambuf_iterator<char>());
  for (const auto& [policy, v] : ext) {
    ASSERT_EQ(v.size(), 2u);
    const double mean = (v[0] + v[1]) / 2, sd = std::abs(v[0] - v[1]) / std::sqrt(2.0);
    const std::string head = "| " + policy + " | 2 | ";
    const size_t at = md.find(head);
    ASSERT_NE(at, std::string::npos) << policy << "\n" << md;
    double md_mean = NAN, md_sd = NAN;
    ASSERT_EQ(std::sscanf(md.c_str() + at + head.size(), "%lf ± %lf", &md_mean, &md_sd), 2) << md.substr(at, 80);
    EXPECT_NEAR(md_mean, mean, 0.011) << policy << "\n" << md;
    EXPECT_NEAR(md_sd, sd, 0.011) << policy << "\n" << md;
  }
  EXPECT_NE(md.find("| max_information | fixed |"), std::string::npos) << md;

  // A second call finds every run complete and reuses it.
  const Result again = sh(base);
  ASSERT_EQ(again.code, 0) << again.output;
  EXPECT_NE(again.output.find("0 to run (0 resumed), 4 reused"), std::string::npos) << again.output;
  EXPECT_EQ(csv(dir / "compare.csv"), rows);

  // An interrupted run of the same config (stopped at 25 s, as if killed)
  // is resumed from its checkpoint and ends as the complete one did.
  const fs::path one = dir / "max_information-seed1";
  const std::string metrics_before = [&] {
    std::ifstream in(one / "metrics.csv");
    return std::string(std::istreambuf_iterator<char>(in), {});
  }();
  fs::remove_all(one);
  const Result stopped = sh(std::string(fieldsense::build_paths::executable()) + " run " + fieldsense::build_paths::source_dir() +
                            "/configs/small.yaml --set run.end_time=40 --set run.checkpoint_every=2 --set ground_truth.cache_dir=" +
                            fieldsense::build_paths::truth_cache() + " --set run.policy=max_information --set run.seed=1 -q --until 25 -o " + one.string());
  ASSERT_EQ(stopped.code, 0) << stopped.output;
  ASSERT_TRUE(fs::exists(one / "checkpoint.h5"));
  ASSERT_FALSE(fs::exists(one / "summary.json"));
  const Result resumed = sh(base);
  ASSERT_EQ(resumed.code, 0) << resumed.output;
  EXPECT_NE(resumed.output.find("1 to run (1 resumed), 3 reused"), std::string::npos) << resumed.output;
  {
    // The first pass, the stopped run and its resume on the same threads:
    // the 6-digit cells agree to one unit of their last digit (at most
    // 1e-5 of the value). On another thread count the belief differs by
    // rounding, and a discrete choice on it (a reading at the noise
    // adaptation's gate, a near tie of two views) may then differ.
    const fs::path before = dir / "metrics_before.csv";
    std::ofstream(before) << metrics_before;
    const auto a = csv(one / "metrics.csv"), b = csv(before);
    ASSERT_EQ(a.size(), b.size());
    for (size_t r = 0; r < a.size(); ++r) {
      ASSERT_EQ(a[r].size(), b[r].size()) << "row " << r;
      for (size_t c = 0; c < a[r].size(); ++c) {
        if (a[r][c] == b[r][c]) continue;
        const double x = std::stod(a[r][c]), y = std::stod(b[r][c]);
        EXPECT_LE(std::abs(x - y), 1.1e-5 * std::abs(y)) << "row " << r << ", column " << c << ": " << a[r][c] << " vs " << b[r][c];
      }
    }
  }

  // Another config in the same directory: not reused.
  const Result changed = sh(std::string(fieldsense::build_paths::executable()) + " compare " + fieldsense::build_paths::source_dir() +
                            "/configs/small.yaml --policies fixed --seeds 1 --set run.end_time=35 --set ground_truth.cache_dir=" +
                            fieldsense::build_paths::truth_cache() + " -o " + dir.string());
  ASSERT_EQ(changed.code, 0) << changed.output;
  EXPECT_NE(changed.output.find("1 to run (0 resumed), 0 reused"), std::string::npos) << changed.output;

  // Runs too short for their averages (20 s: 3 s after initialization)
  // are tabled but not ranked, unless --allow-short.
  const std::string short_cmd = std::string(fieldsense::build_paths::executable()) + " compare " + fieldsense::build_paths::source_dir() +
                                "/configs/small.yaml --policies fixed,max_information --seeds 1 --set run.end_time=20 --set ground_truth.cache_dir=" +
                                fieldsense::build_paths::truth_cache() + " -q -o " + (dir / "short").string();
  const Result short_runs = sh(short_cmd);
  ASSERT_EQ(short_runs.code, 0) << short_runs.output;
  EXPECT_NE(short_runs.output.find("compare: not ranked: the averages after initialization cover only 3.1 s"), std::string::npos)
      << short_runs.output;
  const auto md_text = [](const fs::path& p) {
    std::ifstream in(p);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  std::string short_md = md_text(dir / "short" / "compare.md");
  EXPECT_NE(short_md.find("## Not ranked"), std::string::npos) << short_md;
  EXPECT_EQ(short_md.find("## Reduction of the mean error"), std::string::npos) << short_md;
  ASSERT_EQ(sh(short_cmd + " --allow-short").code, 0);
  short_md = md_text(dir / "short" / "compare.md");
  EXPECT_NE(short_md.find("**Too short** (ranked with --allow-short)"), std::string::npos) << short_md;
  EXPECT_NE(short_md.find("| max_information | fixed |"), std::string::npos) << short_md;

  // A policy that does not exist is named, and nothing runs.
  const Result bad = sh(std::string(fieldsense::build_paths::executable()) + " compare --policies fixed,greedy -o " + (dir / "bad").string());
  EXPECT_EQ(bad.code, 1) << bad.output;
  EXPECT_NE(bad.output.find("'greedy' is not a policy"), std::string::npos) << bad.output;
  EXPECT_FALSE(fs::exists(dir / "bad"));
  fs::remove_all(dir);
}

// fixed_best runs `fixed` at each of the planning.fixed_search hemisphere
// views and keeps, as its row, the view with the lowest mean exterior
// error over the seeds: checked here by brute force over the runs' own
// summary.json files (3 views × 2 seeds). The runs are planning.fixed_view
// 0, 1, 2 (their configs say so), and the information policy's reduction
// against fixed_best is tabled.
TEST(Compare, FixedBestIsTheBestFixedViewInHindsight) {
  const fs::path dir = fs::temp_directory_path() / ("fs_compare_best_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const Result r = sh(std::string(fieldsense::build_paths::executable()) + " compare " + fieldsense::build_paths::source_dir() +
                      "/configs/small.yaml --policies fixed_best,max_information --seeds 2 --set run.end_time=40 --set planning.fixed_search=3"
                      " --set ground_truth.cache_dir=" + fieldsense::build_paths::truth_cache() + " -q -o " + dir.string());
  ASSERT_EQ(r.code, 0) << r.output;
  const auto rows = csv(dir / "compare.csv");
  ASSERT_EQ(rows.size(), 9u);  // header + 3 views × 2 seeds + max_information × 2
  const auto& h = rows[0];
  const auto col = [&](const std::string& name) { return static_cast<size_t>(std::find(h.begin(), h.end(), name) - h.begin()); };
  std::map<int, std::vector<double>> by_view;
  for (size_t i = 1; i < rows.size(); ++i) {
    ASSERT_EQ(rows[i][col("status")], "ok");
    if (rows[i][col("fixed_view")].empty()) continue;
    const int k = std::stoi(rows[i][col("fixed_view")]);
    EXPECT_EQ(rows[i][col("policy")], "fixed");
    const fs::path run = dir / rows[i][col("run_dir")];
    std::ifstream cfg(run / "config.yaml");
    const std::string yaml((std::istreambuf_iterator<char>(cfg)), {});
    EXPECT_NE(yaml.find("fixed_view: " + std::to_string(k)), std::string::npos) << yaml;
    const nlohmann::json s = nlohmann::json::parse(std::ifstream(run / "summary.json"));
    by_view[k].push_back(s["after_initialization"]["mean_abs_err_ext_K"].get<double>());
  }
  ASSERT_EQ(by_view.size(), 3u);
  int best = -1;
  double best_mean = INFINITY;
  std::vector<double> means;
  for (const auto& [k, v] : by_view) {
    ASSERT_EQ(v.size(), 2u);
    means.push_back((v[0] + v[1]) / 2);
    if (means.back() < best_mean) best = k, best_mean = means.back();
  }
  // The views differ (else the test could not tell them apart).
  EXPECT_GT(*std::max_element(means.begin(), means.end()) - *std::min_element(means.begin(), means.end()), 0.05);
  std::ifstream md_in(dir / "compare.md");
  const std::string md((std::istreambuf_iterator<char>(md_in)), std::istreambuf_iterator<char>());
  const std::string head = "| fixed_best (view " + std::to_string(best) + ") | 2 | ";
  const size_t at = md.find(head);
  ASSERT_NE(at, std::string::npos) << md;
  double md_mean = NAN;
  ASSERT_EQ(std::sscanf(md.c_str() + at + head.size(), "%lf", &md_mean), 1) << md.substr(at, 80);
  EXPECT_NEAR(md_mean, best_mean, 0.0051) << md;
  EXPECT_NE(md.find("| max_information | fixed_best |"), std::string::npos) << md;
  fs::remove_all(dir);
}

// --filters runs every policy with each filter kind: one row per policy ×
// filter × seed, each run's config holding its filter.kind, the table per
// policy/filter; the ensemble's and the dense filter's errors are their own
// (the exact filter's within 5% of the sparse one's). A kind that does not
// exist is named.
TEST(Compare, VariesTheFilterKind) {
  const fs::path dir = fs::temp_directory_path() / ("fs_compare_filters_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const std::string exe = fieldsense::build_paths::executable();
  const Result r = sh(exe + " compare " + fieldsense::build_paths::source_dir() +
                      "/configs/small.yaml --policies max_information --filters sparse,dense,ensemble --seeds 1 --set run.end_time=40"
                      " --set ground_truth.cache_dir=" + fieldsense::build_paths::truth_cache() + " -q -o " + dir.string());
  ASSERT_EQ(r.code, 0) << r.output;
  const auto rows = csv(dir / "compare.csv");
  ASSERT_EQ(rows.size(), 4u);  // header + 3 filters
  const auto& h = rows[0];
  const auto col = [&](const std::string& name) { return static_cast<size_t>(std::find(h.begin(), h.end(), name) - h.begin()); };
  std::map<std::string, double> ext;
  for (size_t i = 1; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i][col("status")], "ok");
    const std::string kind = rows[i][col("filter")];
    EXPECT_EQ(rows[i][col("run_dir")], "max_information-" + kind + "-seed1");
    std::ifstream cfg(dir / rows[i][col("run_dir")] / "config.yaml");
    const std::string yaml((std::istreambuf_iterator<char>(cfg)), {});
    EXPECT_NE(yaml.find("kind: " + kind), std::string::npos) << yaml;
    ext[kind] = std::stod(rows[i][col("mean_abs_err_ext_K")]);
  }
  ASSERT_EQ(ext.size(), 3u);
  EXPECT_NEAR(ext["dense"], ext["sparse"], 0.05 * ext["sparse"]);
  EXPECT_NE(ext["ensemble"], ext["sparse"]);
  std::ifstream md_in(dir / "compare.md");
  const std::string md((std::istreambuf_iterator<char>(md_in)), {});
  for (const char* label : {"| max_information/sparse | 1 |", "| max_information/dense | 1 |", "| max_information/ensemble | 1 |"})
    EXPECT_NE(md.find(label), std::string::npos) << label << "\n" << md;
  const Result bad = sh(exe + " compare --filters sparse,kalman -o " + (dir / "bad").string());
  EXPECT_EQ(bad.code, 1) << bad.output;
  EXPECT_NE(bad.output.find("'kalman' is not a filter kind"), std::string::npos) << bad.output;
  fs::remove_all(dir);
}

}  // namespace

// Several scenarios in one call: each compared into its folder (its file's
// stem), scenarios.csv holding each scenario's per-policy mean as its own
// compare.csv gives it, scenarios.md the best active policy's reduction
// against fixed_best and max_uncertainty recomputed here; two configs that
// would share a folder are refused before any run.
TEST(Compare, OverScenariosTablesEachScenarioAndTheBestActivePolicy) {
  const fs::path dir = fs::temp_directory_path() / ("fs_compare_scenarios_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string src = fieldsense::build_paths::source_dir();
  {  // a second scenario: the small part with a slower camera (same truth)
    std::ifstream in(src + "/configs/small.yaml");
    std::string yaml((std::istreambuf_iterator<char>(in)), {});
    const size_t at = yaml.find("name: small");
    ASSERT_NE(at, std::string::npos);
    yaml.replace(at, 11, "name: small_slow");
    std::ofstream(dir / "small_slow.yaml") << yaml << "\nrobot:\n  joint_speed: 0.5\n";
  }
  const std::string exe = fieldsense::build_paths::executable();
  const std::string common = " --policies fixed_best,max_uncertainty,max_information --seeds 1 --set run.end_time=40 --set planning.fixed_search=2 --allow-short"
                             " --set ground_truth.cache_dir=" + std::string(fieldsense::build_paths::truth_cache()) + " -q";
  const Result r = sh(exe + " compare " + src + "/configs/small.yaml " + (dir / "small_slow.yaml").string() + common + " -o " + (dir / "out").string());
  ASSERT_EQ(r.code, 0) << r.output;
  // Each scenario's mean exterior error per policy from its own compare.csv
  // (fixed_best: its best view).
  std::map<std::string, std::map<std::string, double>> err;
  for (const std::string folder : {"small", "small_slow"}) {
    const auto rows = csv(dir / "out" / folder / "compare.csv");
    ASSERT_EQ(rows.size(), 5u) << folder;  // header + 2 views + 2 policies
    const auto& h = rows[0];
    const auto col = [&](const std::string& name) { return static_cast<size_t>(std::find(h.begin(), h.end(), name) - h.begin()); };
    double best = INFINITY;
    for (size_t i = 1; i < rows.size(); ++i) {
      ASSERT_EQ(rows[i][col("status")], "ok");
      const double e = std::stod(rows[i][col("mean_abs_err_ext_K")]);
      if (!rows[i][col("fixed_view")].empty()) best = std::min(best, e);
      else err[folder][rows[i][col("policy")]] = e;
    }
    err[folder]["fixed_best"] = best;
  }
  const auto rows = csv(dir / "out" / "scenarios.csv");
  ASSERT_EQ(rows.size(), 7u);  // header + 2 scenarios × 3 policies
  const auto& h = rows[0];
  const auto col = [&](const std::string& name) { return static_cast<size_t>(std::find(h.begin(), h.end(), name) - h.begin()); };
  for (size_t i = 1; i < rows.size(); ++i)
    EXPECT_NEAR(std::stod(rows[i][col("mean_abs_err_ext_K")]), err[rows[i][col("folder")]][rows[i][col("policy")]], 1e-3)
        << rows[i][col("folder")] << " " << rows[i][col("policy")];
  std::ifstream md_in(dir / "out" / "scenarios.md");
  const std::string md((std::istreambuf_iterator<char>(md_in)), {});
  for (const std::string name : {"small", "small_slow"}) {  // each scenario's name is its folder's here
    const auto& e = err[name];
    const std::string best = e.at("max_information") < e.at("max_uncertainty") ? "max_information" : "max_uncertainty";
    char b[200];
    std::snprintf(b, sizeof b, "| %s | %s | %.2f | %.1f %% | %.1f %% |", name.c_str(), best.c_str(), e.at(best),
                  100 * (e.at("fixed_best") - e.at(best)) / e.at("fixed_best"), 100 * (e.at("max_uncertainty") - e.at(best)) / e.at("max_uncertainty"));
    EXPECT_NE(md.find(b), std::string::npos) << b << "\n" << md;
  }
  EXPECT_TRUE(fs::exists(dir / "out" / "scenarios.png"));
  EXPECT_NE(err["small"]["max_information"], err["small_slow"]["max_information"]);  // the scenarios differ
  // Two configs with one stem.
  fs::create_directories(dir / "other");
  fs::copy_file(src + "/configs/small.yaml", dir / "other" / "small.yaml");
  const Result dup = sh(exe + " compare " + src + "/configs/small.yaml " + (dir / "other" / "small.yaml").string() + common + " -o " +
                        (dir / "dup").string());
  EXPECT_NE(dup.code, 0);
  EXPECT_NE(dup.output.find("would share the folder 'small'"), std::string::npos) << dup.output;
  EXPECT_FALSE(fs::exists(dir / "dup" / "small"));
  fs::remove_all(dir);
}
