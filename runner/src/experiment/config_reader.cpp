#include "fieldsense/runner/experiment/config_reader.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "fieldsense/error.h"

namespace fieldsense::runner {
namespace {

std::string where(const std::string& file, const YAML::Node& n) {
  const YAML::Mark m = n.Mark();
  if (m.line < 0) return file;
  return file + ":" + std::to_string(m.line + 1);
}

std::string scalar_text(const YAML::Node& n) { return n.IsScalar() ? n.Scalar() : "<not a scalar>"; }

// Levenshtein distance (insertions, deletions, substitutions).
size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diag = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

}  // namespace

std::string closest_name(const std::string& name, const std::set<std::string>& candidates) {
  std::string best;
  size_t best_d = std::max<size_t>(2, name.size() / 3) + 1;
  for (const auto& c : candidates) {
    const size_t d = edit_distance(name, c);
    if (d < best_d) best_d = d, best = c;
  }
  return best;
}

ConfigReader::ConfigReader(YAML::Node root, std::string file, std::map<std::string, std::string> overrides)
    : file_(std::move(file)), overrides_(std::move(overrides)) {
  if (root && !root.IsNull() && !root.IsMap())
    throw InputError(where(file_, root) + ": the config must be a mapping of keys to values");
  stack_.push_back({root, "", {}});
}

std::string ConfigReader::origin(const std::string& full_path, const YAML::Node& n) const {
  // The key itself, or a section the command line created (--set a.b=1 makes a).
  for (const auto& [key, text] : overrides_)
    if (key == full_path || key.rfind(full_path + ".", 0) == 0) return "--set '" + text + "'";
  return where(file_, n);
}

std::string ConfigReader::at(const std::string& key, const YAML::Node& n) const {
  return origin(path(key), n) + ": " + path(key);
}

std::string ConfigReader::path(const std::string& key) const {
  const std::string& p = stack_.back().path;
  return p.empty() ? key : p + "." + key;
}

YAML::Node ConfigReader::get(const std::string& key) {
  Level& l = stack_.back();
  l.used.insert(key);
  if (!l.node || l.node.IsNull()) return YAML::Node(YAML::NodeType::Undefined);
  // Const access: a missing key must not create a node in the tree.
  const YAML::Node& node = l.node;
  return node[key];
}

void ConfigReader::field(const std::string& key, double& value, double lo, double hi, bool lo_open) {
  const YAML::Node n = get(key);
  if (!n) return;
  double v = 0;
  try {
    v = n.as<double>();
  } catch (const YAML::Exception&) {
    throw InputError(at(key, n) + " = '" + scalar_text(n) + "': expected a number");
  }
  if (!in_range(v, lo, hi, lo_open))
    throw InputError(at(key, n) + " = " + number_text(v) + ": must be finite and in " + range_text(lo, hi, lo_open));
  value = v;
}

void ConfigReader::field(const std::string& key, int& value, int lo, int hi) {
  const YAML::Node n = get(key);
  if (!n) return;
  int v = 0;
  try {
    v = n.as<int>();
  } catch (const YAML::Exception&) {
    throw InputError(at(key, n) + " = '" + scalar_text(n) + "': expected an integer");
  }
  if (v < lo || v > hi)
    throw InputError(at(key, n) + " = " + std::to_string(v) + ": must be in [" +
                     std::to_string(lo) + ", " + std::to_string(hi) + "]");
  value = v;
}

void ConfigReader::field(const std::string& key, bool& value) {
  const YAML::Node n = get(key);
  if (!n) return;
  try {
    value = n.as<bool>();
  } catch (const YAML::Exception&) {
    throw InputError(at(key, n) + " = '" + scalar_text(n) + "': expected true or false");
  }
}

void ConfigReader::field(const std::string& key, std::string& value, const std::set<std::string>& allowed) {
  const YAML::Node n = get(key);
  if (!n) return;
  if (!n.IsScalar()) throw InputError(at(key, n) + ": expected a string");
  const std::string v = n.Scalar();
  if (!allowed.empty() && !allowed.count(v)) throw InputError(at(key, n) + " = '" + v + "': must be " + one_of(allowed));
  value = v;
}

void ConfigReader::field(const std::string& key, std::vector<double>& value, double lo, double hi, bool lo_open) {
  const YAML::Node n = get(key);
  if (!n) return;
  if (!n.IsSequence() || n.size() == 0)
    throw InputError(at(key, n) + ": expected a non-empty list of numbers, e.g. [300, 1700]");
  std::vector<double> out;
  for (size_t i = 0; i < n.size(); ++i) {
    double v = 0;
    try {
      v = n[i].as<double>();
    } catch (const YAML::Exception&) {
      throw InputError(at(key, n[i]) + "[" + std::to_string(i) + "] = '" + scalar_text(n[i]) +
                       "': expected a number");
    }
    if (!in_range(v, lo, hi, lo_open))
      throw InputError(at(key, n[i]) + "[" + std::to_string(i) + "] = " + number_text(v) + ": must be finite and in " +
                       range_text(lo, hi, lo_open));
    out.push_back(v);
  }
  value = out;
}

void ConfigReader::field(const std::string& key, std::vector<int>& value, int lo, int hi) {
  const YAML::Node n = get(key);
  if (!n) return;
  if (!n.IsSequence()) throw InputError(at(key, n) + ": expected a list of integers, e.g. [3, 7] (or [] for none)");
  std::vector<int> out;
  for (size_t i = 0; i < n.size(); ++i) {
    int v = 0;
    try {
      v = n[i].as<int>();
    } catch (const YAML::Exception&) {
      throw InputError(at(key, n[i]) + "[" + std::to_string(i) + "] = '" + scalar_text(n[i]) + "': expected an integer");
    }
    if (v < lo || v > hi)
      throw InputError(at(key, n[i]) + "[" + std::to_string(i) + "] = " + std::to_string(v) + ": must be in [" + std::to_string(lo) + ", " +
                       std::to_string(hi) + "]");
    out.push_back(v);
  }
  value = out;
}

void ConfigReader::begin_section(const std::string& key) {
  const YAML::Node n = get(key);
  if (n && !n.IsNull() && !n.IsMap())
    throw InputError(at(key, n) + " must be a mapping of keys to values");
  stack_.push_back({n, path(key), {}});
}

void ConfigReader::check_unknown(const Level& l) const {
  if (!l.node || l.node.IsNull()) return;
  std::map<std::string, YAML::Node> seen;
  for (const auto& kv : l.node) {
    if (!kv.first.IsScalar())  // YAML allows `? [a, b]` or `{a: 1}: 2`; a config key is a name
      throw InputError(where(file_, kv.first) + ": a key of " + (l.path.empty() ? "the top level" : "'" + l.path + "'") +
                       " is a " + (kv.first.IsSequence() ? "sequence" : kv.first.IsMap() ? "mapping" : "null") +
                       "; keys must be names");
    const std::string k = kv.first.Scalar();
    const std::string full_key = l.path.empty() ? k : l.path + "." + k;
    if (seen.count(k))  // YAML forbids it; yaml-cpp would keep the first silently
      throw InputError(origin(full_key, kv.first) + ": duplicate key '" + full_key + "' (first at " + where(file_, seen[k]) + ")");
    seen[k] = kv.first;
    if (l.used.count(k)) continue;
    const std::string full = l.path.empty() ? k : l.path + "." + k;
    const std::string near = closest_name(k, l.used);
    throw InputError(origin(full, kv.first) + ": unknown key '" + full + "'" +
                     (near.empty() ? "" : " (did you mean '" + (l.path.empty() ? near : l.path + "." + near) + "'?)") +
                     "; docs/config.md lists the keys");
  }
}

void ConfigReader::end_section() {
  check_unknown(stack_.back());
  stack_.pop_back();
}

void ConfigReader::finish() { check_unknown(stack_.front()); }

namespace {
// A bound as the tables write it: powers of ten from 1e4 up and below 1e-3
// as 1eN, the rest as the messages show numbers.
std::string bound_text(double v) {
  const double e = std::round(std::log10(std::abs(v)));
  if (v > 0 && (e >= 4 || e <= -4) && std::abs(v - std::pow(10.0, e)) <= 1e-12 * v) return "1e" + std::to_string(static_cast<int>(e));
  return number_text(v);
}
}  // namespace

std::string range_for_docs(double lo, double hi, bool lo_open) {
  if (lo == -kInf && hi == kInf) return "any";
  std::string r;  // appended, not prepended: GCC 12's -Wrestrict misfires on "(" + string
  if (hi == kInf) {
    r = lo_open ? "> " : "≥ ";
    r += bound_text(lo);
  } else if (lo_open) {
    r = "(";
    r += bound_text(lo);
    r += ", ";
    r += bound_text(hi);
    r += "]";
  } else {
    r = bound_text(lo);
    r += "–";
    r += bound_text(hi);
  }
  return r;
}

void ConfigKeyLister::field(const std::string& key, const std::string& v, const std::set<std::string>& allowed) {
  std::string r;
  for (const auto& a : allowed) r += (r.empty() ? "`" : ", `") + a + "`";
  add(key, r.empty() ? "text" : r, v.empty() ? "\"\"" : "`" + v + "`");
}

void ConfigKeyLister::field(const std::string& key, const std::vector<double>& v, double lo, double hi, bool lo_open) {
  std::string d;
  for (double x : v) d += (d.empty() ? "" : ", ") + number_text(x);
  add(key, "list, each " + range_for_docs(lo, hi, lo_open), "[" + d + "]");
}

void ConfigKeyLister::field(const std::string& key, const std::vector<int>& v, int lo, int hi) {
  std::string d;
  for (int x : v) d += (d.empty() ? "" : ", ") + std::to_string(x);
  add(key, "list, each " + range_for_docs(lo, hi, false), "[" + d + "]");
}

ConfigWriter::ConfigWriter() {
  out_.SetDoublePrecision(17);
  out_ << YAML::BeginMap;
}
void ConfigWriter::field(const std::string& key, const double& v, double, double, bool) {
  out_ << YAML::Key << key << YAML::Value << v;
}
void ConfigWriter::field(const std::string& key, const int& v, int, int) { out_ << YAML::Key << key << YAML::Value << v; }
void ConfigWriter::field(const std::string& key, const bool& v) { out_ << YAML::Key << key << YAML::Value << v; }
void ConfigWriter::field(const std::string& key, const std::string& v, const std::set<std::string>&) {
  out_ << YAML::Key << key << YAML::Value << v;
}
void ConfigWriter::field(const std::string& key, const std::vector<double>& v, double, double, bool) {
  out_ << YAML::Key << key << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (double x : v) out_ << x;
  out_ << YAML::EndSeq;
}
void ConfigWriter::field(const std::string& key, const std::vector<int>& v, int, int) {
  out_ << YAML::Key << key << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (int x : v) out_ << x;
  out_ << YAML::EndSeq;
}
void ConfigWriter::begin_section(const std::string& key) { out_ << YAML::Key << key << YAML::Value << YAML::BeginMap; }
void ConfigWriter::end_section() { out_ << YAML::EndMap; }
std::string ConfigWriter::str() {
  out_ << YAML::EndMap;
  return std::string(out_.c_str()) + "\n";
}

}  // namespace fieldsense::runner
