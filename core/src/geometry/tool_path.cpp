#include "fieldsense/geometry/tool_path.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "fieldsense/error.h"

namespace fieldsense::geometry {

int ToolPath::segment_at(double t) const {
  if (segments.empty()) return -1;
  auto it = std::upper_bound(segments.begin(), segments.end(), t,
                             [](double tt, const PathSegment& s) { return tt < s.t_end; });
  if (it == segments.end()) return static_cast<int>(segments.size()) - 1;
  return static_cast<int>(it - segments.begin());
}

Eigen::Vector3d ToolPath::position(double t) const {
  const int k = segment_at(t);
  if (k < 0) return Eigen::Vector3d::Zero();
  const PathSegment& s = segments[static_cast<size_t>(k)];
  const double dur = s.t_end - s.t_start;
  const double a = dur > 0 ? std::clamp((t - s.t_start) / dur, 0.0, 1.0) : 1.0;
  return s.p_start + a * (s.p_end - s.p_start);
}

int ToolPath::num_layers() const {
  int n = 0;
  for (const PathSegment& s : segments) n = std::max(n, s.layer + 1);
  return n;
}

ToolPath tool_path_from_rows(const std::vector<ScanRow>& rows) {
  if (rows.empty()) throw InputError("scan path: no rows");
  if (rows[0].mode != 1) throw InputError("scan path: row 1 must be a spot (mode 1) that places the torch");
  // Layers: distinct z of depositing rows, in increasing order.
  std::map<double, int> layer_of_z;
  for (const ScanRow& r : rows)
    if (r.power > 0) layer_of_z.emplace(r.p.z(), 0);
  int l = 0;
  for (auto& [z, idx] : layer_of_z) idx = l++;
  ToolPath path;
  Eigen::Vector3d cursor = rows[0].p;
  double t = 0;
  std::map<int, int> runs_in_layer;
  bool prev_depositing = false;
  int prev_layer = -1;
  for (size_t k = 0; k < rows.size(); ++k) {
    const ScanRow& r = rows[k];
    const std::string where = "scan path row " + std::to_string(k + 1);
    if (!r.p.allFinite() || !std::isfinite(r.power) || !std::isfinite(r.parameter))
      throw InputError(where + ": non-finite value");
    if (r.power < 0) throw InputError(where + ": power = " + std::to_string(r.power) + " W: must be ≥ 0");
    PathSegment s;
    s.power = r.power;
    s.t_start = t;
    if (r.mode == 0) {
      if (!(r.parameter > 0)) throw InputError(where + ": speed = " + std::to_string(r.parameter) + " m/s: must be > 0");
      s.p_start = cursor;
      s.p_end = r.p;
      t += (r.p - cursor).norm() / r.parameter;
    } else if (r.mode == 1) {
      if (!(r.parameter >= 0)) throw InputError(where + ": dwell = " + std::to_string(r.parameter) + " s: must be ≥ 0");
      s.p_start = s.p_end = r.p;
      t += r.parameter;
    } else {
      throw InputError(where + ": mode = " + std::to_string(r.mode) + ": must be 0 (line) or 1 (spot)");
    }
    s.t_end = t;
    cursor = r.p;
    if (s.depositing()) {
      s.layer = layer_of_z.at(r.p.z());
      if (!prev_depositing || prev_layer != s.layer) ++runs_in_layer[s.layer];
      s.bead = runs_in_layer[s.layer] - 1;
      prev_layer = s.layer;
    }
    prev_depositing = s.depositing();
    if (k == 0 && s.t_end == s.t_start && !s.depositing()) continue;  // the placing spot takes no time
    path.segments.push_back(s);
  }
  return path;
}

void write_scan_path(const std::string& file, const std::vector<ScanRow>& rows, const std::string& comment) {
  const std::string tmp = file + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    if (!out) throw InputError(file + ": cannot open for writing");
    out << "# fieldsense scan path (segment convention); units m, W, m/s, s\n";
    out << "# mode 0: line to (x, y, z) at speed = tParam; mode 1: spot at (x, y, z) for tParam seconds\n";
    if (!comment.empty()) {
      std::istringstream c(comment);
      for (std::string line; std::getline(c, line);) out << "# " << line << "\n";
    }
    out << "Mode X(m) Y(m) Z(m) Power(W) tParam\n";
    char buf[256];
    for (const ScanRow& r : rows) {
      std::snprintf(buf, sizeof buf, "%d %.17g %.17g %.17g %.17g %.17g\n", r.mode, r.p.x(), r.p.y(), r.p.z(), r.power,
                    r.parameter);
      out << buf;
    }
    if (!out) throw InputError(file + ": write failed");
  }
  std::filesystem::rename(tmp, file);
}

std::vector<ScanRow> read_scan_path(const std::string& file) {
  std::ifstream in(file);
  if (!in) throw InputError(file + ": cannot open scan path file");
  std::vector<ScanRow> rows;
  std::string line;
  int line_no = 0;
  bool header_seen = false;
  while (std::getline(in, line)) {
    ++line_no;
    const auto b = line.find_first_not_of(" \t\r");
    if (b == std::string::npos || line[b] == '#') continue;
    std::istringstream s(line);
    std::string first;
    s >> first;
    char* end = nullptr;
    const long mode = std::strtol(first.c_str(), &end, 10);
    if (end == first.c_str() || *end != '\0') {
      if (!header_seen && rows.empty()) {  // the column header line
        header_seen = true;
        continue;
      }
      throw InputError(file + ": line " + std::to_string(line_no) + ": mode '" + first + "' is not 0 or 1");
    }
    ScanRow r;
    r.mode = static_cast<int>(mode);
    double v[5];
    for (int k = 0; k < 5; ++k) {
      std::string tok;
      if (!(s >> tok))
        throw InputError(file + ": line " + std::to_string(line_no) + ": expected 6 columns 'mode x y z power parameter', found " +
                         std::to_string(k + 1));
      char* e2 = nullptr;
      v[k] = std::strtod(tok.c_str(), &e2);
      if (e2 == tok.c_str() || *e2 != '\0')
        throw InputError(file + ": line " + std::to_string(line_no) + ": '" + tok + "' is not a number");
    }
    std::string extra;
    if (s >> extra) throw InputError(file + ": line " + std::to_string(line_no) + ": more than 6 columns");
    if (r.mode != 0 && r.mode != 1)
      throw InputError(file + ": line " + std::to_string(line_no) + ": mode " + std::to_string(r.mode) + ": must be 0 or 1");
    r.p = Eigen::Vector3d(v[0], v[1], v[2]);
    r.power = v[3];
    r.parameter = v[4];
    rows.push_back(r);
  }
  if (rows.empty()) throw InputError(file + ": no scan path rows");
  return rows;
}

}  // namespace fieldsense::geometry
