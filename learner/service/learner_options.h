// LearnerOptions: how taxi-learner serves (SPEC 6), apart from what it trains
// (TrainOptions): the endpoint, liveness, checkpoints, metrics, CURVE, progress and the a2c
// step's deadline. Defaults inline, one comment per field, validated with "required X,
// got Y"; AddLearnerOptions maps the command line onto it.
#pragma once

#include <CLI/CLI.hpp>
#include <chrono>
#include <string>

#include "common/base/clock.h"
#include "common/base/status.h"
#include "common/wire/heartbeat.h"

namespace taxirl {

struct LearnerOptions {
  // Where to listen: "tcp://127.0.0.1:5555", "tcp://*:5555", "tcp://127.0.0.1:*" (any free
  // port, read back and logged), "ipc:///tmp/taxi.sock".
  std::string bind = "tcp://127.0.0.1:5555";
  std::chrono::milliseconds heartbeat_interval = kDefaultHeartbeatInterval;
  int heartbeat_liveness = kDefaultHeartbeatLiveness;
  // Seconds between checkpoints while training (one is always written at the end);
  // 0: only at the end.
  double checkpoint_interval_seconds = 60.0;
  // The run folder (learner/training/run_folder.h); empty: none (taxi-learner's main picks the
  // default name). Its checkpoint is <run_dir>/checkpoint unless TrainOptions::checkpoint.
  std::string run_dir;
  // Resume from the run's checkpoint when the file exists.
  bool resume = false;
  // One JSON line per exact check; empty: <run_dir>/metrics.jsonl, or none.
  std::string metrics;
  // CURVE: the learner's key pair file and the file of allowed worker public keys
  // (taxi keygen writes both kinds). Empty: plain TCP.
  std::string curve_key;
  std::string curve_allowed;
  // After stopping, how long the learner keeps answering Stop to late workers (less once
  // no connection is left, where the transport counts them).
  std::chrono::milliseconds drain{300};
  // Workers the run was launched with (reported; 0 when unknown).
  int launched_workers = 0;
  // Seconds between progress lines on stderr (at evaluations); 0: none.
  double progress_seconds = 1.0;
  // a2c: how long a synchronous step waits for the live workers' gradients after the
  // first one came; a worker that has not pushed by then is left out of that step (and
  // counted) and is not waited for again until it pushes, so one silent or slow peer can
  // neither freeze nor slow the updates.
  std::chrono::milliseconds a2c_step_deadline{1000};
  // The most workers registered at once; a registration beyond it is refused (a peer
  // cannot grow the worker table without bound). 1 to kMaxWorkersLimit.
  int max_workers = 64;
  static constexpr int kMaxWorkersLimit = 4096;
  // A run that cannot learn stops ("cannot-learn", exit non-zero): when pushes keep coming
  // and none was applied for this many seconds (and at least Trainer's refusal count in a
  // row were refused). Long enough that one hostile peer cannot cause it while real
  // workers' gradients get through; > 0.
  double cannot_learn_seconds = 30.0;
  // The exact checks may take at most this share of the learner's time (beyond a first
  // 20 ms): when pushes come faster than checks can follow, more updates pass between
  // checks. 0: a check every eval_interval updates however long it takes (tests that
  // count checks); at most 1.
  double max_check_share = 0.1;
  // Where the service's time comes from (liveness, heartbeats, the a2c deadline, the
  // registration rate, the drain, and the trainer's seconds); not an option of the command
  // line. Must outlive the service; tests give one they drive.
  const Clock* clock = Clock::Steady();

  Status Validate() const;
};

// Adds --bind, --heartbeat-ms, --heartbeat-liveness, --checkpoint-interval, --run-dir, --resume,
// --metrics, --curve-key, --curve-allowed, --workers, --progress-interval and
// --a2c-deadline-ms, --max-workers and --cannot-learn-seconds.
void AddLearnerOptions(CLI::App* app, LearnerOptions* options);

}  // namespace taxirl
