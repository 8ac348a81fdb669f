// Subcommands of the `fieldsense` executable. Each add_* registers its
// CLI11 subcommand and sets `action` to what runs once parsing succeeded.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <iosfwd>
#include <memory>
#include <string>

namespace spdlog {
class logger;
}

namespace fieldsense::runner {

struct CommandContext {
  std::ostream& out;
  std::ostream& err;                     ///< the progress bar on a terminal; log records go through `log`
  std::function<int()> action;           ///< set by the chosen subcommand's callback
  std::shared_ptr<spdlog::logger> log;   ///< spdlog on `err` (app/log.h): "fieldsense: [warning: ]message"
};

/// A number option's check that also refuses NaN and ±inf (CLI11's
/// PositiveNumber lets NaN through): finite and in [lo, hi] (lo excluded
/// with lo_open), named in the message with the value.
CLI::Validator finite_in(double lo, double hi, bool lo_open = false);
/// Finite and > 0.
inline CLI::Validator finite_positive() { return finite_in(0.0, 1e300, true); }
/// Finite and ≥ 0.
inline CLI::Validator finite_non_negative() { return finite_in(0.0, 1e300); }
/// Any finite number.
inline CLI::Validator finite_number() { return finite_in(-1e300, 1e300); }

/// "20261215T061923Z": the UTC time that names a run or comparison directory.
std::string utc_stamp();

void add_inspect_command(CLI::App& app, CommandContext& ctx);
void add_simulate_command(CLI::App& app, CommandContext& ctx);
void add_import_command(CLI::App& app, CommandContext& ctx);
void add_robot_command(CLI::App& app, CommandContext& ctx);
void add_run_command(CLI::App& app, CommandContext& ctx);
void add_compare_command(CLI::App& app, CommandContext& ctx);

}  // namespace fieldsense::runner
