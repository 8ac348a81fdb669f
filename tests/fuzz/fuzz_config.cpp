// The scenario config reader: YAML parsing, every key's range check and the
// cross-field checks of load_scenario.
#include "fieldsense/error.h"
#include "fieldsense/runner/experiment/scenario_config.h"
#include "fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = fieldsense::fuzz::write_input("config.yaml", data, size);
  try {
    (void)fieldsense::runner::load_scenario(path);
  } catch (const fieldsense::Error&) {
  }
  try {  // with an override, as `--set` gives
    (void)fieldsense::runner::load_scenario(path, {"run.seed=3"});
  } catch (const fieldsense::Error&) {
  }
  return 0;
}
