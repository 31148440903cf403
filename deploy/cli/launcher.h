// The `taxi train --workers N` launcher (SPEC 7): one taxi-learner and N taxi-worker
// processes on a private loopback endpoint (ipc:// in a fresh temporary folder), a live
// progress line from the learner's own stats, and a clean stop.
//
// The learner prints the report (and, as text, the policy on the grid) on the launcher's
// stdout; the progress line goes to stderr. Every child is reaped before RunDistributed
// returns, also after Ctrl-C or SIGTERM: the learner is asked to stop (SIGINT: it tells
// the workers), stragglers get SIGTERM and then SIGKILL after a grace period, and each
// child dies with the launcher (PR_SET_PDEATHSIG) if the launcher itself is killed.
// Not thread-safe: it installs the SIGINT/SIGTERM handlers of common/process/stop_signal.h.
#pragma once

#include <string>

#include "common/training/train_options.h"
#include "learner/training/trainer.h"

namespace taxirl::launcher {

struct LaunchOptions {
  int workers = 2;    // taxi-worker processes, >= 1
  bool json = false;  // the learner ends with one JSON object
  // Where taxi-learner and taxi-worker are; empty: beside the running `taxi` (installed
  // side by side) or in the build tree's learner/ and worker/ folders next to it.
  std::string program_dir;
  // The learner's dashboard (its --http ADDRESS:PORT, --http-public); empty: none.
  std::string http;
  bool http_public = false;
  // The learner's --cannot-learn-seconds; 0: its default.
  double cannot_learn_seconds = 0.0;
  // The run folder (it must exist): the launcher writes its config, the learner the rest.
  std::string run_dir;
  ResumeMode resume = ResumeMode::kFresh;  // kContinue: the learner resumes the run
  // Pin the learner to the last allowed processor and worker k to processor k (modulo
  // their number): on a VM a wake-up across processors costs several times one on the
  // same processor (bench/platform_bench.cc). Nothing is pinned on one processor.
  bool pin = true;
  // The workers' --nice: steps below the learner's priority, so that a push wakes a learner
  // that shares a processor with a worker at once (bench/RESULTS.md, "Workers that yield
  // to the learner").
  int worker_nice = 5;
};

// Trains `options` with a learner and launch.workers workers; returns the exit status
// (the learner's: 0 when training ended normally; 1 when a process could not start or
// failed).
int RunDistributed(const TrainOptions& options, const LaunchOptions& launch);

}  // namespace taxirl::launcher
