// The worker's learning rules behind common/learning_rule.h, for the in-process trainer
// (`taxi train --in-process`, learner/trainer.h): a3c and a2c (ActorCritic), vpg (Vpg).
#pragma once

#include <memory>

#include "common/learning_rule.h"
#include "common/train_options.h"

namespace taxirl {

// The rule options.algorithm names, seeded with options.seed. `options` must be valid.
std::unique_ptr<LearningRule> MakeLearningRule(const TrainOptions& options);

}  // namespace taxirl
