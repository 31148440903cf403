// RawTerminal: the terminal in raw-ish mode (keys one by one, no echo) on the alternate
// screen for the lifetime of the object, put back on every way out: destruction, and the
// signals that end a program (SIGINT, SIGTERM, SIGHUP, SIGQUIT), whose handler restores
// it and dies of the same signal. One at a time per process (the saved state is global, as
// the signal handler needs it). `taxi play` and `taxi watch` drive the terminal with it.
#pragma once

#include <signal.h>

#include <chrono>
#include <optional>

namespace taxirl::commands {

class RawTerminal {
 public:
  RawTerminal();
  ~RawTerminal();
  RawTerminal(const RawTerminal&) = delete;
  RawTerminal& operator=(const RawTerminal&) = delete;

 private:
  struct sigaction old_actions_[4];
};

// One byte from stdin within `timeout` (forever when negative); nullopt on timeout, end of
// input or error.
std::optional<char> ReadKey(std::chrono::milliseconds timeout);

}  // namespace taxirl::commands
