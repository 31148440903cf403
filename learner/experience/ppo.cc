#include "learner/experience/ppo.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numeric>

#include "learner/experience/advantages.h"

namespace taxirl {

PpoLearner::PpoLearner(const TrainOptions& options)
    : options_(options), net_(options.network_shape(), 2 * options.actor_envs * options.unroll) {
  const size_t size = static_cast<size_t>(options.actor_envs) * options.unroll;
  advantages_.resize(size);
  targets_.resize(size);
  order_.resize(size);
}

void PpoLearner::Prepare(std::span<const float> weights, const ExperienceBatch& batch,
                         uint64_t shuffle_seed) {
  const int steps = batch.steps;
  if (batch.num_envs != options_.actor_envs || steps != options_.unroll) {
    std::fprintf(stderr, "PpoLearner: a batch of %d x %d steps, required %d x %d\n", batch.num_envs,
                 steps, options_.actor_envs, options_.unroll);
    std::abort();
  }
  batch_ = &batch;
  net_.SetParameters(weights);
  values_.Compute(batch, static_cast<float>(options_.reward_scale), &net_);
  for (int e = 0; e < batch.num_envs; ++e) {
    const size_t first = static_cast<size_t>(e) * steps;
    Gae(values_.Segment(batch, e), static_cast<float>(options_.gamma),
        static_cast<float>(options_.gae_lambda),
        std::span<float>(advantages_).subspan(first, steps),
        std::span<float>(targets_).subspan(first, steps));
  }
  rng_.Seed(shuffle_seed);
  step_ = 0;
  policy_loss_ = value_loss_ = entropy_ = 0.0;
  loss_terms_ = 0;
}

void PpoLearner::NextStepGradient(const Eigen::VectorXf& weights, Eigen::VectorXf* gradient) {
  const ExperienceBatch& batch = *batch_;
  const int n = static_cast<int>(order_.size());
  const int minibatches = options_.ppo_minibatches;
  const int minibatch = step_ % minibatches;
  ++step_;
  // A new pass: every step once, in a new random order (Fisher-Yates).
  if (minibatch == 0) {
    std::iota(order_.begin(), order_.end(), 0);
    for (int i = n - 1; i > 0; --i) {
      std::swap(order_[i], order_[rng_.UniformInt(static_cast<uint32_t>(i + 1))]);
    }
  }
  const int first = static_cast<int>(int64_t{minibatch} * n / minibatches);
  const int size = static_cast<int>(int64_t{minibatch + 1} * n / minibatches) - first;
  const std::span<const int> members(order_.data() + first, size);
  // The advantages, normalised over the minibatch (mean 0, standard deviation 1).
  states_.resize(size);
  normalised_.resize(size);
  double mean = 0.0;
  for (int c = 0; c < size; ++c) {
    states_[c] = batch.states[members[c]];
    mean += advantages_[members[c]];
  }
  mean /= size;
  double squares = 0.0;
  for (int c = 0; c < size; ++c) squares += std::pow(advantages_[members[c]] - mean, 2);
  const double deviation = size > 1 ? std::sqrt(squares / (size - 1)) : 0.0;
  const bool normalise =
      options_.ppo_normalize == TrainOptions::AdvantageNormalization::kPerMinibatch;
  for (int c = 0; c < size; ++c) {
    const double advantage = advantages_[members[c]];
    normalised_[c] =
        static_cast<float>(normalise ? (advantage - mean) / (deviation + 1e-8) : advantage);
  }
  // The loss's gradient at the outputs, the mean over the minibatch; one backward pass.
  net_.SetParameters(std::span<const float>(weights.data(), weights.size()));
  net_.Forward(states_);
  const float inverse_size = 1.0f / static_cast<float>(size);
  const float beta = static_cast<float>(options_.entropy_beta) * inverse_size;
  const float value_weight = static_cast<float>(options_.value_coefficient) * inverse_size;
  for (int c = 0; c < size; ++c) {
    const int i = members[c];
    const ActionMask mask = PolicyMask(states_[c], options_.masking);
    const float log_probability = MaskedLogProbability(net_.output(c), mask, batch.actions[i]);
    double surrogate_gradient = 0.0;
    policy_loss_ -= ClippedSurrogate(log_probability, batch.behaviour_log_probs[i], normalised_[c],
                                     options_.ppo_clip, &surrogate_gradient);
    float* output_gradient = net_.output_gradient(c);
    entropy_ += PolicyLossGradient(net_.output(c), mask, batch.actions[i],
                                   static_cast<float>(surrogate_gradient) * inverse_size, beta,
                                   output_gradient);
    const float error = net_.value(c) - targets_[i];
    output_gradient[kValueOutput] = value_weight * error;
    value_loss_ += 0.5 * static_cast<double>(error) * error;
  }
  loss_terms_ += size;
  gradient->setZero(net_.num_parameters());
  net_.Backward(size, gradient);
}

RolloutGradient PpoLearner::Summary() const {
  RolloutGradient summary;
  summary.env_steps = batch_->env_steps();
  summary.episodes_finished = batch_->episodes_finished;
  summary.episode_return_sum = batch_->episode_return_sum;
  if (loss_terms_ > 0) {
    summary.policy_loss = policy_loss_ / loss_terms_;
    summary.value_loss = value_loss_ / loss_terms_;
    summary.entropy = entropy_ / loss_terms_;
  }
  return summary;
}

}  // namespace taxirl
