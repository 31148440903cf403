// The n-step actor-critic rule: returns against a naive loop, rollout bookkeeping, and
// learning both games in one process with fixed seeds.

#include "worker/rules/actor_critic.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "learner/training/parameter_server.h"

namespace taxirl {
namespace {

// R_t straight from the definition: discounted rewards up to the first step that ends the
// episode or the rollout, plus the discounted bootstrap that applies there.
std::vector<float> NaiveReturns(const std::vector<float>& rewards, const std::vector<StepEnd>& ends,
                                const std::vector<float>& truncation_values, float bootstrap,
                                float gamma) {
  const int n = static_cast<int>(rewards.size());
  std::vector<float> returns(n);
  for (int t = 0; t < n; ++t) {
    double total = 0.0, discount = 1.0;
    int k = t;
    for (; k < n; ++k) {
      total += discount * rewards[k];
      discount *= gamma;
      if (ends[k] != StepEnd::kContinues) break;
    }
    if (k == n) {
      total += discount * bootstrap;  // the cut: V of the next state
    } else if (ends[k] == StepEnd::kTruncated) {
      total += discount * truncation_values[k];  // V of the state the time limit stopped in
    }                                            // terminal: 0
    returns[t] = static_cast<float>(total);
  }
  return returns;
}

TEST(NStepReturnsTest, MatchesNaiveLoopAtTerminalCutAndTruncation) {
  Rng rng(3);
  const float gamma = 0.9f;
  for (int trial = 0; trial < 200; ++trial) {
    const int n = 1 + static_cast<int>(rng.UniformInt(12));
    std::vector<float> rewards(n), truncation_values(n);
    std::vector<StepEnd> ends(n);
    for (int t = 0; t < n; ++t) {
      rewards[t] = static_cast<float>(rng.UniformDouble() * 2 - 1);
      truncation_values[t] = static_cast<float>(rng.UniformDouble() * 4 - 2);
      const uint32_t kind = rng.UniformInt(6);
      ends[t] =
          kind == 0 ? StepEnd::kTerminal : (kind == 1 ? StepEnd::kTruncated : StepEnd::kContinues);
    }
    const float bootstrap = static_cast<float>(rng.UniformDouble() * 4 - 2);
    std::vector<float> returns(n);
    NStepReturns(rewards, ends, truncation_values, bootstrap, gamma, returns);
    const std::vector<float> expected =
        NaiveReturns(rewards, ends, truncation_values, bootstrap, gamma);
    for (int t = 0; t < n; ++t) EXPECT_NEAR(returns[t], expected[t], 1e-5) << trial << " " << t;
  }
}

TEST(NStepReturnsTest, HandComputedCases) {
  const float gamma = 0.5f;
  std::vector<float> returns(3);
  // Cut after 3 steps: R_2 = 1 + 0.5 * 8 = 5, R_1 = 1 + 2.5, R_0 = 1 + 1.75.
  NStepReturns(std::vector<float>{1, 1, 1},
               std::vector<StepEnd>{StepEnd::kContinues, StepEnd::kContinues, StepEnd::kContinues},
               std::vector<float>{0, 0, 0}, 8.0f, gamma, returns);
  EXPECT_FLOAT_EQ(returns[2], 5.0f);
  EXPECT_FLOAT_EQ(returns[0], 2.75f);
  // Terminal at step 1: no bootstrap through it; step 2 starts a new episode.
  NStepReturns(std::vector<float>{1, 2, 1},
               std::vector<StepEnd>{StepEnd::kContinues, StepEnd::kTerminal, StepEnd::kContinues},
               std::vector<float>{0, 0, 0}, 8.0f, gamma, returns);
  EXPECT_FLOAT_EQ(returns[1], 2.0f);
  EXPECT_FLOAT_EQ(returns[0], 2.0f);
  EXPECT_FLOAT_EQ(returns[2], 5.0f);
  // Truncated at step 1: bootstrap from V of the state it stopped in (6), not 0.
  NStepReturns(std::vector<float>{1, 2, 1},
               std::vector<StepEnd>{StepEnd::kContinues, StepEnd::kTruncated, StepEnd::kContinues},
               std::vector<float>{0, 6, 0}, 8.0f, gamma, returns);
  EXPECT_FLOAT_EQ(returns[1], 5.0f);
  EXPECT_FLOAT_EQ(returns[0], 3.5f);
}

GameConfig Classic(int time_limit = 200) {
  GameConfig game;
  game.game = Game::kClassic;
  game.time_limit = time_limit;
  return game;
}

NetworkShape ShapeFor(const GameConfig& game) {
  NetworkShape shape;
  shape.game = game.game;
  shape.hidden = {128, 128};
  return shape;
}

Eigen::VectorXf InitialWeights(const NetworkShape& shape, uint64_t seed) {
  ActorCriticNet net(shape, 1);
  net.Initialize(seed);
  return net.parameters();
}

TEST(ActorCriticOptionsTest, TheDefaultsAreTrainOptionsDefaults) {
  const TrainOptions train;
  const ActorCriticOptions options;
  EXPECT_EQ(options, ActorCriticOptionsFrom(train));
  EXPECT_EQ(options.num_envs, 1);
  EXPECT_EQ(options.t_max, train.t_max);
  EXPECT_EQ(options.loss.gamma, train.gamma);
  EXPECT_EQ(options.loss.entropy_beta, train.entropy_beta);
  EXPECT_EQ(options.loss.value_coefficient, train.value_coefficient);
  EXPECT_EQ(options.loss.reward_scale, train.reward_scale);
  EXPECT_EQ(options.loss.masking, train.masking);
}

TEST(ActorCriticTest, A3cRolloutEndsWithTheEpisode) {
  // No delivery fits in 3 steps, so every episode is truncated with return -3.
  const GameConfig game = Classic(3);
  ActorCriticOptions options;
  options.t_max = 20;
  ActorCritic rule(options, ShapeFor(game), game, 5);
  const Eigen::VectorXf weights = InitialWeights(ShapeFor(game), 1);
  RolloutGradient out;
  rule.ComputeGradient(weights, &out);
  EXPECT_EQ(out.env_steps, 3);
  EXPECT_EQ(out.episodes_finished, 1);
  EXPECT_DOUBLE_EQ(out.episode_return_sum, -3.0);
  ASSERT_EQ(out.gradient.size(), weights.size());
  EXPECT_TRUE(out.gradient.allFinite());
  EXPECT_GT(out.gradient.norm(), 0.0f);
}

TEST(ActorCriticTest, A3cRolloutIsCutAtTmax) {
  const GameConfig game = Classic();
  ActorCriticOptions options;
  options.t_max = 7;
  ActorCritic rule(options, ShapeFor(game), game, 5);
  RolloutGradient out;
  rule.ComputeGradient(InitialWeights(ShapeFor(game), 1), &out);
  EXPECT_EQ(out.env_steps, 7);  // an untrained policy does not deliver in 7 steps
  EXPECT_EQ(out.episodes_finished, 0);
}

// A rollout past the bounds of common/train_options.h is a programmer error caught before
// the network asks for its memory (an int product would have wrapped, or bad_alloc).
TEST(ActorCriticDeathTest, ARolloutPastTheColumnBoundAbortsBeforeAllocating) {
  const GameConfig game = Classic();
  ActorCriticOptions options;
  options.num_envs = 100'000'000;
  options.t_max = 5;
  EXPECT_DEATH(ActorCritic(options, ShapeFor(game), game, 1),
               "ActorCritic: invalid or disagreeing options");
  options.num_envs = 1;
  options.t_max = 2'000'000'000;
  EXPECT_DEATH(ActorCritic(options, ShapeFor(game), game, 1),
               "ActorCritic: invalid or disagreeing options");
}

TEST(ActorCriticTest, A2cEnvironmentsGoOnAcrossEpisodes) {
  const GameConfig game = Classic(3);
  ActorCriticOptions options;
  options.num_envs = 4;
  options.t_max = 5;
  ActorCritic rule(options, ShapeFor(game), game, 5);
  RolloutGradient out;
  rule.ComputeGradient(InitialWeights(ShapeFor(game), 1), &out);
  EXPECT_EQ(out.env_steps, 20);
  EXPECT_EQ(out.episodes_finished, 4);  // each environment ends one episode at step 3
  EXPECT_DOUBLE_EQ(out.episode_return_sum, -12.0);
  EXPECT_TRUE(out.gradient.allFinite());
}

TEST(ActorCriticTest, SameSeedSameGradient) {
  const GameConfig game = Classic();
  ActorCriticOptions options;
  ActorCritic a(options, ShapeFor(game), game, 9), b(options, ShapeFor(game), game, 9);
  const Eigen::VectorXf weights = InitialWeights(ShapeFor(game), 2);
  RolloutGradient ga, gb;
  a.ComputeGradient(weights, &ga);
  b.ComputeGradient(weights, &gb);
  EXPECT_EQ(ga.gradient, gb.gradient);
}

struct TrainResult {
  PolicyScore score;
  int64_t env_steps = 0;
};

// The in-process loop of `taxi train --in-process`: copy, compute, apply; an exact check
// every eval_interval updates until solved or the step budget is spent.
TrainResult TrainUntilSolved(const TrainOptions& options) {
  ParameterServer server(ParameterServerOptions::From(options));
  ActorCritic rule(ActorCriticOptionsFrom(options), options.network_shape(), options.game,
                   options.seed);
  Eigen::VectorXf weights;
  RolloutGradient update;
  TrainResult result;
  while (true) {
    const int64_t version = server.CopyWeights(&weights);
    rule.ComputeGradient(weights, &update);
    EXPECT_TRUE(server.Apply(update, version).accepted());
    const TrainingCounters counters = server.counters();
    if (counters.updates % options.eval_interval != 0) continue;
    result.score = server.Evaluate();
    result.env_steps = counters.env_steps;
    if (result.score.solved || counters.env_steps >= options.max_steps) return result;
  }
}

// The step budgets are three times or more the most steps the default recipe needed on
// the 5 seeds checked by hand (bench/RESULTS.md, "Network and in-process training"): A3C
// classic 73k-89k, A2C classic 144k-184k, A3C three passengers 87k-106k.
TEST(ActorCriticLearningTest, A3cSolvesClassicWithTheDefaults) {
  TrainOptions options;
  options.game.game = Game::kClassic;
  options.seed = 1;
  options.max_steps = 400'000;
  const TrainResult result = TrainUntilSolved(options);
  EXPECT_TRUE(result.score.solved)
      << "gap " << result.score.gap << " after " << result.env_steps << " steps";
  EXPECT_LT(result.score.gap, kSolvedGap);
}

TEST(ActorCriticLearningTest, A2cSolvesClassicWithTheDefaults) {
  TrainOptions options;
  options.algorithm = Algorithm::kA2c;
  options.game.game = Game::kClassic;
  options.seed = 1;
  options.max_steps = 600'000;
  const TrainResult result = TrainUntilSolved(options);
  EXPECT_TRUE(result.score.solved)
      << "gap " << result.score.gap << " after " << result.env_steps << " steps";
}

TEST(ActorCriticLearningTest, A3cSolvesThreePassengersWithTheDefaults) {
  TrainOptions options;
  options.game.game = Game::kThreePassengers;
  options.seed = 1;
  options.max_steps = 600'000;
  const TrainResult result = TrainUntilSolved(options);
  EXPECT_TRUE(result.score.solved)
      << "gap " << result.score.gap << " after " << result.env_steps << " steps";
}

}  // namespace
}  // namespace taxirl
