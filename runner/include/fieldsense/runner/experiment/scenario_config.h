// The scenario config (YAML): what `fieldsense run`, `simulate` and
// `inspect part` read. Every key, unit, default and range is in
// docs/config.md; defaults live in the option structs of core and runner.
#pragma once

#include <string>
#include <vector>

#include "fieldsense/filter/filter.h"
#include "fieldsense/geometry/am_part.h"
#include "fieldsense/model/heat_model.h"
#include "fieldsense/runner/process/voxel_simulator.h"

namespace fieldsense::runner {

struct ScenarioConfig {
  std::string name = "paper_part";  ///< names the run directory
  geometry::AmPartOptions part;
  model::HeatModelOptions model;
  std::string filter_kind = "sparse";  ///< sparse | dense
  std::string filter_prediction = "maxdet";  ///< maxdet | truncate (sets filter.prediction)
  filter::InformationFilterOptions filter;
  process::ProcessOptions process;  ///< the ground-truth simulation (`fieldsense simulate`)
};

/// Parses YAML text (`source` names it in messages), then applies
/// overrides "key.path=value" (as `--set` gives them). Unknown keys and
/// out-of-range values throw InputError with the full key path.
ScenarioConfig parse_scenario(const std::string& yaml_text, const std::string& source,
                              const std::vector<std::string>& overrides = {});
/// Reads and parses a file; an empty path gives the defaults.
ScenarioConfig load_scenario(const std::string& path, const std::vector<std::string>& overrides = {});
/// The fully resolved config as YAML (every key, defaults included).
std::string to_yaml(const ScenarioConfig& config);
/// Every key's full path, in the order the config lists them.
std::vector<std::string> scenario_keys();

}  // namespace fieldsense::runner
