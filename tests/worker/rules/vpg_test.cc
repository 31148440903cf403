// VPG (REINFORCE): discounted returns, whole-episode batches, and learning classic.

#include "worker/rules/vpg.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "learner/training/parameter_server.h"

namespace taxirl {
namespace {

TEST(DiscountedReturnsTest, MatchesTheSumOfDiscountedRewards) {
  Rng rng(4);
  const float gamma = 0.95f;
  std::vector<float> rewards(30), returns(30);
  for (float& r : rewards) r = static_cast<float>(rng.UniformDouble() - 0.5);
  DiscountedReturns(rewards, gamma, returns);
  for (int t = 0; t < 30; ++t) {
    double expected = 0.0;
    for (int k = t; k < 30; ++k) expected += std::pow(gamma, k - t) * rewards[k];
    EXPECT_NEAR(returns[t], expected, 1e-5) << t;
  }
}

GameConfig Classic(int time_limit = 200) {
  GameConfig game;
  game.game = Game::kClassic;
  game.time_limit = time_limit;
  return game;
}

Eigen::VectorXf InitialWeights(const NetworkShape& shape) {
  ActorCriticNet net(shape, 1);
  net.Initialize(1);
  return net.parameters();
}

TEST(VpgOptionsTest, TheDefaultsAreTrainOptionsDefaults) {
  const TrainOptions train;
  const VpgOptions options;
  EXPECT_EQ(options, VpgOptionsFrom(train));
  EXPECT_EQ(options.episodes, train.vpg_episodes);
  EXPECT_EQ(options.baseline, train.vpg_baseline);
  EXPECT_EQ(options.loss.gamma, train.gamma);
  EXPECT_EQ(options.loss.entropy_beta, train.entropy_beta);
  EXPECT_EQ(options.loss.value_coefficient, train.value_coefficient);
  EXPECT_EQ(options.loss.reward_scale, train.reward_scale);
  EXPECT_EQ(options.loss.masking, train.masking);
}

TEST(VpgTest, PlaysWholeEpisodes) {
  const GameConfig game = Classic(3);  // no delivery fits in 3 steps
  NetworkShape shape;
  shape.game = Game::kClassic;
  shape.hidden = {128, 128};
  VpgOptions options;
  options.episodes = 5;
  Vpg rule(options, shape, game, 1);
  RolloutGradient out;
  rule.ComputeGradient(InitialWeights(shape), &out);
  EXPECT_EQ(out.env_steps, 15);
  EXPECT_EQ(out.episodes_finished, 5);
  EXPECT_DOUBLE_EQ(out.episode_return_sum, -15.0);
  EXPECT_TRUE(out.gradient.allFinite());
  EXPECT_GT(out.gradient.norm(), 0.0f);
}

// Episodes times the time limit past kMaxNetworkColumns is a programmer error caught before
// the product wraps an int or the network asks for its memory.
TEST(VpgDeathTest, EpisodesTimesTheTimeLimitPastTheColumnBoundAbortsBeforeAllocating) {
  const GameConfig game = Classic(2'000'000'000);
  NetworkShape shape;
  shape.game = Game::kClassic;
  VpgOptions options;
  options.episodes = 4;
  EXPECT_DEATH(Vpg(options, shape, game, 1), "Vpg: invalid or disagreeing options");
}

TEST(VpgTest, WithoutBaselineTheValueHeadGetsNoGradient) {
  const GameConfig game = Classic(20);
  NetworkShape shape;
  shape.game = Game::kClassic;
  shape.hidden = {128, 128};
  VpgOptions options;
  options.baseline = Baseline::kNone;
  Vpg rule(options, shape, game, 1);
  RolloutGradient out;
  rule.ComputeGradient(InitialWeights(shape), &out);
  // The value head: its weights (a column of the transposed output layer) and its bias.
  const int last = shape.num_layers() - 1;
  ActorCriticNet view(shape, 1);
  EXPECT_EQ(view.Weights(out.gradient, last).col(kValueOutput).cwiseAbs().maxCoeff(), 0.0f);
  EXPECT_GT(view.Weights(out.gradient, last).col(0).cwiseAbs().maxCoeff(), 0.0f);
  EXPECT_EQ(out.gradient[shape.bias_offset(last) + kValueOutput], 0.0f);
  EXPECT_NE(out.gradient[shape.bias_offset(last)], 0.0f);  // the policy still learns
}

// With the defaults, seed 1 solved classic at 313k steps; seeds 2-5 at 320k, 464k, 358k
// and 342k (bench/RESULTS.md, "Network and in-process training").
TEST(VpgLearningTest, WithBaselineSolvesClassic) {
  TrainOptions options;
  options.algorithm = Algorithm::kVpg;
  options.game.game = Game::kClassic;
  options.seed = 1;
  const int64_t budget = 1'000'000;
  ParameterServer server(ParameterServerOptions::From(options));
  Vpg rule(VpgOptionsFrom(options), options.network_shape(), options.game, options.seed);
  Eigen::VectorXf weights;
  RolloutGradient update;
  PolicyScore score;
  while (server.counters().env_steps < budget && !score.solved) {
    const int64_t version = server.CopyWeights(&weights);
    rule.ComputeGradient(weights, &update);
    ASSERT_TRUE(server.Apply(update, version).accepted());
    if (server.counters().updates % options.eval_interval == 0) score = server.Evaluate();
  }
  EXPECT_LT(score.gap, kSolvedGap) << "after " << server.counters().env_steps << " steps";
}

}  // namespace
}  // namespace taxirl
