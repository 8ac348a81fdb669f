// The scan-path reader and the timed tool path built from its rows.
#include "fieldsense/error.h"
#include "fieldsense/geometry/tool_path.h"
#include "fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = fieldsense::fuzz::write_input("path.txt", data, size);
  try {
    const auto rows = fieldsense::geometry::read_scan_path(path);
    const auto tp = fieldsense::geometry::tool_path_from_rows(rows);
    (void)tp.position(0.5 * tp.end_time());
    (void)tp.num_layers();
  } catch (const fieldsense::Error&) {
  }
  return 0;
}
