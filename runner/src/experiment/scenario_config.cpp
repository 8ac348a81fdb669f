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

// The one list of the config's keys, with their ranges (docs/config.md).
// Works on const (writer, lister) and mutable (reader) configs alike.
template <typename V, typename C>
void visit_experiment(V& v, C& c) {
  v.begin_section("run");
  static const std::set<std::string> kPolicies(planning::policy_names().begin(), planning::policy_names().end());
  v.field("policy", c.run.policy, kPolicies);
  v.field("seed", c.run.seed, 0, 2147483647);
  v.field("end_time", c.run.end_time, 0.0, 1e7);
  v.field("checkpoint_every", c.run.checkpoint_every, 0, 1000000);
  v.end_section();
  v.begin_section("robot");
  static const std::set<std::string> kModels = {"ur5", "ur5e", "ur10"};
  v.field("model", c.robot.model, kModels);
  v.field("base", c.robot.base, -10.0, 10.0);
  v.field("base_yaw_deg", c.robot.base_yaw_deg, -360.0, 360.0);
  v.field("camera_offset", c.robot.camera_offset, 0.0, 1.0);
  v.field("settle_time", c.robot.settle_time, 0.0, 60.0);
  v.field("joint_speed", c.robot.limits.joint_speed, 0.0, 3.14159265358979, true);
  v.field("joint_accel", c.robot.limits.joint_accel, 0.0, 100.0, true);
  v.field("keep_out_margin", c.robot.keep_out_margin, 0.0, 1.0);
  v.field("torch_height", c.robot.torch_height, 0.0, 2.0);
  v.field("torch_radius", c.robot.torch_radius, 0.0, 1.0);
  v.end_section();
  v.begin_section("camera");
  v.field("netd", c.camera.netd, 0.0, 100.0);
  v.field("offset_band", c.camera.offset_band, 0.0, 100.0);
  v.field("range_min", c.camera.range_min, 1.0, 1e4);
  v.field("range_max", c.camera.range_max, 1.0, 1e4);
  v.end_section();
  v.begin_section("sensing");
  static const std::set<std::string> kVisibility = {"raycast", "paper"};
  v.field("visibility", c.sensing.visibility, kVisibility);
  v.field("max_incidence_deg", c.sensing.max_incidence_deg, 0.0, 90.0, true);
  v.field("surface_tolerance", c.sensing.surface_tolerance, 0.0, 0.1);
  v.field("gbar", c.sensing.gbar, 0.0, 0.5, true);
  v.field("sigma", c.sensing.noise.sigma, 0.0, 100.0, true);
  v.end_section();
  v.begin_section("planning");
  v.field("standoff", c.planning.standoff, 0.0, 2.0, true);
  v.field("targets", c.planning.targets, 1, 10000);
  v.field("sphere_views", c.planning.sphere_views, 0, 100000);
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
  auto& m = c.model;
  v.begin_section("material");
  auto& mat = m.material;
  v.field("density", mat.density, 100.0, 30000.0);
  v.field("specific_heat", mat.specific_heat, 50.0, 10000.0);
  v.field("conductivity", mat.conductivity, 0.01, 1000.0);
  v.field("emissivity", mat.emissivity, 0.0, 1.0);
  v.field("convection", mat.convection, 0.0, 10000.0);
  v.field("ambient_temperature", mat.ambient_temperature, 1.0, 2000.0);
  v.field("deposition_temperature", mat.deposition_temperature, 1.0, 6000.0);
  v.field("substrate_temperature", mat.substrate_temperature, 1.0, 6000.0);
  v.end_section();
  v.field("active_layers", m.active_layers, 1, 1000);
  v.field("dt", m.dt, 1e-6, 100.0);
  v.field("deposition_std", m.deposition_std, 1e-6, 1e4);
  v.field("deposition_temperature_std", m.deposition_temperature_std, 0.0, 1e4);
  v.field("process_noise", m.process_noise, 0.0, 1e8);
  v.field("torch_noise", m.torch_noise, 0.0, 1e8);
  v.field("torch_noise_radius", m.torch_noise_radius, 1e-6, 10.0);
  v.field("substrate_spacing", m.substrate_spacing, 1e-4, 1.0);
  v.field("heat_input_efficiency", m.heat_input_efficiency, 0.0, 1.0);
  v.field("heat_input_radius", m.heat_input_radius, 1e-5, 1.0);
  v.field("heat_input_efficiency_std", m.heat_input_efficiency_std, 0.0, 10.0);
  v.field("radiation", m.radiation);
  static const std::set<std::string> kEntering = {"bead", "deposition"};
  v.field("entering", m.entering, kEntering);
  v.field("adaptive", c.adaptation.enabled);
  v.field("adaptive_forgetting", c.adaptation.forgetting, 0.0, 1.0, true);
  v.field("adaptive_max_change", c.adaptation.max_change, 1.0, 1e3, true);
  v.field("adaptive_measurement", c.adaptation.measurement);
  v.field("adaptive_measurement_variance", c.adaptation.initial_measurement, 0.0, 1e8);
  v.field("robust_dof", c.adaptation.robust_dof, 0.0, 1e6);
  v.field("active_radius", c.mesh.active_radius, 0.0, 10.0);
  v.field("active_hold", c.mesh.active_hold, 0.0, 1e6);
  v.field("active_update", c.mesh.active_update, 0.0, 1e6, true);
  v.begin_section("cvode");
  v.field("relative_tolerance", m.cvode.relative_tolerance, 0.0, 1.0, true);
  v.field("absolute_tolerance", m.cvode.absolute_tolerance, 0.0, kInf, true);
  v.field("max_step", m.cvode.max_step, 0.0, kInf);
  v.field("max_steps", m.cvode.max_steps, 1, 100000000);
  v.end_section();
  v.end_section();
  v.begin_section("filter");
  static const std::set<std::string> kFilterKinds = {"sparse", "dense"};
  v.field("kind", c.filter_kind, kFilterKinds);
  v.field("pattern_rings", c.filter.pattern_rings, 1, 100);
  v.field("padding_rings", c.filter.padding_rings, 0, 100);
  v.field("compensate", c.filter.compensate);
  static const std::set<std::string> kPredictions = {"maxdet", "truncate"};
  v.field("prediction", c.filter_prediction, kPredictions);
  v.end_section();
}

