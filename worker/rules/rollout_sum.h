// More work per push: several rollouts from the same weights, summed.
//
// A3C's gradient is a sum over the steps of a rollout (SPEC 5), so the sum of R rollouts
// computed from one weight version is the gradient R pushes would carry if no update came
// between them; the counters (env steps, episodes, returns) are summed as well. One push
// then amortises the round trip to the learner over R rollouts.
//
// Thread safety: as the rule's (one thread per rule).
#pragma once

#include <functional>
#include <span>

#include "common/net/actor_critic_net.h"

namespace taxirl {

// One rollout of a learning rule (worker/rules/actor_critic.h, worker/rules/vpg.h): from `weights`,
// writes the gradient and this rollout's counters into *out.
using RolloutRule = std::function<void(std::span<const float> weights, RolloutGradient* out)>;

// Runs `rule` `rollouts` (>= 1) times from `weights` and writes the sum into *out, with
// the mean of the rollouts' losses (a loss a rule does not report stays NaN); *scratch
// holds one rollout at a time (its buffers are reused across calls).
void SumRollouts(const RolloutRule& rule, std::span<const float> weights, int rollouts,
                 RolloutGradient* scratch, RolloutGradient* out);

}  // namespace taxirl
