// The experience push on the wire (SPEC 8): an ExperienceBatch (common/training/
// experience.h) to and from wire::ExperiencePush, and the check of every step against the
// game that comes before the learner uses any of it.
//
// A decoded batch is one a real actor could have collected: the run's size (actor_envs
// segments of unroll steps), every state one of the game's, every action allowed by the
// state's mask (with masking on), every step's outcome possible under the game's model with
// the model's reward and ending (a terminal step has a terminal outcome; a continuing or
// truncated one leads to its next state, which is not terminal), every step after an
// episode's end a start state, every behaviour log-probability finite and <= 0, and the
// episodes counted as the steps that end them. What breaks a rule is an InvalidArgument
// naming the step and the rule; nothing of the message is used then.
#pragma once

#include "common/base/status.h"
#include "common/training/experience.h"
#include "common/training/train_options.h"
#include "proto/taxirl.pb.h"

namespace taxirl {

// Writes `batch` into *out (the batch fields and counters; the caller sets the ids and
// versions).
void EncodeExperience(const ExperienceBatch& batch, wire::ExperiencePush* out);

// Decodes `in` into *out and checks it against `options` (its game, masking and batch
// size), as above.
Status DecodeExperience(const wire::ExperiencePush& in, const TrainOptions& options,
                        ExperienceBatch* out);

}  // namespace taxirl
