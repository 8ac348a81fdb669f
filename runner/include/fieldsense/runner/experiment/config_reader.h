// Strict reading and writing of YAML scenario configs. One visit function
// per config struct lists its keys once; ConfigReader reads them (type and
// range checked, full key path in every message, unknown keys rejected),
// ConfigWriter emits the resolved config, ConfigKeyLister enumerates the
// keys (docs/config.md is checked against it).
#pragma once

#include <yaml-cpp/yaml.h>

#include <limits>
#include <map>
#include <set>
#include <string>
#include <vector>

namespace fieldsense::runner {

inline constexpr double kInf = std::numeric_limits<double>::infinity();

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
  void begin_section(const std::string& key);
  void end_section();
  void finish() {}
  std::string str();

 private:
  YAML::Emitter out_;
};

class ConfigKeyLister {
 public:
  template <typename T, typename... Rest>
  void field(const std::string& key, const T&, const Rest&...) { keys.push_back(prefix() + key); }
  void begin_section(const std::string& key) { sections_.push_back(key); }
  void end_section() { sections_.pop_back(); }
  void finish() {}
  std::vector<std::string> keys;  ///< full key paths, in declaration order

 private:
  std::vector<std::string> sections_;
  std::string prefix() const {
    std::string p;
    for (const auto& s : sections_) p += s + ".";
    return p;
  }
};

}  // namespace fieldsense::runner
