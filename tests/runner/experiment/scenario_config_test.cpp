// References: the option structs' documented defaults, docs/config.md (every
// key must be documented) and configs/default.yaml (must equal the defaults).
#include "build_paths.h"
#include "fieldsense/runner/experiment/scenario_config.h"

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <cstdlib>
#include <cmath>
#include <algorithm>
#include <map>
#include <regex>

#include <fstream>
#include <sstream>
#include <unistd.h>

#include "fieldsense/error.h"
#include "fieldsense/runner/experiment/config_reader.h"

namespace fieldsense::runner {
namespace {

std::string slurp(const std::string& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void expect_input_error(const std::string& yaml, std::vector<std::string> overrides,
                        std::initializer_list<std::string> fragments) {
  try {
    parse_scenario(yaml, "test.yaml", overrides);
    FAIL() << "accepted: " << yaml;
  } catch (const InputError& e) {
    for (const auto& f : fragments) EXPECT_NE(std::string(e.what()).find(f), std::string::npos) << e.what() << " lacks " << f;
  }
}

TEST(ScenarioConfig, EmptyConfigGivesDefaults) {
  const ScenarioConfig c = parse_scenario("", "empty");
  const geometry::AmPartOptions d;
  EXPECT_EQ(c.part.layers, d.layers);
  EXPECT_EQ(c.part.beads_per_layer, 3);
  EXPECT_DOUBLE_EQ(c.part.outer_length, 0.060);
  EXPECT_EQ(c.name, "paper_part");
}

TEST(ScenarioConfig, FileAndOverrides) {
  const ScenarioConfig c = parse_scenario("name: small\npart:\n  layers: 3\n", "t.yaml",
                                          {"part.beads_per_layer=2", "part.torch_speed=0.02"});
  EXPECT_EQ(c.name, "small");
  EXPECT_EQ(c.part.layers, 3);
  EXPECT_EQ(c.part.beads_per_layer, 2);
  EXPECT_DOUBLE_EQ(c.part.torch_speed, 0.02);
}

TEST(ScenarioConfig, BadInputNamesTheKeyPath) {
  expect_input_error("part:\n  layres: 3\n", {}, {"test.yaml:2", "unknown key 'part.layres'"});
  expect_input_error("colour: red\n", {}, {"unknown key 'colour'"});
  expect_input_error("part:\n  bead_width: -0.004\n", {}, {"test.yaml:2", "part.bead_width = -0.004", "(0, inf]"});
  expect_input_error("part:\n  layers: many\n", {}, {"part.layers = 'many'", "expected an integer"});
  expect_input_error("part: 3\n", {}, {"part must be a mapping"});
  expect_input_error("part:\n  layers: [1\n", {}, {"YAML syntax error"});
  expect_input_error("", {"part.layers"}, {"expected key.path=value"});
  expect_input_error("", {"part.layers=0"}, {"part.layers = 0", "[1, 10000]"});
  expect_input_error("", {"part.beads_per_layer=6"}, {"leaves no pocket"});
  // Options of one projection are refused under the other, not ignored.
  expect_input_error("", {"filter.compensate=true"}, {"filter.compensate = true: applies to filter.prediction = truncate only"});
  expect_input_error("", {"filter.padding_rings=3"}, {"filter.padding_rings = 3: applies to filter.prediction = truncate only"});
  EXPECT_TRUE(parse_scenario("", "t", {"filter.prediction=truncate", "filter.compensate=true", "filter.padding_rings=3"}).filter.compensate);
  EXPECT_EQ(parse_scenario("", "t", {"planning.sphere_views=0"}).planning.sphere_views, 0);  // the target views only
}

// Input that used to run something other than what was asked: a directory
// or an empty file as CONFIG (the defaults ran), a duplicate key (the first
// won), a name that is a path (the run directory left runs/).
TEST(ScenarioConfig, AmbiguousInputIsRefusedNamingIt) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / ("fs_cfg_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir / "folder");
  const auto refuses = [&](const std::string& path, const std::string& fragment) {
    try {
      load_scenario(path);
      ADD_FAILURE() << path << " accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  refuses((dir / "folder").string(), "folder: is a directory, expected a YAML config file");
  refuses((dir / "missing.yaml").string(), "missing.yaml: no such config file");
  std::ofstream(dir / "empty.yaml") << "";
  std::ofstream(dir / "comments.yaml") << "# nothing here\n\n# at all\n";
  refuses((dir / "empty.yaml").string(), "empty.yaml: holds no keys (empty, or only comments)");
  refuses((dir / "comments.yaml").string(), "comments.yaml: holds no keys");
  std::ofstream(dir / "nul.yaml") << std::string("name: a\npart:\n  layers: 3\0# the rest\n", 30);
  refuses((dir / "nul.yaml").string(), "nul.yaml:3: holds a NUL byte (offset 25)");
  std::ofstream(dir / "scalar.yaml") << "42\n";
  refuses((dir / "scalar.yaml").string(), "scalar.yaml:1: the config must be a mapping of keys to values");
  std::filesystem::remove_all(dir);
  expect_input_error("part:\n  layers: 3\n  layers: 5\n", {}, {"test.yaml:3: duplicate key 'part.layers' (first at test.yaml:2)"});
  expect_input_error("name: a\nname: b\n", {}, {"duplicate key 'name'"});
  expect_input_error("? [a]\n: 1\n", {}, {"test.yaml:1: a key of the top level is a sequence; keys must be names"});
  expect_input_error("part:\n  {a: 1}: 2\n", {}, {"test.yaml:2: a key of 'part' is a mapping; keys must be names"});
  expect_input_error("name: ../../x\n", {}, {"name = '../../x': expected a plain name"});
  expect_input_error("", {"name=a/b"}, {"--set 'name=a/b': name = 'a/b'"});
  expect_input_error("", {"name=.."}, {"name = '..'"});
  EXPECT_EQ(parse_scenario("", "t", {"name=my-part_2.v1"}).name, "my-part_2.v1");
}

// A value set on the command line is named as such, not as the file's
// line 1; an unknown key gets the nearest known one in its section.
TEST(ScenarioConfig, CommandLineValuesAndTyposAreNamed) {
  expect_input_error("part:\n  layers: 3\n", {"part.bead_width=-1"},
                     {"--set 'part.bead_width=-1': part.bead_width = -1", "(0, inf]"});
  expect_input_error("part:\n  layres: 3\n", {}, {"test.yaml:2", "unknown key 'part.layres' (did you mean 'part.layers'?)"});
  expect_input_error("", {"model.procss_noise=3"},
                     {"--set 'model.procss_noise=3'", "unknown key 'model.procss_noise' (did you mean 'model.process_noise'?)"});
  expect_input_error("", {"modl.dt=0.1"}, {"--set 'modl.dt=0.1'", "unknown key 'modl' (did you mean 'model'?)"});
  // Nothing near: no suggestion.
  try {
    parse_scenario("", "t", {"model.zzzzzzzzzzzz=1"});
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).find("did you mean"), std::string::npos) << e.what();
  }
  EXPECT_EQ(closest_name("procss_noise", {"process_noise", "dt"}), "process_noise");
  EXPECT_EQ(closest_name("xyz", {"process_noise", "dt"}), "");
}

TEST(ScenarioConfig, ResolvedYamlRoundTrips) {
  const ScenarioConfig c = parse_scenario("part:\n  layer_height: 0.0011\n", "t");
  const std::string y = to_yaml(c);
  const ScenarioConfig back = parse_scenario(y, "resolved");
  EXPECT_EQ(to_yaml(back), y);
  EXPECT_DOUBLE_EQ(back.part.layer_height, 0.0011);
}

TEST(ScenarioConfig, EveryKeyIsDocumented) {
  const std::string doc = slurp(std::string(fieldsense::build_paths::source_dir()) + "/docs/config.md");
  ASSERT_FALSE(doc.empty());
  for (const ConfigKey& k : scenario_keys())
    EXPECT_NE(doc.find("`" + k.path + "`"), std::string::npos) << k.path << " is not documented in docs/config.md";
}

// docs/config.md's default column is the code's: every row's default,
// read as the value's type, equals the built-in configuration's value.
TEST(ScenarioConfig, DocumentedDefaultsAreTheCodes) {
  const std::string doc = slurp(std::string(fieldsense::build_paths::source_dir()) + "/docs/config.md");
  const YAML::Node defaults = YAML::Load(to_yaml(ScenarioConfig{}));
  const std::regex row(R"(^\| `([a-z_.]+)` \| [^|]* \| ([^|]*) \|)");
  int checked = 0;
  std::istringstream lines(doc);
  for (std::string line; std::getline(lines, line);) {
    std::smatch m;
    if (!std::regex_search(line, m, row)) continue;
    const std::string key = m[1];
    std::string text = m[2];
    text.erase(0, text.find_first_not_of(' '));
    text.erase(text.find_last_not_of(' ') + 1);
    if (text.size() >= 2 && text.front() == '`' && text.back() == '`') text = text.substr(1, text.size() - 2);
    if (text == "\"\"") text.clear();
    YAML::Node n = YAML::Clone(defaults);
    std::stringstream path(key);
    for (std::string part; std::getline(path, part, '.');) n = n[part];
    ASSERT_TRUE(n.IsDefined()) << key << " is documented but not a key";
    ++checked;
    if (n.IsSequence()) {
      ASSERT_TRUE(text.size() >= 2 && text.front() == '[' && text.back() == ']') << key << ": docs " << text;
      std::vector<double> doc_values;
      std::stringstream items(text.substr(1, text.size() - 2));
      for (std::string item; std::getline(items, item, ',');) doc_values.push_back(std::stod(item));
      ASSERT_EQ(doc_values.size(), n.size()) << key << ": docs " << text;
      for (size_t i = 0; i < n.size(); ++i) EXPECT_NEAR(doc_values[i], n[i].as<double>(), 1e-12) << key << "[" << i << "]";
    } else if (n.Scalar() == "true" || n.Scalar() == "false") {
      EXPECT_EQ(text, n.Scalar()) << key;
    } else {
      char* end = nullptr;
      std::string digits = text;
      digits.erase(std::remove(digits.begin(), digits.end(), ','), digits.end());  // 1,300
      const double doc_value = std::strtod(digits.c_str(), &end);
      if (!digits.empty() && end && *end == 0) {
        const double code = n.as<double>();
        EXPECT_NEAR(doc_value, code, 1e-9 * std::max(1.0, std::abs(code))) << key << ": docs " << text << ", code " << n.Scalar();
      } else {
        EXPECT_EQ(text, n.Scalar()) << key;
      }
    }
  }
  EXPECT_GT(checked, 100);
}

// docs/config.md's range column is the code's (ConfigKeyLister, from the
// option structs' fields): equal, or the code's range followed by ", " and
// the cross-field rule that validate() adds.
TEST(ScenarioConfig, DocumentedRangesAreTheCodes) {
  const std::string doc = slurp(std::string(fieldsense::build_paths::source_dir()) + "/docs/config.md");
  std::map<std::string, std::string> documented;
  const std::regex row(R"(^\| `([A-Za-z_.]+)` \| [^|]* \| [^|]* \| ([^|]*) \|)");
  std::istringstream lines(doc);
  for (std::string line; std::getline(lines, line);) {
    std::smatch m;
    if (!std::regex_search(line, m, row)) continue;
    std::string text = m[2];
    text.erase(0, text.find_first_not_of(' '));
    text.erase(text.find_last_not_of(' ') + 1);
    documented[m[1]] = text;
  }
  const std::vector<ConfigKey> keys = scenario_keys();
  ASSERT_GT(keys.size(), 100u);
  for (const ConfigKey& k : keys) {
    ASSERT_TRUE(documented.count(k.path)) << k.path << " has no row in docs/config.md";
    const std::string& d = documented[k.path];
    EXPECT_TRUE(d == k.range || d.rfind(k.range + ", ", 0) == 0) << k.path << ": docs say '" << d << "', the code '" << k.range << "'";
  }
  // Spot checks of the generated text itself.
  const auto find = [&](const std::string& path) {
    for (const ConfigKey& k : keys)
      if (k.path == path) return k;
    ADD_FAILURE() << path;
    return ConfigKey{};
  };
  EXPECT_EQ(find("planning.standoff").range, "(0, 2]");
  EXPECT_EQ(find("model.active_layers").range, "1–1000");
  EXPECT_EQ(find("part.outer_length").range, "> 0");
  EXPECT_EQ(find("filter.prediction").range, "`maxdet`, `truncate`");
  EXPECT_EQ(find("filter.prediction").value, "`maxdet`");
}

// The walls: each named as its file; the ribbed wall is the tall wall with
// a rib (its own ground truth), the torch wall the tall wall with a bigger
// torch (the same ground truth: the torch is not in the heat simulation).
TEST(ScenarioConfig, ShippedWallConfigsDifferWhereTheySay) {
  const std::string dir = std::string(fieldsense::build_paths::source_dir()) + "/configs/";
  const ScenarioConfig tall = load_scenario(dir + "tall_wall.yaml"), ribbed = load_scenario(dir + "ribbed_wall.yaml"),
                       torch = load_scenario(dir + "torch_wall.yaml");
  EXPECT_EQ(tall.name, "tall_wall");
  EXPECT_EQ(ribbed.name, "ribbed_wall");
  EXPECT_EQ(torch.name, "torch_wall");
  EXPECT_EQ(tall.part.ribs, 0);
  EXPECT_EQ(ribbed.part.ribs, 1);
  EXPECT_NE(ground_truth_yaml(ribbed), ground_truth_yaml(tall));
  ScenarioConfig ribless = ribbed;
  ribless.part.ribs = 0;
  EXPECT_EQ(ground_truth_yaml(ribless), ground_truth_yaml(tall));
  EXPECT_EQ(ground_truth_yaml(torch), ground_truth_yaml(tall));
  EXPECT_GT(torch.robot.torch_radius, tall.robot.torch_radius);
  EXPECT_GT(torch.robot.torch_height, tall.robot.torch_height);
  for (const ScenarioConfig* c : {&tall, &ribbed, &torch}) EXPECT_EQ(to_yaml(parse_scenario(to_yaml(*c), "resolved")), to_yaml(*c));
}

TEST(ScenarioConfig, ShippedBunnyConfigsLoadWithTheirMeshResolved) {
  for (const char* name : {"bunny", "bunny_large"}) {
    const ScenarioConfig c = load_scenario(std::string(fieldsense::build_paths::source_dir()) + "/configs/" + name + ".yaml");
    EXPECT_EQ(c.name, name);
    EXPECT_EQ(c.part_kind, PartKind::kMesh);
    EXPECT_TRUE(std::filesystem::exists(c.mesh.file)) << c.mesh.file;  // the shared bunny, found from configs/
    EXPECT_TRUE(std::filesystem::path(c.mesh.file).is_absolute()) << c.mesh.file;
    // The resolved config reloads to itself (a run directory's config.yaml).
    EXPECT_EQ(to_yaml(parse_scenario(to_yaml(c), "resolved")), to_yaml(c));
  }
  // A mesh part needs its mesh.
  EXPECT_THROW(parse_scenario("part:\n  kind: mesh\n", "x.yaml"), InputError);
  // The estimated region is a mesh part's: on the AM part it is refused,
  // naming the key (its state is the newest active_layers layers).
  try {
    parse_scenario("model:\n  active_radius: 0.01\n", "x.yaml");
    ADD_FAILURE() << "model.active_radius accepted on the AM part";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("x.yaml: model.active_radius = 0.01"), std::string::npos) << e.what();
  }
  // On a mesh part: at least the heated points' reach, refused at load (before any truth is simulated).
  try {
    parse_scenario("part:\n  kind: mesh\n  mesh_file: m.obj\nmodel:\n  active_radius: 0.005\n  heat_input_radius: 0.003\n", "x.yaml");
    ADD_FAILURE() << "model.active_radius 0.005 accepted with heat_input_radius 0.003";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("x.yaml: model.active_radius = 0.005"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("2.5 × model.heat_input_radius (0.0075"), std::string::npos) << e.what();
  }
  EXPECT_EQ(parse_scenario("part:\n  kind: mesh\n  mesh_file: m.obj\nmodel:\n  active_radius: 0.0075\n", "x.yaml").mesh.active_radius,
            0.0075);
  EXPECT_THROW(parse_scenario("model:\n  active_update: 0\n", "x.yaml"), InputError);
  EXPECT_THROW(parse_scenario("model:\n  active_hold: -1\n", "x.yaml"), InputError);
}

TEST(ScenarioConfig, ShippedDefaultConfigEqualsTheDefaults) {
  const std::string path = std::string(fieldsense::build_paths::source_dir()) + "/configs/default.yaml";
  EXPECT_EQ(to_yaml(load_scenario(path)), to_yaml(ScenarioConfig{}));
}

}  // namespace
}  // namespace fieldsense::runner
