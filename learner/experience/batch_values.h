// BatchValues: what both learners from experience (IMPALA, PPO) first compute of a batch
// (common/training/experience.h) with the weights they hold: per step the scaled reward,
// the critic's V(x_t) and the value the step bootstraps from (learner/experience/
// advantages.h says which), in one batched forward pass over the batch's steps (network
// columns [0, n)) and one over the states the segments' ends and truncations bootstrap from
// (columns from n on). The steps' outputs stay in the network's columns [0, n) for the
// loss and the backward pass that follow.
#pragma once

#include <span>
#include <vector>

#include "common/net/actor_critic_net.h"
#include "common/training/experience.h"
#include "learner/experience/advantages.h"

namespace taxirl {

class BatchValues {
 public:
  // `net` holds the weights and at least 2 * batch.env_steps() columns.
  void Compute(const ExperienceBatch& batch, float reward_scale, ActorCriticNet* net);

  // Segment e's steps, for VTrace() and Gae().
  SegmentSteps Segment(const ExperienceBatch& batch, int e) const;
  // Per step, in batch order.
  std::span<const float> rewards() const { return rewards_; }
  std::span<const float> values() const { return values_; }

 private:
  std::vector<float> rewards_, values_, next_values_;
  std::vector<int> bootstrap_states_, bootstrap_steps_;
};

}  // namespace taxirl
