// The `fieldsense` executable: everything lives in run_cli (runner/src/cli.cpp).
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include "fieldsense/runner/cli.h"

int main(int argc, char** argv) {
  std::vector<std::string> args(argv, argv + argc);
  const int code = fieldsense::runner::run_cli(args, std::cout, std::cerr);
  if (code != 0) {
    // After an error every file is closed by its owner (or its close has
    // failed, e.g. on a full disk); HDF5's own shutdown at exit would meet
    // such a file and crash on it. The exit code is the error's.
    std::cout.flush();
    std::cerr.flush();
    std::fflush(nullptr);
    std::_Exit(code);
  }
  return 0;
}
