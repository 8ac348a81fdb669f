// The `fieldsense` executable: everything lives in run_cli (runner/src/cli.cpp).
#include <iostream>
#include <string>
#include <vector>

#include "fieldsense/runner/cli.h"

int main(int argc, char** argv) {
  std::vector<std::string> args(argv, argv + argc);
  return fieldsense::runner::run_cli(args, std::cout, std::cerr);
}
