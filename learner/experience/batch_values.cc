#include "learner/experience/batch_values.h"

namespace taxirl {

void BatchValues::Compute(const ExperienceBatch& batch, float reward_scale, ActorCriticNet* net) {
  const int steps = batch.steps;
  const int n = batch.num_envs * steps;
  net->Forward(batch.states);
  bootstrap_states_.clear();
  bootstrap_steps_.clear();
  for (int i = 0; i < n; ++i) {
    const bool last = (i + 1) % steps == 0;
    if (batch.ends[i] == SegmentStepEnd::kTruncated ||
        (last && batch.ends[i] == SegmentStepEnd::kContinues)) {
      bootstrap_states_.push_back(batch.next_states[i]);
      bootstrap_steps_.push_back(i);
    }
  }
  if (!bootstrap_states_.empty()) net->Forward(bootstrap_states_, n);
  rewards_.resize(n);
  values_.resize(n);
  next_values_.resize(n);
  for (int i = 0; i < n; ++i) {
    rewards_[i] = batch.rewards[i] * reward_scale;
    values_[i] = net->value(i);
  }
  for (int i = 0; i < n; ++i) {
    const bool last = (i + 1) % steps == 0;
    next_values_[i] = last ? 0.0f : values_[i + 1];  // the bootstrap columns overwrite below
  }
  for (size_t k = 0; k < bootstrap_steps_.size(); ++k) {
    next_values_[bootstrap_steps_[k]] = net->value(n + static_cast<int>(k));
  }
}

SegmentSteps BatchValues::Segment(const ExperienceBatch& batch, int e) const {
  const size_t first = static_cast<size_t>(e) * batch.steps;
  const size_t steps = static_cast<size_t>(batch.steps);
  return SegmentSteps{std::span<const float>(rewards_).subspan(first, steps),
                      std::span<const float>(values_).subspan(first, steps),
                      std::span<const float>(next_values_).subspan(first, steps),
                      std::span<const SegmentStepEnd>(batch.ends).subspan(first, steps)};
}

}  // namespace taxirl