template <typename V, typename C>
void visit_process(V& v, C& c) {
  v.begin_section("process");
  auto& pr = c.process;
  v.field("voxel", pr.voxel, 0.0, 1.0, true);
  v.field("voxel_z", pr.voxel_z, 0.0, 1.0);
  v.field("growth", pr.growth, 1.0, 3.0);
  v.begin_section("material");
  auto& pm = pr.material;
  v.field("density", pm.density, 100.0, 30000.0);
  v.field("conductivity_T", pm.conductivity.T, 0.0, 1e5, true);
  v.field("conductivity", pm.conductivity.value, 0.0, 1e4, true);
  v.field("specific_heat_T", pm.specific_heat.T, 0.0, 1e5, true);
  v.field("specific_heat", pm.specific_heat.value, 0.0, 1e5, true);
  v.field("solidus", pm.solidus, 1.0, 1e4);
  v.field("liquidus", pm.liquidus, 1.0, 1e4);
  v.field("latent_heat", pm.latent_heat, 0.0, 1e8);
  v.field("emissivity", pm.emissivity, 0.0, 1.0);
  v.field("convection", pm.convection, 0.0, 1e5);
  v.field("ambient_temperature", pm.ambient, 1.0, 2000.0);
  v.end_section();
  v.begin_section("source");
  auto& g = pr.source;
  v.field("efficiency", g.efficiency, 0.0, 1.0, true);
  v.field("a_front", g.a_front, 0.0, 1.0, true);
  v.field("a_rear", g.a_rear, 0.0, 1.0, true);
  v.field("b", g.b, 0.0, 1.0, true);
  v.field("c", g.c, 0.0, 1.0, true);
  v.field("f_front", g.f_front, 0.0, 2.0, true);
  v.field("f_rear", g.f_rear, 0.0, 2.0, true);
  v.end_section();
  v.field("initial_temperature", pr.initial_temperature, 1.0, 6000.0);
  v.field("birth_temperature", pr.birth_temperature, 1.0, 6000.0);
  static const std::set<std::string> kBottoms = {"convective", "fixed"};
  v.field("bottom", pr.bottom, kBottoms);
  v.field("bottom_convection", pr.bottom_convection, 0.0, 1e5);
  v.field("bottom_temperature", pr.bottom_temperature, 1.0, 6000.0);
  v.field("output_interval", pr.output_interval, 0.0, 1e6, true);
  v.field("birth_interval", pr.birth_interval, 0.0, 1e6, true);
  v.field("max_step", pr.max_step, 0.0, 1e6);
  v.field("cool_down", pr.cool_down, 0.0, 1e7);
  v.field("relative_tolerance", pr.relative_tolerance, 0.0, 1.0, true);
  v.field("absolute_tolerance", pr.absolute_tolerance, 0.0, 1e6, true);
  v.end_section();
}

