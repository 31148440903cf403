#include "learner/experience/impala.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace taxirl {

ImpalaLearner::ImpalaLearner(const TrainOptions& options)
    : options_(options), net_(options.network_shape(), 2 * options.actor_envs * options.unroll) {
  const size_t size = static_cast<size_t>(options.actor_envs) * options.unroll;
  for (std::vector<float>* buffer : {&log_rhos_, &targets_, &advantages_}) {
    buffer->resize(size);
  }
}

void ImpalaLearner::ComputeGradient(std::span<const float> weights, const ExperienceBatch& batch,
                                    RolloutGradient* out) {
  const int steps = batch.steps;
  const int n = batch.num_envs * steps;
  if (batch.num_envs != options_.actor_envs || steps != options_.unroll) {
    std::fprintf(stderr, "ImpalaLearner: a batch of %d x %d steps, required %d x %d\n",
                 batch.num_envs, steps, options_.actor_envs, options_.unroll);
    std::abort();
  }
  net_.SetParameters(weights);
  // 1. V and the policy of the weights held now at every step, in one batched pass, and
  //    the values the steps bootstrap from.
  values_.Compute(batch, static_cast<float>(options_.reward_scale), &net_);
  for (int i = 0; i < n; ++i) {
    log_rhos_[i] =
        MaskedLogProbability(net_.output(i), PolicyMask(batch.states[i], options_.masking),
                             batch.actions[i]) -
        batch.behaviour_log_probs[i];
  }
  // 2. V-trace over each segment.
  const VTraceOptions vtrace{static_cast<float>(options_.gamma),
                             static_cast<float>(options_.rho_bar),
                             static_cast<float>(options_.c_bar)};
  for (int e = 0; e < batch.num_envs; ++e) {
    const size_t first = static_cast<size_t>(e) * steps;
    VTrace(values_.Segment(batch, e), std::span<const float>(log_rhos_).subspan(first, steps),
           vtrace, std::span<float>(targets_).subspan(first, steps),
           std::span<float>(advantages_).subspan(first, steps));
  }
  // 3. The loss gradient at the outputs of every step, the mean over segments.
  const float inverse_envs = 1.0f / static_cast<float>(batch.num_envs);
  const float beta = static_cast<float>(options_.entropy_beta) * inverse_envs;
  const float value_weight = static_cast<float>(options_.value_coefficient) * inverse_envs;
  double policy_loss = 0.0, value_loss = 0.0, entropy = 0.0;
  for (int i = 0; i < n; ++i) {
    float* gradient = net_.output_gradient(i);
    float log_probability = 0.0f;
    entropy += PolicyLossGradient(net_.output(i), PolicyMask(batch.states[i], options_.masking),
                                  batch.actions[i], advantages_[i] * inverse_envs, beta, gradient,
                                  &log_probability);
    const float error = values_.values()[i] - targets_[i];
    gradient[kValueOutput] = value_weight * error;
    policy_loss += -static_cast<double>(advantages_[i]) * log_probability;
    value_loss += 0.5 * static_cast<double>(error) * error;
  }
  // 4. One backward pass over every step.
  out->gradient.setZero(net_.num_parameters());
  net_.Backward(n, &out->gradient);
  out->env_steps = n;
  out->episodes_finished = batch.episodes_finished;
  out->episode_return_sum = batch.episode_return_sum;
  out->policy_loss = policy_loss / n;
  out->value_loss = value_loss / n;
  out->entropy = entropy / n;
}

}  // namespace taxirl
