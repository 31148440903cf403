// VPG (REINFORCE) over whole episodes (SPEC 5), optionally with a learned value baseline.
//
// Given the current weights, ComputeGradient() plays `episodes` whole episodes with the
// stochastic (masked) policy and returns the gradient of
//   (1 / episodes) sum_episodes sum_t  -log pi(a_t|s_t) (G_t - b(s_t)) - beta H(pi(.|s_t))
//                                       [+ c_v (G_t - V(s_t))^2 / 2 with the baseline]
// with G_t = sum_k gamma^k r_{t+k} the discounted (scaled) return from t to the end of the
// episode (a truncated episode is cut there: REINFORCE does not bootstrap), b = V with
// Baseline::kLearned and 0 without. The value head shares the body; without a baseline it
// receives no gradient. Not thread-safe: one Vpg per thread.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "common/base/random.h"
#include "common/base/status.h"
#include "common/game/taxi_world.h"
#include "common/net/actor_critic_net.h"
#include "common/training/train_options.h"
#include "worker/rules/loss_terms.h"

namespace taxirl {

// A default-constructed VpgOptions is VpgOptionsFrom(TrainOptions{}): the defaults are
// written in TrainOptions only.
struct VpgOptions {
  int episodes = TrainOptions{}.vpg_episodes;  // whole episodes per gradient
  Baseline baseline = TrainOptions{}.vpg_baseline;
  LossTerms loss;

  Status Validate() const;

  bool operator==(const VpgOptions&) const = default;
};
VpgOptions VpgOptionsFrom(const TrainOptions& options);

// G_t = r_t + gamma G_{t+1}, G_n = 0, for one episode's rewards.
void DiscountedReturns(std::span<const float> rewards, float gamma, std::span<float> returns);

class Vpg {
 public:
  // `options`, `shape` and `game` must be valid and agree (shape.game == game.game), and
  // the rollout must fit kMaxNetworkColumns and kMaxWorkSpaceBytes (common/train_options.h;
  // TrainOptions::Validate() checks it); otherwise the constructor aborts.
  Vpg(const VpgOptions& options, const NetworkShape& shape, const GameConfig& game, uint64_t seed);

  const VpgOptions& options() const { return options_; }
  int64_t num_parameters() const { return net_.num_parameters(); }

  // `episodes` episodes from `weights` and the gradient they give (overwrites *out).
  void ComputeGradient(std::span<const float> weights, RolloutGradient* out);
  void ComputeGradient(const Eigen::VectorXf& weights, RolloutGradient* out) {
    ComputeGradient(std::span<const float>(weights.data(), weights.size()), out);
  }
  // The network's own weight vector. An in-process caller may copy the global weights
  // straight into it and pass it back to ComputeGradient(), which then copies nothing.
  Eigen::VectorXf* weights_buffer() { return &net_.mutable_parameters(); }

  // The random streams (action sampling, then the environment's), for checkpoints. Every
  // gradient starts new episodes, so the streams are all a resumed rule needs.
  std::vector<std::array<uint64_t, 4>> rng_states();
  Status SetRngStates(const std::vector<std::array<uint64_t, 4>>& states);

 private:
  VpgOptions options_;
  int time_limit_;
  ActorCriticNet net_;
  Rng rng_;
  TaxiWorld world_;
  std::vector<int> actions_;
  std::vector<ActionMask> masks_;
  std::vector<float> rewards_;
  std::vector<float> returns_;
};

}  // namespace taxirl
