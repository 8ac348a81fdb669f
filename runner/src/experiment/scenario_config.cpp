#include "fieldsense/runner/experiment/scenario_config.h"

#include <filesystem>
#include <map>
#include <fstream>
#include <set>
#include <sstream>

#include "fieldsense/error.h"
#include "fieldsense/runner/experiment/config_reader.h"

namespace fieldsense::runner {
namespace {

// Options that apply to one filter kind only, set (not at their defaults)
// under another: refused rather than ignored, naming the first such key.
template <typename Options>
void refuse_unless_kind(const Options& given, FilterKind kind, FilterKind actual) {
  if (actual == kind) return;
  ConfigKeyLister set, defaults;
  Options::fields(set, given);
  const Options d;
  Options::fields(defaults, d);
  for (size_t k = 0; k < set.keys.size(); ++k)
    if (set.keys[k].value != defaults.keys[k].value)
      throw InputError("filter." + set.keys[k].path + " is set: applies to filter.kind = " + enum_name(kFilterKindNames, kind) +
                       " only (filter.kind = " + enum_name(kFilterKindNames, actual) + ")");
}

// The config's sections in file order: the option structs list their own
// keys and ranges (fields); what is listed here is the runner's own.
template <typename V, typename C>
void visit_experiment(V& v, C& c) {
  v.begin_section("run");
  static const std::set<std::string> kPolicies(planning::policy_names().begin(), planning::policy_names().end());
  v.field("policy", c.run.policy, kPolicies);
  v.field("seed", c.run.seed, 0, 2147483647);
  v.field("end_time", c.run.end_time, 0.0, 1e7);
  v.field("checkpoint_every", c.run.checkpoint_every, 0, 1000000);
  v.field("static_views", c.run.static_views, 0, 100000);
  v.end_section();
  v.begin_section("robot");
  static const std::set<std::string> kModels = {"ur5", "ur5e", "ur10"};
  v.field("model", c.robot.model, kModels);
  v.field("base", c.robot.base, -10.0, 10.0);
  v.field("base_yaw_deg", c.robot.base_yaw_deg, -360.0, 360.0);
  v.field("camera_offset", c.robot.camera_offset, 0.0, 1.0);
  v.field("settle_time", c.robot.settle_time, 0.0, 60.0);
  robot::MotionLimits::fields(v, c.robot.limits);
  v.field("keep_out_margin", c.robot.keep_out_margin, 0.0, 1.0);
  v.field("torch_height", c.robot.torch_height, 0.0, 2.0);
  v.field("torch_radius", c.robot.torch_radius, 0.0, 1.0);
  v.end_section();
  v.begin_section("camera");
  camera::IrCameraOptions::fields(v, c.camera);
  v.end_section();
  v.begin_section("sensing");
  v.field("visibility", c.sensing.visibility, kVisibilityNames);
  sensing::RaycastOptions::fields(v, c.sensing);
  v.field("gbar", c.sensing.gbar, 0.0, 0.5, true);
  sensing::NoiseModel::fields(v, c.sensing.noise);
  v.end_section();
  v.begin_section("planning");
  planning::ViewOptions::fields(v, c.planning);
  v.field("predict_to_arrival", c.planning.predict_to_arrival);
  v.end_section();
  v.begin_section("ground_truth");
  v.field("file", c.ground_truth.file);
  v.field("cache_dir", c.ground_truth.cache_dir);
  v.end_section();
}

template <typename V, typename C>
void visit_estimator(V& v, C& c) {
  v.begin_section("model");
  model::HeatModelOptions::fields(v, c.model);
  filter::NoiseAdaptationOptions::fields(v, c.adaptation);
  v.field("active_radius", c.mesh.active_radius, 0.0, 10.0);
  v.field("active_hold", c.mesh.active_hold, 0.0, 1e6);
  v.field("active_update", c.mesh.active_update, 0.0, 1e6, true);
  v.begin_section("cvode");
  model::CvodeOptions::fields(v, c.model.cvode);
  v.end_section();
  v.end_section();
  v.begin_section("filter");
  v.field("kind", c.filter_kind, kFilterKindNames);
  filter::InformationFilterOptions::fields(v, c.filter);
  filter::EnsembleOptions::fields(v, c.ensemble);
  filter::LowRankOptions::fields(v, c.low_rank);
  v.end_section();
}

template <typename V, typename C>
void visit(V& v, C& c, bool ground_truth_only = false) {
  if (!ground_truth_only) v.field("name", c.name);
  v.begin_section("part");
  // The mesh keys enter a ground-truth table's key only for mesh parts, so
  // AM tables cached before they existed keep their names.
  if (!ground_truth_only || c.part_kind != PartKind::kAm) {
    v.field("kind", c.part_kind, kPartKindNames);
    v.field("mesh_file", c.mesh.file);
    v.field("mesh_scale", c.mesh.scale, 0.0, kInf, true);
    static const std::set<std::string> kUp = {"y", "z"};
    v.field("mesh_up", c.mesh.up, kUp);
    v.field("mesh_subdivisions", c.mesh.subdivisions, 0, 4);
    v.field("duration", c.mesh.duration, 0.0, 1e6, true);
  }
  geometry::AmPartOptions::fields(v, c.part);
  v.end_section();
  if (!ground_truth_only) visit_estimator(v, c);
  v.begin_section("process");
  process::ProcessOptions::fields(v, c.process);
  v.end_section();
  if (!ground_truth_only) visit_experiment(v, c);
  v.finish();
}

// Sets root[a][b]... = value for an override "a.b.c=value".
void apply_override(YAML::Node& root, const std::string& kv) {
  const auto eq = kv.find('=');
  if (eq == std::string::npos || eq == 0) throw InputError("--set '" + kv + "': expected key.path=value");
  const std::string key = kv.substr(0, eq), value = kv.substr(eq + 1);
  std::vector<std::string> parts;
  std::stringstream s(key);
  for (std::string p; std::getline(s, p, '.');) {
    if (p.empty()) throw InputError("--set '" + kv + "': empty component in key path '" + key + "'");
    parts.push_back(p);
  }
  // yaml-cpp nodes are handles: keep each level's handle so that the
  // assignment lands in the tree.
  std::vector<YAML::Node> chain{root};
  for (size_t i = 0; i + 1 < parts.size(); ++i) {
    YAML::Node next = chain.back()[parts[i]];
    if (next && !next.IsNull() && !next.IsMap()) throw InputError("--set '" + kv + "': '" + parts[i] + "' is not a section");
    if (!next || next.IsNull()) {
      chain.back()[parts[i]] = YAML::Node(YAML::NodeType::Map);
      next = chain.back()[parts[i]];
    }
    chain.push_back(next);
  }
  try {
    chain.back()[parts.back()] = YAML::Load(value);
  } catch (const YAML::Exception& e) {
    throw InputError("--set '" + kv + "': value is not valid YAML: " + e.msg);
  }
}

}  // namespace

ScenarioConfig parse_scenario(const std::string& yaml_text, const std::string& source,
                              const std::vector<std::string>& overrides) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::ParserException& e) {
    throw InputError(source + ":" + std::to_string(e.mark.line + 1) + ": YAML syntax error: " + e.msg);
  }
  if (!root || root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
  if (!root.IsMap())
    throw InputError(source + ":" + std::to_string(root.Mark().line + 1) + ": the config must be a mapping of keys to values (name:, part:, model:, ...; docs/config.md), not a " +
                     (root.IsSequence() ? "list" : "single value"));
  std::map<std::string, std::string> set_on_command_line;
  for (const std::string& o : overrides) {
    apply_override(root, o);
    set_on_command_line[o.substr(0, o.find('='))] = o;
  }
  ScenarioConfig c;
  ConfigReader reader(root, source, set_on_command_line);
  visit(reader, c);
  if (c.part_kind == PartKind::kMesh && c.mesh.file.empty())
    throw InputError(source + ": part.mesh_file is needed with part.kind = mesh (a closed OBJ/PLY/STL mesh)");
  if (c.part_kind == PartKind::kAm && c.mesh.active_radius != 0)
    throw InputError(source + ": model.active_radius = " + std::to_string(c.mesh.active_radius) +
                     ": for mesh parts only (part.kind = mesh); the AM part's state is its newest model.active_layers layers");
  // Checked here as well as by the model (MeshHeatModelOptions), so that the
  // run fails before its ground truth is simulated, naming the config's keys.
  if (c.part_kind == PartKind::kMesh && c.mesh.active_radius != 0 && c.mesh.active_radius < 2.5 * c.model.heat_input_radius)
    throw InputError(source + ": model.active_radius = " + std::to_string(c.mesh.active_radius) +
                     ": must be 0 (every point) or ≥ 2.5 × model.heat_input_radius (" +
                     std::to_string(2.5 * c.model.heat_input_radius) + " m: the points the spot heats)");
  // The name becomes a directory name (runs/<time>-<name>): one path component.
  if (c.name.empty() || c.name == "." || c.name == ".." || c.name.find_first_of("/\\") != std::string::npos ||
      c.name.find('\0') != std::string::npos || c.name.size() > 100)
    throw InputError((set_on_command_line.count("name") ? "--set '" + set_on_command_line.at("name") + "'" : source) + ": name = '" +
                     (c.name.size() > 100 ? c.name.substr(0, 40) + "…' (" + std::to_string(c.name.size()) + " characters" : c.name + "'") +
                     ": expected a plain name of at most 100 characters (letters, digits, _ - .), not a path");
  if (c.part_kind == PartKind::kAm) c.part.validate();  // cross-field checks of the AM part
  c.model.validate();
  c.adaptation.validate();
  c.filter.validate();
  c.ensemble.validate();
  refuse_unless_kind(c.ensemble, FilterKind::kEnsemble, c.filter_kind);
  c.low_rank.validate();
  refuse_unless_kind(c.low_rank, FilterKind::kLowRank, c.filter_kind);
  c.process.validate();
  c.camera.validate();
  c.planning.validate();
  for (size_t k = 0; k < c.run.static_views.size(); ++k)
    if (c.run.static_views[k] >= c.planning.fixed_search)
      throw InputError(source + ": run.static_views[" + std::to_string(k) + "] = " + std::to_string(c.run.static_views[k]) +
                       ": must be < planning.fixed_search = " + std::to_string(c.planning.fixed_search) + " (the hemisphere views are numbered from 0)");
  return c;
}

