// A request to stop a run early (SIGINT, SIGTERM): the experiment loop and
// the ground-truth simulation look at it between steps and stop as at
// RunControl::until — the rows so far flushed, the run directory (and a
// ground-truth table being simulated) resumable.
#pragma once

#include <stdexcept>
#include <string>

namespace fieldsense::runner {

/// Thrown where a stop request ends work that has no result to return (a
/// ground-truth simulation): what() says what is kept and how to continue.
class StopRequested : public std::runtime_error {
 public:
  StopRequested(int signal_number, const std::string& what) : std::runtime_error(what), signal_number_(signal_number) {}
  int signal_number() const noexcept { return signal_number_; }

 private:
  int signal_number_;
};

/// "SIGINT", "SIGTERM", else "signal N".
std::string signal_name(int signal_number);

/// Records `signal_number` (> 0); async-signal-safe, callable from a handler.
void request_stop(int signal_number) noexcept;
/// The recorded signal number, 0 when no stop was requested.
int stop_requested() noexcept;
/// Forgets a request (a new run in the same process).
void clear_stop_request() noexcept;
/// Installs handlers for SIGINT and SIGTERM that call request_stop; a second
/// signal of either kind ends the process at once (the default action).
void install_stop_handlers();

}  // namespace fieldsense::runner
