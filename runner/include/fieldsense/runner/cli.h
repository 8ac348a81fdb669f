// The `fieldsense` command line (CLI11): subcommands and their exit codes.
// Exit codes: 0 success, 1 a runtime error, 2 bad usage (unknown subcommand
// or option, invalid value).
#pragma once

#include <iosfwd>
#include <string>
#include <vector>

namespace fieldsense::runner {

inline constexpr int kExitOk = 0;
inline constexpr int kExitError = 1;
inline constexpr int kExitUsage = 2;

/// Runs the CLI on argv-style arguments (args[0] is the program name),
/// writing to out/err. This is what main() calls; tests call it directly.
int run_cli(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

/// The text of `fieldsense --version`: version, git commit, BLAS in use,
/// OpenMP threads and the numerical libraries.
std::string version_text();

}  // namespace fieldsense::runner