ScenarioConfig load_scenario(const std::string& path, const std::vector<std::string>& overrides) {
  if (path.empty()) return parse_scenario("", "<defaults>", overrides);
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw InputError(path + ": is a directory, expected a YAML config file");
  if (!std::filesystem::exists(path, ec)) throw InputError(path + ": no such config file");
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open config file");
  std::stringstream s;
  s << in.rdbuf();
  const std::string text = s.str();
  if (const auto nul = text.find('\0'); nul != std::string::npos)
    throw InputError(path + ":" + std::to_string(1 + std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(nul), '\n')) +
                     ": holds a NUL byte (offset " + std::to_string(nul) + "): not a text file, or damaged");
  {
    // A file that sets nothing is a mistake, not a way to ask for the defaults.
    YAML::Node probe;
    try {
      probe = YAML::Load(text);
    } catch (const YAML::ParserException&) {
      // parse_scenario reports it with its line
    }
    if (!probe || probe.IsNull())
      throw InputError(path + ": holds no keys (empty, or only comments); for the built-in scenario give no CONFIG");
  }
  ScenarioConfig c = parse_scenario(text, path, overrides);
  // A relative mesh path is relative to the config file's folder; the
  // resolved config (a run's config.yaml) carries it absolute.
  if (!c.mesh.file.empty() && std::filesystem::path(c.mesh.file).is_relative())
    c.mesh.file = (std::filesystem::absolute(std::filesystem::path(path).parent_path()) / c.mesh.file).lexically_normal().string();
  return c;
}

std::string to_yaml(const ScenarioConfig& c) {
  ConfigWriter w;
  visit(w, c);
  return w.str();
}

std::string ground_truth_yaml(const ScenarioConfig& c) {
  ConfigWriter w;
  visit(w, c, true);  // part and process: what the table depends on
  return w.str();
}

std::vector<ConfigKey> scenario_keys() {
  ConfigKeyLister l;
  const ScenarioConfig c;
  visit(l, c);
  return l.keys;
}

}  // namespace fieldsense::runner
