// The n-step actor-critic of A3C (SPEC 5; Mnih et al. 2016), as a worker computes it.
//
// Given the current global weights, ComputeGradient() copies them, acts with the stochastic
// (masked) policy in the TaxiWorld(s) this object owns for up to t_max steps, computes the
// n-step returns
//   R_t = r_t + gamma r_{t+1} + ... + gamma^k V(s_{t+k}),
// bootstrapping from V at a cut, from 0 at a terminal state and from V of the last state at
// a truncation (the time limit is not a terminal state), the advantages A_t = R_t - V(s_t),
// and the gradient of
//   sum_t  -log pi(a_t|s_t) A_t  -  beta H(pi(.|s_t))  +  c_v (R_t - V(s_t))^2 / 2
// with R_t and A_t held constant. Rewards enter the returns multiplied by reward_scale.
//
// Two modes share the rule:
//   - A3C (num_envs = 1): a rollout ends after t_max steps or at the end of the episode; the
//     gradient is the sum over its steps, as in the paper.
//   - A2C (num_envs > 1): every environment takes t_max steps per rollout, episodes that end
//     start again inside it; the gradient is the mean over the environments of their sums.
// Not thread-safe: one ActorCritic per thread. No transport code: the gradient is a flat
// vector that the caller applies or ships.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "common/base/random.h"
#include "common/base/status.h"
#include "common/game/taxi_world.h"
#include "common/net/actor_critic_net.h"
#include "common/training/train_options.h"
#include "worker/rules/loss_terms.h"

namespace taxirl {

// A default-constructed ActorCriticOptions is ActorCriticOptionsFrom(TrainOptions{}): the
// defaults are written in TrainOptions only.
struct ActorCriticOptions {
  int num_envs = 1;                  // 1: A3C's worker; more: A2C
  int t_max = TrainOptions{}.t_max;  // steps per environment per rollout
  LossTerms loss;

  Status Validate() const;

  bool operator==(const ActorCriticOptions&) const = default;
};
// a3c: one environment, t_max; a2c: a2c_envs environments, a2c_steps. Other fields as given.
ActorCriticOptions ActorCriticOptionsFrom(const TrainOptions& options);

// How one step of a rollout ended.
enum class StepEnd { kContinues, kTerminal, kTruncated };

// The n-step returns of one environment's steps 0..n-1, computed backwards:
// R_{n-1+1} = bootstrap_value (V of the state after the last step, used only if the last
// step continues); at step t, R_t = r_t if it ended in a terminal state,
// r_t + gamma * truncation_values[t] if it was truncated (V of the state it stopped in),
// r_t + gamma R_{t+1} otherwise.
void NStepReturns(std::span<const float> rewards, std::span<const StepEnd> ends,
                  std::span<const float> truncation_values, float bootstrap_value, float gamma,
                  std::span<float> returns);

class ActorCritic {
 public:
  // `options`, `shape` and `game` must be valid and agree (shape.game == game.game), and
  // the rollout must fit kMaxNetworkColumns and kMaxWorkSpaceBytes (common/train_options.h;
  // TrainOptions::Validate() checks it); otherwise the constructor aborts.
  // Environment e is seeded with Rng::DeriveSeed(seed, e); actions are drawn from a stream
  // derived from `seed` as well.
  ActorCritic(const ActorCriticOptions& options, const NetworkShape& shape, const GameConfig& game,
              uint64_t seed);

  const ActorCriticOptions& options() const { return options_; }
  int64_t num_parameters() const { return net_.num_parameters(); }

  // One rollout from `weights` (num_parameters() floats) and the gradient it gives.
  // out->gradient is resized and overwritten; the counters count this rollout only.
  void ComputeGradient(std::span<const float> weights, RolloutGradient* out);
  void ComputeGradient(const Eigen::VectorXf& weights, RolloutGradient* out) {
    ComputeGradient(std::span<const float>(weights.data(), weights.size()), out);
  }
  // The network's own weight vector. An in-process caller may copy the global weights
  // straight into it and pass it back to ComputeGradient(), which then copies nothing.
  Eigen::VectorXf* weights_buffer() { return &net_.mutable_parameters(); }

  // The random streams (action sampling, then each environment's), for checkpoints.
  std::vector<std::array<uint64_t, 4>> rng_states();
  // Restores streams saved by rng_states() (1 + num_envs of them); every environment then
  // starts a new episode.
  Status SetRngStates(const std::vector<std::array<uint64_t, 4>>& states);

  // Where each environment is inside its episode, for checkpoints: with the random streams,
  // enough for a resumed rule to continue exactly as an uninterrupted one.
  struct EpisodePosition {
    int state = 0;
    int elapsed_steps = 0;
    double episode_return = 0.0;  // game rewards so far in this episode
  };
  std::vector<EpisodePosition> episode_positions() const;
  // Restores streams saved by rng_states() and the positions saved by episode_positions()
  // (one per environment): the episodes go on where they were.
  Status RestoreRollout(const std::vector<std::array<uint64_t, 4>>& states,
                        const std::vector<EpisodePosition>& positions);

 private:
  struct Env {
    TaxiWorld world;
    int state = 0;
    double episode_return = 0.0;  // game rewards so far in the current episode
  };

  // The steps of ComputeGradient(). Act: up to t_max steps of every environment with the
  // stochastic masked policy, into the rollout buffers and `out`'s counters; the steps
  // taken. LossGradient: the n-step returns per environment and the loss gradient at the
  // network's outputs of those steps, the mean losses into `out`.
  int Act(RolloutGradient* out);
  void LossGradient(int steps, RolloutGradient* out);

  ActorCriticOptions options_;
  ActorCriticNet net_;
  Rng rng_;
  std::vector<Env> envs_;
  // Rollout buffers, column t * num_envs + e of the network's work space.
  std::vector<int> actions_;
  std::vector<ActionMask> masks_;
  std::vector<float> rewards_;
  std::vector<StepEnd> ends_;
  std::vector<float> truncation_values_;
  std::vector<float> returns_;
  std::vector<int> states_scratch_;
  // One environment's steps, gathered from the strided columns for NStepReturns.
  std::vector<float> env_rewards_, env_truncation_values_, env_returns_;
  std::vector<StepEnd> env_ends_;
};

}  // namespace taxirl
