// The in-process mode of `taxi train` and `taxi sweep`: the run's actors, and the options
// that only the service can use.
//
// In one process the run is the same algorithm as over the service (learner/training/trainer.h):
// actor k is made as worker k's rule is and takes its turn where worker k would push. What
// only the service has (pushes in flight, the weights' lag, the dashboard, pinning and
// priorities of processes, the cannot-learn clock) is refused here, with exit 2, and left
// out of the run's config.
#pragma once

#include <CLI/CLI.hpp>
#include <atomic>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/base/status.h"
#include "common/training/learning_rule.h"
#include "common/training/train_options.h"
#include "learner/training/trainer.h"

namespace taxirl::in_process {

// The options of `app` that only distributed training uses, by long name.
std::vector<std::string> DistributedOnlyOptions(const CLI::App& app);

// "--pushes-in-flight: ..." for the first distributed-only option given (on the command
// line, in a config file or the environment), or nothing.
std::optional<std::string> RefusedOption(const CLI::App& app);

// The run's config (learner/training/run_folder.h RunConfigText) without the distributed-only
// options: every option it lists is one the in-process run uses.
std::string RunConfig(const CLI::App& app);

// Trains `workers` (>= 1) actors in this process until the trainer stops; actor k is
// MakeLearningRule(options, Rng::DeriveSeed(options.seed, k)), as worker k of a
// distributed run of the same options.
Result<TrainingStats> Train(Trainer* trainer, int workers, const std::atomic<bool>* interrupted);

}  // namespace taxirl::in_process
