#include "fieldsense/runner/experiment/run_statistics.h"

#include <cmath>
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

#include "fieldsense/error.h"
#include "fieldsense/filter/innovation.h"

namespace fieldsense::runner {
namespace {

// A CSV file as columns by header name (numbers; "nan" and text as NaN).
std::map<std::string, std::vector<double>> read_columns(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot read");
  std::string line;
  std::vector<std::string> names;
  if (!std::getline(in, line)) return {};
  {
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) names.push_back(c);
  }
  std::map<std::string, std::vector<double>> cols;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    size_t k = 0;
    for (std::string c; std::getline(ss, c, ',') && k < names.size(); ++k) {
      char* end = nullptr;
      const double v = std::strtod(c.c_str(), &end);
      cols[names[k]].push_back(end != c.c_str() ? v : NAN);
    }
    for (; k < names.size(); ++k) cols[names[k]].push_back(NAN);
  }
  return cols;
}

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  const size_t h = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(h), v.end());
  if (v.size() % 2) return v[h];
  const double a = v[h];
  return 0.5 * (a + *std::max_element(v.begin(), v.begin() + static_cast<long>(h)));
}

bool outside_band(double value, int dof) {
  const auto [lo, hi] = filter::chi_squared_band(dof, 0.95);
  return value < lo || value > hi;
}

}  // namespace

const char* ErrorBudget::age_name(int age) {
  static const char* names[kAges] = {"in the latest capture", "within 10 s", "more than 10 s ago", "never"};
  return names[std::clamp(age, 0, kAges - 1)];
}

int ErrorBudget::age_of(double t, double last_measured, double last_capture) {
  if (!std::isfinite(last_measured)) return 3;
  if (last_measured >= last_capture) return 0;
  return t - last_measured <= 10 ? 1 : 2;
}

void ErrorBudget::add(int age, bool exterior, double err, double variance) {
  Cell& c = cells[static_cast<size_t>(age)][exterior ? 1 : 0];
  c.points += 1, c.abs_err += std::abs(err), c.err += err;
  if (variance > 0) c.z2 += err * err / variance;
}

ErrorBudget& ErrorBudget::operator+=(const ErrorBudget& o) {
  for (int a = 0; a < kAges; ++a)
    for (int e = 0; e < 2; ++e) {
      Cell& c = cells[static_cast<size_t>(a)][static_cast<size_t>(e)];
      const Cell& d = o.cells[static_cast<size_t>(a)][static_cast<size_t>(e)];
      c.points += d.points, c.abs_err += d.abs_err, c.err += d.err, c.z2 += d.z2;
    }
  rows += o.rows;
  return *this;
}

std::vector<double> ErrorBudget::flatten() const {
  std::vector<double> v;
  for (const auto& row : cells)
    for (const Cell& c : row) v.insert(v.end(), {c.points, c.abs_err, c.err, c.z2});
  v.push_back(static_cast<double>(rows));
  return v;
}

ErrorBudget ErrorBudget::unflatten(const std::vector<double>& v) {
  ErrorBudget b;
  if (v.size() != kAges * 2 * 4 + 1)
    throw InputError("error budget: " + std::to_string(v.size()) + " numbers, expected " + std::to_string(kAges * 2 * 4 + 1));
  size_t k = 0;
  for (auto& row : b.cells)
    for (Cell& c : row) c.points = v[k], c.abs_err = v[k + 1], c.err = v[k + 2], c.z2 = v[k + 3], k += 4;
  b.rows = static_cast<long>(v[k]);
  return b;
}

