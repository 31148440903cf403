// TrainingStats: what a training run knows about itself at one moment, in-process or
// distributed. The Trainer (learner/training/trainer.h) fills it; the progress line, the metrics
// file, the report (learner/training/training_report.h) and the learner's StatsReply read it.
// Its counters are the RunCounts it extends (learner/training/run_counters.h: each counter
// with its forms); the rest are gauges, scores and the run's story. A plain value: copy it
// freely.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <optional>
#include <string>

#include "learner/tabular/exact_score.h"
#include "learner/training/run_counters.h"

namespace taxirl {

struct TrainingStats : RunCounts {
  // --- Where the run lives ---
  std::string run_dir;     // the run folder; empty when the run writes no files
  std::string checkpoint;  // the checkpoint file; empty without one
  bool resumed = false;    // continued from a checkpoint

  // --- Gauges ---
  int64_t version = 0;    // of the global weights
  int workers_alive = 0;  // registered and heard from recently (in-process: the actors)
  // Env steps per second of each worker since the previous exact check, by worker id.
  std::map<std::string, double> worker_steps_per_second;

  // --- Time ---
  double seconds = 0.0;           // trained so far, over every resumed part
  double steps_per_second = 0.0;  // env steps of this part over its seconds

  // --- The exact checks (SPEC 4); their count is RunCounts::evaluations ---
  double evaluation_seconds = 0.0;  // spent in the exact checks
  PolicyScore score;  // of the greedy policy at the last check; meaningless before the first
  std::optional<double> stochastic_score;  // of the stochastic policy at the last check

  // --- Since the previous check; nullopt when nothing was measured ---
  std::optional<double> sampled_return;  // mean return of the episodes that ended
  std::optional<double> policy_loss;     // mean of the rules' per-rollout means
  std::optional<double> value_loss;
  std::optional<double> entropy;
  std::optional<double> gradient_norm;  // mean global norm before clipping, accepted updates
  double learning_rate = 0.0;           // the rate of the next update

  // --- The end ---
  bool finished = false;
  // "solved", "max-steps", "max-seconds", "interrupted", "cannot-learn" (kCannotLearn)
  std::string stop_reason;
  std::string stop_detail;       // why, for cannot-learn: what was refused, the likely cause
  std::string metrics_error;     // why the metrics file stopped being written, if it did
  std::string checkpoint_error;  // why the final checkpoint could not be written, if so
  // When the last checkpoint was written; unset before the first.
  std::optional<std::chrono::system_clock::time_point> last_checkpoint;
};

}  // namespace taxirl
