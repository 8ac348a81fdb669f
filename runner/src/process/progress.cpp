#include "fieldsense/runner/process/progress.h"

#include <algorithm>
#include <cstdio>

namespace fieldsense::runner::process {

SimulationWork::SimulationWork(std::vector<double> activation) : birth_(std::move(activation)) {
  for (double& b : birth_) built_ |= b > 0, b = std::max(b, 0.0);
  std::sort(birth_.begin(), birth_.end());
  prefix_.assign(birth_.size() + 1, 0.0);
  for (size_t i = 0; i < birth_.size(); ++i) prefix_[i + 1] = prefix_[i] + birth_[i];
}

// ∫₀ᵗ #{nodes born by s} ds = Σ over nodes born by t of (t − birth).
double SimulationWork::integral_to(double t) const {
  const size_t k = static_cast<size_t>(std::lower_bound(birth_.begin(), birth_.end(), t) - birth_.begin());
  return static_cast<double>(k) * t - prefix_[k];
}

double SimulationWork::node_seconds(double t0, double t1) const { return integral_to(t1) - integral_to(t0); }

double SimulationWork::fraction(double t0, double t, double t_end) const {
  const double total = node_seconds(t0, t_end);
  if (!(total > 0)) return 1.0;
  return std::clamp(node_seconds(t0, t) / total, 0.0, 1.0);
}

std::string SimulationWork::estimate(double t0, double t_end) const {
  const double w = node_seconds(t0, t_end);
  const double* rate = built_ ? kBuiltNodeSecondsPerWallSecond : kPresentNodeSecondsPerWallSecond;
  char buf[200];
  std::snprintf(buf, sizeof buf, "%.2g node-s of work: %s to %s at the rates measured on 2 cores", w, format_duration(w / rate[1]).c_str(),
                format_duration(w / rate[0]).c_str());
  return buf;
}

std::string SimulationWork::progress(double t0, double t, double t_end, double wall) const {
  const double done = fraction(t0, t, t_end);
  char buf[200];
  if (done > 0 && done < 1)
    std::snprintf(buf, sizeof buf, "%.1f / %.1f s simulated (%.0f %% of the work), wall %s, about %s left", t, t_end, 100 * done,
                  format_duration(wall).c_str(), format_duration(wall * (1 - done) / done).c_str());
  else
    std::snprintf(buf, sizeof buf, "%.1f / %.1f s simulated (%.0f %% of the work), wall %s", t, t_end, 100 * done,
                  format_duration(wall).c_str());
  return buf;
}

std::string format_duration(double s) {
  char buf[32];
  if (s < 120) std::snprintf(buf, sizeof buf, "%.0f s", s);
  else if (s < 7200) std::snprintf(buf, sizeof buf, "%.1f min", s / 60);
  else std::snprintf(buf, sizeof buf, "%.1f h", s / 3600);
  return buf;
}

}  // namespace fieldsense::runner::process