RunConsistency run_consistency(const std::string& directory, double after) {
  RunConsistency c;
  const auto m = read_columns(directory + "/metrics.csv");
  if (m.count("nees") && m.count("nees_dof") && m.count("time_s")) {
    std::vector<double> r;
    long out = 0;
    const auto& t = m.at("time_s");
    for (size_t i = 0; i < t.size(); ++i) {
      const double nees = m.at("nees")[i], dof = m.at("nees_dof")[i];
      if (!(t[i] > after) || !std::isfinite(nees) || !(dof > 0)) continue;
      r.push_back(nees / dof);
      out += outside_band(nees, static_cast<int>(dof));
    }
    c.nees_rows = static_cast<long>(r.size());
    if (!r.empty()) {
      double s = 0;
      for (double x : r) s += x;
      c.nees_per_dof = s / static_cast<double>(r.size());
      c.nees_per_dof_median = median(r);
      c.nees_outside = static_cast<double>(out) / static_cast<double>(r.size());
    }
  }
  const auto v = read_columns(directory + "/views.csv");
  if (v.count("nis") && v.count("nis_dof") && v.count("time_s")) {
    std::vector<double> r;
    double nis = 0, mean = 0, gated = 0;
    long out = 0, dof_sum = 0, means = 0, gated_dof = 0;
    const auto& t = v.at("time_s");
    for (size_t i = 0; i < t.size(); ++i) {
      const double x = v.at("nis")[i], dof = v.at("nis_dof")[i];
      if (!(t[i] > after) || !std::isfinite(x) || !(dof > 0)) continue;
      r.push_back(x / dof);
      nis += x, dof_sum += static_cast<long>(dof);
      out += outside_band(x, static_cast<int>(dof));
      if (v.count("innovation_mean_K") && std::isfinite(v.at("innovation_mean_K")[i])) mean += v.at("innovation_mean_K")[i], ++means;
      if (v.count("nis_gated") && v.count("nis_gated_dof") && std::isfinite(v.at("nis_gated")[i]))
        gated += v.at("nis_gated")[i], gated_dof += static_cast<long>(v.at("nis_gated_dof")[i]);
    }
    if (gated_dof > 0) c.nis_gated_per_dof = gated / static_cast<double>(gated_dof);
    if (dof_sum > 0 && v.count("nis_gated_dof")) c.beyond_gate = 1.0 - static_cast<double>(gated_dof) / static_cast<double>(dof_sum);
    c.nis_captures = static_cast<long>(r.size());
    c.nis_dof = dof_sum;
    if (!r.empty()) {
      c.nis_per_dof = nis / static_cast<double>(dof_sum);
      c.nis_per_dof_median = median(r);
      const auto [lo, hi] = filter::chi_squared_band(static_cast<int>(dof_sum), 0.95);
      c.nis_band_low = lo / static_cast<double>(dof_sum), c.nis_band_high = hi / static_cast<double>(dof_sum);
      c.nis_outside = static_cast<double>(out) / static_cast<double>(r.size());
      if (means) c.innovation_mean = mean / static_cast<double>(means);
    }
    const auto last = [&](const char* k) -> double {
      if (!v.count(k)) return NAN;
      for (auto it = v.at(k).rbegin(); it != v.at(k).rend(); ++it)
        if (std::isfinite(*it)) return *it;
      return NAN;
    };
    c.noise_scale = last("noise_scale"), c.torch_noise_scale = last("torch_noise_scale"), c.measurement_variance = last("measurement_variance_K2");
  }
  return c;
}

std::string consistency_warning(const RunConsistency& c) {
  char buf[400];
  const bool gated_ok = std::isfinite(c.nis_gated_per_dof) && c.nis_gated_per_dof >= 0.5 && c.nis_gated_per_dof <= 2;
  const bool nees_off = std::isfinite(c.nees_per_dof) && (c.nees_per_dof > 2 || c.nees_per_dof < 0.5);
  if (std::isfinite(c.nis_per_dof) && (c.nis_per_dof > 2 || c.nis_per_dof < 0.5) && gated_ok && !nees_off) {
    std::snprintf(buf, sizeof buf,
                  "the innovations hold outliers: NIS/dof %.2f over %ld captures (%.2f–%.2f expected for a consistent filter), "
                  "%.1f %% of the readings beyond the gate (model.adaptive_gate); within it their normalized squares average %.2f "
                  "(1 when consistent)",
                  c.nis_per_dof, c.nis_captures, c.nis_band_low, c.nis_band_high, 100 * c.beyond_gate, c.nis_gated_per_dof);
    return buf;
  }
  if (std::isfinite(c.nis_per_dof) && (c.nis_per_dof > 2 || c.nis_per_dof < 0.5)) {
    std::snprintf(buf, sizeof buf,
                  "the belief is %s: its innovations' NIS/dof is %.2f over %ld captures (%.2f–%.2f expected for a consistent filter); "
                  "its uncertainty is not to be trusted",
                  c.nis_per_dof > 2 ? "overconfident" : "underconfident", c.nis_per_dof, c.nis_captures, c.nis_band_low, c.nis_band_high);
    return buf;
  }
  if (std::isfinite(c.nees_per_dof) && (c.nees_per_dof > 2 || c.nees_per_dof < 0.5)) {
    std::snprintf(buf, sizeof buf, "the belief is %s against the truth: NEES/dof %.2f over %ld rows (1 for a consistent filter)",
                  c.nees_per_dof > 2 ? "overconfident" : "underconfident", c.nees_per_dof, c.nees_rows);
    return buf;
  }
  return "";
}

std::string short_run_note(double init_end, double end) {
  char buf[400];
  if (end <= init_end)
    std::snprintf(buf, sizeof buf,
                  "the run ended at %.1f s, before the initialization period (the first active layers) ends at %.1f s: no averages "
                  "after it; run longer (run.end_time ≥ %.0f s)",
                  end, init_end, std::ceil(init_end + kMinSecondsForStatistics));
  else if (end - init_end < kMinSecondsForStatistics)
    std::snprintf(buf, sizeof buf,
                  "the averages after initialization cover only %.1f s (%.1f to %.1f s), fewer than %.0f s: not statistics of the run; "
                  "run longer (run.end_time ≥ %.0f s)",
                  end - init_end, init_end, end, kMinSecondsForStatistics, std::ceil(init_end + kMinSecondsForStatistics));
  else
    return "";
  return buf;
}

}  // namespace fieldsense::runner
