#include "fieldsense/runner/experiment/stop_request.h"

#include <atomic>
#include <csignal>
#include <string>

namespace fieldsense::runner {
namespace {

std::atomic<int> g_stop{0};
static_assert(std::atomic<int>::is_always_lock_free, "a lock-free atomic is what a signal handler may touch");

// The first signal asks; the handlers are then reset, so that a second one
// (of either kind) ends the process at once.
extern "C" void on_stop_signal(int sig) {
  g_stop.store(sig, std::memory_order_relaxed);
  struct sigaction dfl {};
  dfl.sa_handler = SIG_DFL;
  sigemptyset(&dfl.sa_mask);
  sigaction(SIGINT, &dfl, nullptr);  // async-signal-safe (POSIX)
  sigaction(SIGTERM, &dfl, nullptr);
}

}  // namespace

std::string signal_name(int signal_number) {
  if (signal_number == SIGINT) return "SIGINT";
  if (signal_number == SIGTERM) return "SIGTERM";
  return "signal " + std::to_string(signal_number);
}

void request_stop(int signal_number) noexcept { g_stop.store(signal_number > 0 ? signal_number : 1, std::memory_order_relaxed); }
int stop_requested() noexcept { return g_stop.load(std::memory_order_relaxed); }
void clear_stop_request() noexcept { g_stop.store(0, std::memory_order_relaxed); }

void install_stop_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

}  // namespace fieldsense::runner
