// More work per push: R rollouts summed from one weight version against a naive loop of R
// single rollouts on a twin rule (same seed, so the same games and the same actions).

#include "worker/rules/rollout_sum.h"

#include <gtest/gtest.h>

#include <cmath>

#include "worker/rules/actor_critic.h"
#include "worker/rules/vpg.h"

namespace taxirl {
namespace {

// The sum is taken in the same order both ways; the tolerance covers a compiler fusing
// the additions differently (float gradients of magnitude ~1, a few ulps).
constexpr double kTolerance = 1e-5;

TrainOptions Small(Game game) {
  TrainOptions options;
  options.game.game = game;
  options.hidden = {16};
  return options;
}

Eigen::VectorXf InitialWeights(const NetworkShape& shape) {
  ActorCriticNet net(shape, 1);
  net.Initialize(7);
  return net.parameters();
}

void ExpectSumOfSingles(const RolloutRule& summed_rule, const RolloutRule& single_rule,
                        const Eigen::VectorXf& weights, int rollouts) {
  const std::span<const float> view(weights.data(), weights.size());
  RolloutGradient scratch, summed;
  SumRollouts(summed_rule, view, rollouts, &scratch, &summed);

  RolloutGradient expected, one;
  expected.gradient.setZero(weights.size());
  double policy_loss = 0.0, value_loss = 0.0, entropy = 0.0;
  for (int r = 0; r < rollouts; ++r) {
    single_rule(view, &one);
    expected.gradient += one.gradient;
    expected.env_steps += one.env_steps;
    expected.episodes_finished += one.episodes_finished;
    expected.episode_return_sum += one.episode_return_sum;
    policy_loss += one.policy_loss;
    value_loss += one.value_loss;
    entropy += one.entropy;
  }
  // The losses of a push are its rollouts' mean.
  EXPECT_NEAR(summed.policy_loss, policy_loss / rollouts, 1e-9 * (1 + std::abs(policy_loss)));
  EXPECT_NEAR(summed.value_loss, value_loss / rollouts, 1e-9 * (1 + std::abs(value_loss)));
  EXPECT_NEAR(summed.entropy, entropy / rollouts, 1e-9 * (1 + std::abs(entropy)));
  EXPECT_EQ(summed.env_steps, expected.env_steps);
  EXPECT_EQ(summed.episodes_finished, expected.episodes_finished);
  EXPECT_NEAR(summed.episode_return_sum, expected.episode_return_sum, 1e-9);
  ASSERT_EQ(summed.gradient.size(), expected.gradient.size());
  for (int64_t i = 0; i < expected.gradient.size(); ++i) {
    ASSERT_NEAR(summed.gradient[i], expected.gradient[i],
                kTolerance * std::max(1.0f, std::abs(expected.gradient[i])))
        << "parameter " << i;
  }
}

TEST(RolloutSumTest, ActorCriticPushOfSeveralRolloutsIsTheSumOfSingleOnes) {
  for (Game game : {Game::kClassic, Game::kThreePassengers}) {
    const TrainOptions options = Small(game);
    const NetworkShape shape = options.network_shape();
    ActorCritic summed(ActorCriticOptionsFrom(options), shape, options.game, 11);
    ActorCritic single(ActorCriticOptionsFrom(options), shape, options.game, 11);
    for (int rollouts : {1, 3, 8}) {
      ExpectSumOfSingles(
          [&](std::span<const float> w, RolloutGradient* out) { summed.ComputeGradient(w, out); },
          [&](std::span<const float> w, RolloutGradient* out) { single.ComputeGradient(w, out); },
          InitialWeights(shape), rollouts);
    }
  }
}

TEST(RolloutSumTest, VpgPushOfSeveralRolloutsIsTheSumOfSingleOnes) {
  TrainOptions options = Small(Game::kClassic);
  options.algorithm = Algorithm::kVpg;
  const NetworkShape shape = options.network_shape();
  Vpg summed(VpgOptionsFrom(options), shape, options.game, 5);
  Vpg single(VpgOptionsFrom(options), shape, options.game, 5);
  ExpectSumOfSingles(
      [&](std::span<const float> w, RolloutGradient* out) { summed.ComputeGradient(w, out); },
      [&](std::span<const float> w, RolloutGradient* out) { single.ComputeGradient(w, out); },
      InitialWeights(shape), 3);
}

}  // namespace
}  // namespace taxirl
