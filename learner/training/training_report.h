// The formats of a training run, in one place: the progress line on stderr, the lines of
// metrics.jsonl and the final report (human-readable, or one JSON object with the keys of
// SPEC 7). `taxi train --in-process`, `taxi train --workers N` and `taxi-learner` all
// print through here, so they print the same thing. Stateless functions; thread-safe.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <string_view>

#include "common/training/train_options.h"
#include "learner/training/training_stats.h"

namespace taxirl {

enum class ReportFormat { kText, kJson };

// Who ran the training and how, for the report's heading.
struct RunDescription {
  std::string program = "taxi train";  // "taxi train", "taxi-learner"
  std::string mode = "in process";     // "in process" or "distributed"
  int launched_workers = 0;            // workers the run was launched with; 0: unknown
};

// The SPEC 7 report: keys algorithm, game, gamma, seed, every counter of kRunCounters
// (learner/training/run_counters.h: env_steps, updates, rejected_stale, ...), seconds,
// score, optimal_score, gap, optimal_action_share, solved, workers, steps_per_second,
// checkpoint, and the extras version, stochastic_score, stop_reason, run_dir, mode.
nlohmann::ordered_json ReportJson(const TrainOptions& options, const RunDescription& run,
                                  const TrainingStats& stats);
void WriteReport(const TrainOptions& options, const RunDescription& run, const TrainingStats& stats,
                 ReportFormat format, std::ostream& out);

// The first line of a run's metrics.jsonl ("event": "start"): what is trained, by which
// program, and the options of `config_text` (the `--config` format) as an object.
nlohmann::ordered_json MetricsStartLine(const TrainOptions& options, const RunDescription& run,
                                        const std::string& run_dir, const std::string& config_text,
                                        const std::string& time);
// The line a resumed run appends ("event": "resume"): where it goes on from.
nlohmann::ordered_json MetricsResumeLine(const TrainingStats& resumed, const std::string& time);
// One line of metrics.jsonl per exact check ("event": "check"): the counters (every one of
// kRunCounters), the scores, the losses, the rates; null for what is not known yet.
nlohmann::ordered_json MetricsCheckLine(const TrainingStats& stats);

// What a learner service cost from its first worker's registration to its end.
struct ServiceCost {
  int64_t pushes = 0;
  double seconds = 0.0;             // wall time since the first registration; 0 when none came
  double cpu_seconds = 0.0;         // the process's CPU over that time, all threads
  double evaluation_seconds = 0.0;  // spent in the exact checks
  int64_t a2c_left_out = 0;         // a2c: live workers left out of a step by its deadline
};

// "cost: 1200 pushes in 3.000 s, 2.500 s CPU (all threads), 2083.33 us CPU per push; exact
// checks 0.1200 s (4.0% of the run); 0 workers left out of a2c steps". A ratio is printed
// only where it is defined: the CPU per push after a push, the checks' share of a run of
// some length.
std::string CostLine(const ServiceCost& cost);

// "version 1200 | 24000 steps | 8000 steps/s | 2 workers | return -3.1 | score 7.50 |
// gap 0.431 | runs/a3c-three-seed1-...": "return -" until an episode has ended.
std::string ProgressLine(const TrainingStats& stats);

}  // namespace taxirl