template <typename V, typename C>
void visit(V& v, C& c, bool ground_truth_only = false) {
  if (!ground_truth_only) v.field("name", c.name);
  v.begin_section("part");
  // The mesh keys enter a ground-truth table's key only for mesh parts, so
  // AM tables cached before they existed keep their names.
  if (!ground_truth_only || c.part_kind != "am") {
    static const std::set<std::string> kPartKinds = {"am", "mesh"};
    v.field("kind", c.part_kind, kPartKinds);
    v.field("mesh_file", c.mesh.file);
    v.field("mesh_scale", c.mesh.scale, 0.0, kInf, true);
    static const std::set<std::string> kUp = {"y", "z"};
    v.field("mesh_up", c.mesh.up, kUp);
    v.field("mesh_subdivisions", c.mesh.subdivisions, 0, 4);
    v.field("duration", c.mesh.duration, 0.0, 1e6, true);
  }
  auto& p = c.part;
  v.field("outer_length", p.outer_length, 0.0, kInf, true);
  v.field("outer_width", p.outer_width, 0.0, kInf, true);
  v.field("bead_width", p.bead_width, 0.0, kInf, true);
  v.field("beads_per_layer", p.beads_per_layer, 1, 100);
  v.field("layer_height", p.layer_height, 0.0, kInf, true);
  v.field("layers", p.layers, 1, 10000);
  v.field("torch_speed", p.torch_speed, 0.0, kInf, true);
  v.field("dwell_between_layers", p.dwell_between_layers, 0.0, kInf);
  v.field("power", p.power, 0.0, 1e6, true);  // W; beyond a MW the simulator's steps collapse
  v.field("substrate_length", p.substrate_length, 0.0, kInf, true);
  v.field("substrate_width", p.substrate_width, 0.0, kInf, true);
  v.field("substrate_thickness", p.substrate_thickness, 0.0, kInf, true);
  v.field("control_point_spacing", p.control_point_spacing, 0.0, kInf, true);
  v.end_section();
  if (!ground_truth_only) visit_estimator(v, c);
  visit_process(v, c);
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
  c.filter.prediction =
      c.filter_prediction == "truncate" ? filter::SparsePrediction::kTruncate : filter::SparsePrediction::kMaxDet;
  if (c.part_kind == "mesh" && c.mesh.file.empty())
    throw InputError(source + ": part.mesh_file is needed with part.kind = mesh (a closed OBJ/PLY/STL mesh)");
  if (c.part_kind == "am" && c.mesh.active_radius != 0)
    throw InputError(source + ": model.active_radius = " + std::to_string(c.mesh.active_radius) +
                     ": for mesh parts only (part.kind = mesh); the AM part's state is its newest model.active_layers layers");
  // Checked here as well as by the model (MeshHeatModelOptions), so that the
  // run fails before its ground truth is simulated, naming the config's keys.
  if (c.part_kind == "mesh" && c.mesh.active_radius != 0 && c.mesh.active_radius < 2.5 * c.model.heat_input_radius)
    throw InputError(source + ": model.active_radius = " + std::to_string(c.mesh.active_radius) +
                     ": must be 0 (every point) or ≥ 2.5 × model.heat_input_radius (" +
                     std::to_string(2.5 * c.model.heat_input_radius) + " m: the points the spot heats)");
  // The name becomes a directory name (runs/<time>-<name>): one path component.
  if (c.name.empty() || c.name == "." || c.name == ".." || c.name.find_first_of("/\\") != std::string::npos ||
      c.name.find('\0') != std::string::npos || c.name.size() > 100)
    throw InputError((set_on_command_line.count("name") ? "--set '" + set_on_command_line.at("name") + "'" : source) + ": name = '" +
                     (c.name.size() > 100 ? c.name.substr(0, 40) + "…' (" + std::to_string(c.name.size()) + " characters" : c.name + "'") +
                     ": expected a plain name of at most 100 characters (letters, digits, _ - .), not a path");
  if (c.part_kind == "am") c.part.validate();  // cross-field checks of the AM part
  c.model.validate();
  c.filter.validate();
  c.process.validate();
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

std::vector<std::string> scenario_keys() {
  ConfigKeyLister l;
  const ScenarioConfig c;
  visit(l, c);
  return l.keys;
}

}  // namespace fieldsense::runner
