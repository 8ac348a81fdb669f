// Strict reading and writing of YAML scenario configs. The option structs
// list their keys once (`fields`, fieldsense/options.h); ConfigReader reads
// them (type and range checked, full key path in every message, unknown
// keys rejected), ConfigWriter emits the resolved config, ConfigKeyLister
// enumerates the keys with their ranges (docs/config.md is checked
// against it).
#pragma once

#include <yaml-cpp/yaml.h>

#include <limits>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "fieldsense/options.h"

namespace fieldsense::runner {

/// The candidate nearest to `name` by edit distance, if within
/// max(2, |name|/3) edits ("did you mean"); empty otherwise.
std::string closest_name(const std::string& name, const std::set<std::string>& candidates);

class ConfigReader {
 public:
  /// `root` is a mapping (or null: every key keeps its default); `file`
  /// names the source in messages; `overrides` maps a key path set on the
  /// command line ("model.dt") to its "--set" text, named in its messages
  /// instead of the file.
  ConfigReader(YAML::Node root, std::string file, std::map<std::string, std::string> overrides = {});

  /// Reads key into `value` if present (the default stays otherwise) and
  /// checks lo ≤ value ≤ hi (lo < value with lo_open).
  void field(const std::string& key, double& value, double lo = -kInf, double hi = kInf, bool lo_open = false);
  void field(const std::string& key, int& value, int lo = std::numeric_limits<int>::min(),
             int hi = std::numeric_limits<int>::max());
  void field(const std::string& key, bool& value);
  void field(const std::string& key, std::string& value, const std::set<std::string>& allowed = {});
  /// A non-empty list of numbers, each in [lo, hi] (lo < v with lo_open).
  void field(const std::string& key, std::vector<double>& value, double lo = -kInf, double hi = kInf, bool lo_open = false);
  /// A list of integers, each in [lo, hi]; [] allowed.
  void field(const std::string& key, std::vector<int>& value, int lo, int hi);
  /// An enum given by its name.
  template <typename E>
  void field(const std::string& key, E& value, const EnumNames<E>& names) {
    std::string name = enum_name(names, value);
    field(key, name, enum_names(names));
    for (const auto& [e, n] : names)
      if (n == name) value = e;
  }
  void begin_section(const std::string& key);
  /// Ends the innermost section; throws InputError for a key in it nobody read.
  void end_section();
  /// Checks the root for unknown keys.
  void finish();

 private:
  struct Level {
    YAML::Node node;
    std::string path;
    std::set<std::string> used;
  };
  std::vector<Level> stack_;
  std::string file_;
  std::map<std::string, std::string> overrides_;
  YAML::Node get(const std::string& key);
  /// "file:line" of n, or "--set 'k=v'" when full_path came from the command line.
  std::string origin(const std::string& full_path, const YAML::Node& n) const;
  /// origin + ": " + the key's path.
  std::string at(const std::string& key, const YAML::Node& n) const;
  std::string path(const std::string& key) const;
  void check_unknown(const Level& level) const;
};

class ConfigWriter {
 public:
  ConfigWriter();
  void field(const std::string& key, const double& value, double = 0, double = 0, bool = false);
  void field(const std::string& key, const int& value, int = 0, int = 0);
  void field(const std::string& key, const bool& value);
  void field(const std::string& key, const std::string& value, const std::set<std::string>& = {});
  void field(const std::string& key, const std::vector<double>& value, double = 0, double = 0, bool = false);
  void field(const std::string& key, const std::vector<int>& value, int, int);
  template <typename E>
  void field(const std::string& key, const E& value, const EnumNames<E>& names) {
    field(key, enum_name(names, value));
  }
  void begin_section(const std::string& key);
  void end_section();
  void finish() {}
  std::string str();

 private:
  YAML::Emitter out_;
};

/// One key of the config as docs/config.md's tables state it.
struct ConfigKey {
  std::string path;   ///< full key path, e.g. "model.dt"
  std::string range;  ///< "> 0", "≥ 0", "1e-06–100", "(0, 2]", "any", "bool", "`bead`, `deposition`", "text", "list, each > 0"
  std::string value;  ///< the default as the tables show it
};

/// A range as the tables show it: "> lo" / "≥ lo" without an upper end,
/// "lo–hi" closed, "(lo, hi]" open below, "any" unbounded.
std::string range_for_docs(double lo, double hi, bool lo_open);

class ConfigKeyLister {
 public:
  void field(const std::string& key, const double& v, double lo = -kInf, double hi = kInf, bool lo_open = false) {
    add(key, range_for_docs(lo, hi, lo_open), number_text(v));
  }
  void field(const std::string& key, const int& v, int lo = std::numeric_limits<int>::min(), int hi = std::numeric_limits<int>::max()) {
    add(key, range_for_docs(lo, hi == std::numeric_limits<int>::max() ? kInf : hi, false), std::to_string(v));
  }
  void field(const std::string& key, const bool& v) { add(key, "bool", v ? "true" : "false"); }
  void field(const std::string& key, const std::string& v, const std::set<std::string>& allowed = {});
  void field(const std::string& key, const std::vector<double>& v, double lo = -kInf, double hi = kInf, bool lo_open = false);
  void field(const std::string& key, const std::vector<int>& v, int lo, int hi);
  template <typename E>
  void field(const std::string& key, const E& v, const EnumNames<E>& names) {
    std::string r;
    for (const auto& n : names) r += (r.empty() ? "`" : ", `") + n.second + "`";
    std::string d("`");  // appended: GCC 12's -Wrestrict misfires on "`" + string&&
    d += enum_name(names, v);
    d += "`";
    add(key, r, d);
  }
  void begin_section(const std::string& key) { sections_.push_back(key); }
  void end_section() { sections_.pop_back(); }
  void finish() {}
  std::vector<ConfigKey> keys;  ///< in declaration order

 private:
  std::vector<std::string> sections_;
  void add(const std::string& key, std::string range, std::string value) { keys.push_back({prefix() + key, std::move(range), std::move(value)}); }
  std::string prefix() const {
    std::string p;
    for (const auto& s : sections_) p += s + ".";
    return p;
  }
};

}  // namespace fieldsense::runner
