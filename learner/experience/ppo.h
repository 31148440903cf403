// PpoLearner: the learning half of PPO (SPEC 8; Schulman et al. 2017, arXiv 1707.06347).
// From a batch of experience (common/training/experience.h) acted with the behaviour policy
// pi_old, it makes ppo_epochs passes, each over the batch's steps shuffled into
// ppo_minibatches minibatches; one optimiser step per minibatch descends
//   mean_t [ -min(r_t A_t, clip(r_t, 1 - eps, 1 + eps) A_t)  -  beta H(pi(.|x_t))
//            + c_v (G_t - V(x_t))^2 / 2 ],   r_t = pi(a_t|x_t) / pi_old(a_t|x_t),
// the mean over the minibatch's steps, with A_t the GAE(lambda) advantages of each segment
// (learner/experience/advantages.h) normalised over the minibatch (unless ppo_normalize
// says none), and G_t = A_t + V_old(x_t) before normalising. A_t and G_t are computed once per
// batch with the weights held when it arrives (in one process those it was acted with). Rewards
// enter scaled by reward_scale; masking as the run says. Each minibatch is one batched forward pass
// (the first layer a gather) and one backward pass. The caller runs the steps
// (ParameterServer::ApplySteps): Prepare(), then num_steps() calls of NextStepGradient(), each at
// the weights the steps before made. Not thread-safe: one caller.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <span>
#include <vector>

#include "common/base/random.h"
#include "common/net/actor_critic_net.h"
#include "common/training/experience.h"
#include "common/training/train_options.h"
#include "learner/experience/batch_values.h"

namespace taxirl {

class PpoLearner {
 public:
  // `options` must be valid: its network, loss terms, masking, PPO's epochs, minibatches,
  // clip and lambda, and the batch size (actor_envs segments of unroll steps).
  explicit PpoLearner(const TrainOptions& options);

  // The advantages and value targets of `batch` at `weights`, and a fresh minibatch order
  // from `shuffle_seed`. `batch` must have the options' size and valid states and actions
  // (the caller checks what came over the wire), and outlive the steps.
  void Prepare(std::span<const float> weights, const ExperienceBatch& batch, uint64_t shuffle_seed);
  // Optimiser steps per batch: epochs x minibatches.
  int num_steps() const { return options_.ppo_epochs * options_.ppo_minibatches; }
  // The gradient of the next minibatch's loss at `weights` into *gradient.
  void NextStepGradient(const Eigen::VectorXf& weights, Eigen::VectorXf* gradient);
  // The batch's counters, and the losses' means over the steps made since Prepare(): the
  // policy loss is the negated clipped surrogate.
  RolloutGradient Summary() const;

 private:
  TrainOptions options_;
  ActorCriticNet net_;  // columns: the batch's steps, then the bootstrap states
  BatchValues values_;
  const ExperienceBatch* batch_ = nullptr;
  // Per step, in batch order: GAE's advantages and the value targets.
  std::vector<float> advantages_, targets_;
  Rng rng_;
  std::vector<int> order_;  // the steps of this pass, minibatch after minibatch
  int step_ = 0;            // of num_steps()
  // The current minibatch: its states and normalised advantages.
  std::vector<int> states_;
  std::vector<float> normalised_;
  double policy_loss_ = 0.0, value_loss_ = 0.0, entropy_ = 0.0;
  int64_t loss_terms_ = 0;
};

}  // namespace taxirl
