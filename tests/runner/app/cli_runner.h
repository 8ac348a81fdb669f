// Runs the `fieldsense` CLI in-process and captures what it prints.
#pragma once

#include <sstream>
#include <string>
#include <vector>

#include "fieldsense/runner/cli.h"

namespace fieldsense::runner::testing {

struct CliResult {
  int code;
  std::string out, err;
};

inline CliResult run(std::vector<std::string> args) {
  args.insert(args.begin(), "fieldsense");
  std::ostringstream out, err;
  const int code = run_cli(args, out, err);
  return {code, out.str(), err.str()};
}

}  // namespace fieldsense::runner::testing
