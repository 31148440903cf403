// The learning rules behind common/training/learning_rule.h: a3c and a2c
// (worker/rules/actor_critic.h), vpg (worker/rules/vpg.h). The worker service makes its pushes with
// one; the in-process trainer
// (`taxi train --in-process`, learner/training/trainer.h) with one per actor.
#pragma once

#include <cstdint>
#include <memory>

#include "common/training/learning_rule.h"
#include "common/training/train_options.h"

namespace taxirl {

// The rule options.algorithm names, its streams seeded with `seed` (a worker's own seed:
// worker k of a run has Rng::DeriveSeed(options.seed, k)). `options` must be valid.
std::unique_ptr<LearningRule> MakeLearningRule(const TrainOptions& options, uint64_t seed);

}  // namespace taxirl
