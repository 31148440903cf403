#include "common/process/stop_signal.h"

#include <csignal>

namespace taxirl {
namespace {

std::atomic<bool> stop_requested{false};

void OnStopSignal(int) { stop_requested.store(true); }

sigset_t StopSignals() {
  sigset_t stops;
  sigemptyset(&stops);
  sigaddset(&stops, SIGINT);
  sigaddset(&stops, SIGTERM);
  return stops;
}

}  // namespace

std::atomic<bool>* InstallStopSignalHandlers() {
  struct sigaction action {};
  action.sa_handler = OnStopSignal;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
  const sigset_t stops = StopSignals();
  sigprocmask(SIG_UNBLOCK, &stops, nullptr);
  return &stop_requested;
}

void BlockStopSignalsForExec() {
  signal(SIGINT, SIG_DFL);
  signal(SIGTERM, SIG_DFL);
  const sigset_t stops = StopSignals();
  sigprocmask(SIG_BLOCK, &stops, nullptr);
}

}  // namespace taxirl
