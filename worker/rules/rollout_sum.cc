#include "worker/rules/rollout_sum.h"

namespace taxirl {

void SumRollouts(const RolloutRule& rule, std::span<const float> weights, int rollouts,
                 RolloutGradient* scratch, RolloutGradient* out) {
  rule(weights, out);
  for (int r = 1; r < rollouts; ++r) {
    rule(weights, scratch);
    out->gradient += scratch->gradient;
    out->env_steps += scratch->env_steps;
    out->episodes_finished += scratch->episodes_finished;
    out->episode_return_sum += scratch->episode_return_sum;
    out->policy_loss += scratch->policy_loss;
    out->value_loss += scratch->value_loss;
    out->entropy += scratch->entropy;
  }
  out->policy_loss /= rollouts;
  out->value_loss /= rollouts;
  out->entropy /= rollouts;
}

}  // namespace taxirl
