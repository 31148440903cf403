#include "learner/experience/advantages.h"

#include <algorithm>
#include <cmath>

namespace taxirl {
namespace {

// The value step t bootstraps from: 0 past a terminal state.
float NextValue(const SegmentSteps& steps, size_t t) {
  return steps.ends[t] == SegmentStepEnd::kTerminal ? 0.0f : steps.next_values[t];
}

// Whether the trace goes on from step t to t + 1: t continues and is not the last.
bool TraceContinues(const SegmentSteps& steps, size_t t) {
  return steps.ends[t] == SegmentStepEnd::kContinues && t + 1 < steps.ends.size();
}

}  // namespace

void VTrace(const SegmentSteps& steps, std::span<const float> log_rhos,
            const VTraceOptions& options, std::span<float> targets,
            std::span<float> pg_advantages) {
  const float gamma = options.gamma;
  // v_{t+1} - V(x_{t+1}) of the step after t; 0 beyond the segment's end (v = V there).
  float next_correction = 0.0f;
  for (size_t t = steps.rewards.size(); t-- > 0;) {
    const float ratio = std::exp(log_rhos[t]);
    const float rho = std::min(options.rho_bar, ratio);
    const float c = std::min(options.c_bar, ratio);
    const float next_value = NextValue(steps, t);
    const float delta = rho * (steps.rewards[t] + gamma * next_value - steps.values[t]);
    const bool continues = TraceContinues(steps, t);
    const float correction = delta + (continues ? gamma * c * next_correction : 0.0f);
    targets[t] = steps.values[t] + correction;
    // v_{t+1}: the next step's target while the trace goes on, else its bootstrap value.
    const float next_target = continues ? steps.values[t + 1] + next_correction : next_value;
    pg_advantages[t] = rho * (steps.rewards[t] + gamma * next_target - steps.values[t]);
    next_correction = correction;
  }
}

void Gae(const SegmentSteps& steps, float gamma, float lambda, std::span<float> advantages,
         std::span<float> value_targets) {
  float next_advantage = 0.0f;
  for (size_t t = steps.rewards.size(); t-- > 0;) {
    const float delta = steps.rewards[t] + gamma * NextValue(steps, t) - steps.values[t];
    const float advantage =
        delta + (TraceContinues(steps, t) ? gamma * lambda * next_advantage : 0.0f);
    advantages[t] = advantage;
    value_targets[t] = advantage + steps.values[t];
    next_advantage = advantage;
  }
}

double ClippedSurrogate(double log_prob, double old_log_prob, double advantage, double epsilon,
                        double* gradient) {
  const double ratio = std::exp(log_prob - old_log_prob);
  const double unclipped = ratio * advantage;
  const double clipped = std::clamp(ratio, 1.0 - epsilon, 1.0 + epsilon) * advantage;
  // Ties go to the unclipped term: its derivative is the one-sided limit both agree on.
  const bool unclipped_is_min = unclipped <= clipped;
  *gradient = unclipped_is_min ? unclipped : 0.0;
  return unclipped_is_min ? unclipped : clipped;
}

}  // namespace taxirl
