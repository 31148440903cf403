// ParameterServer: versions, staleness, rejection of bad gradients, clipping, counters,
// exact evaluation and the state a checkpoint holds.

#include "learner/training/parameter_server.h"

#include <gtest/gtest.h>

#include <cmath>
#include <thread>
#include <vector>

namespace taxirl {
namespace {

ParameterServerOptions ClassicOptions() {
  TrainOptions train;
  train.game.game = Game::kClassic;
  train.optimizer = OptimizerKind::kSgd;  // so the effect of a step is easy to predict
  train.learning_rate = 0.5;
  train.grad_clip = 0.0;
  train.max_staleness = 2;
  return ParameterServerOptions::From(train);
}

RolloutGradient Gradient(int64_t size, float value) {
  RolloutGradient update;
  update.gradient = Eigen::VectorXf::Constant(size, value);
  update.env_steps = 20;
  update.episodes_finished = 1;
  update.episode_return_sum = -7.0;
  return update;
}

TEST(ParameterServerOptionsTest, TheDefaultsAreTrainOptionsDefaults) {
  const TrainOptions train;
  const ParameterServerOptions options;
  EXPECT_EQ(options.shape, train.network_shape());
  EXPECT_EQ(options.shape.hidden, train.hidden);
  EXPECT_EQ(options.game.game, train.game.game);
  EXPECT_EQ(options.game.time_limit, train.game.time_limit);
  EXPECT_EQ(options.game.move_success_probability, train.game.move_success_probability);
  EXPECT_EQ(options.gamma, train.gamma);
  EXPECT_EQ(options.masking, train.masking);
  EXPECT_EQ(options.seed, train.seed);
  EXPECT_EQ(options.optimizer.kind, train.optimizer);
  EXPECT_EQ(options.optimizer.rmsprop_alpha, train.rmsprop_alpha);
  EXPECT_EQ(options.optimizer.rmsprop_epsilon, train.rmsprop_epsilon);
  EXPECT_EQ(options.schedule.kind, train.lr_schedule);
  EXPECT_EQ(options.schedule.base, train.learning_rate);
  EXPECT_EQ(options.schedule.decay_steps, train.schedule().decay_steps);
  EXPECT_EQ(options.grad_clip, train.grad_clip);
  EXPECT_EQ(options.max_staleness, train.max_staleness);
}

TEST(ParameterServerTest, StartsFromTheSeededInitialWeights) {
  const ParameterServerOptions options = ClassicOptions();
  ParameterServer server(options);
  ActorCriticNet net(options.shape, 1);
  net.Initialize(options.seed);
  Eigen::VectorXf weights;
  EXPECT_EQ(server.CopyWeights(&weights), 0);
  EXPECT_EQ(weights, net.parameters());
}

TEST(ParameterServerTest, AcceptedUpdateStepsAndIncrementsTheVersion) {
  ParameterServer server(ClassicOptions());
  Eigen::VectorXf before, after;
  server.CopyWeights(&before);
  const ApplyResult result = server.Apply(Gradient(server.num_parameters(), 0.2f), 0);
  ASSERT_TRUE(result.accepted()) << result.reason;
  EXPECT_EQ(result.version, 1);
  EXPECT_EQ(server.CopyWeights(&after), 1);
  EXPECT_NEAR((before - after).maxCoeff(), 0.1f, 1e-6);  // SGD: lr 0.5 * 0.2
  EXPECT_NEAR((before - after).minCoeff(), 0.1f, 1e-6);
  const TrainingCounters counters = server.counters();
  EXPECT_EQ(counters.env_steps, 20);
  EXPECT_EQ(counters.episodes, 1);
  EXPECT_EQ(counters.updates, 1);
}

TEST(ParameterServerTest, RejectsStaleWrongSizeAndNonFiniteGradients) {
  ParameterServer server(ClassicOptions());  // max_staleness 2
  const int64_t n = server.num_parameters();
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(server.Apply(Gradient(n, 0.0f), i).accepted());
  EXPECT_TRUE(server.Apply(Gradient(n, 0.0f), 1).accepted());    // 3 - 1 = 2: still fresh
  const ApplyResult stale = server.Apply(Gradient(n, 0.0f), 1);  // 4 - 1 = 3 > 2
  EXPECT_EQ(stale.verdict, ApplyVerdict::kStale);
  EXPECT_NE(stale.reason.find("version 1"), std::string::npos) << stale.reason;
  EXPECT_EQ(stale.version, 4);
  const ApplyResult future = server.Apply(Gradient(n, 0.0f), 9);
  EXPECT_EQ(future.verdict, ApplyVerdict::kStale);
  const ApplyResult wrong = server.Apply(Gradient(n - 1, 0.0f), 4);
  EXPECT_EQ(wrong.verdict, ApplyVerdict::kWrongSize);
  EXPECT_NE(wrong.reason.find("got " + std::to_string(n - 1)), std::string::npos);
  RolloutGradient nan = Gradient(n, 0.0f);
  nan.gradient[5] = NAN;
  EXPECT_EQ(server.Apply(nan, 4).verdict, ApplyVerdict::kNonFinite);
  const TrainingCounters counters = server.counters();
  EXPECT_EQ(counters.updates, 4);
  EXPECT_EQ(counters.rejected_stale, 2);
  EXPECT_EQ(counters.rejected_invalid, 2);
  // A refused push's counters are not added: they could claim anything.
  EXPECT_EQ(counters.env_steps, 20 * 4);
  EXPECT_EQ(server.version(), 4);
}

// PPO's epochs: several optimiser steps, each at the weights the one before made, and one
// version; Adam's moments carry from step to step as in a loop of Apply() calls.
TEST(ParameterServerTest, ApplyStepsMakesEveryStepAtTheWeightsBeforeItAndOneVersion) {
  TrainOptions train;
  train.optimizer = OptimizerKind::kAdam;
  train.grad_clip = 0.0;
  ParameterServer steps(ParameterServerOptions::From(train));
  ParameterServer loop(ParameterServerOptions::From(train));
  const int64_t n = steps.num_parameters();
  // A gradient that depends on where it is taken: w - 0.3.
  const auto gradient_at = [](const Eigen::VectorXf& weights, Eigen::VectorXf* gradient) {
    *gradient = weights.array() - 0.3f;
  };
  int calls = 0;
  const ApplyResult result =
      steps.ApplySteps(Gradient(n, 0.0f), 0, 3, [&](const Eigen::VectorXf& w, Eigen::VectorXf* g) {
        ++calls;
        gradient_at(w, g);
      });
  ASSERT_TRUE(result.accepted()) << result.reason;
  EXPECT_EQ(calls, 3);
  EXPECT_EQ(result.version, 1);
  EXPECT_GT(result.gradient_norm, 0.0);
  for (int step = 0; step < 3; ++step) {
    Eigen::VectorXf weights;
    const int64_t version = loop.CopyWeights(&weights);
    RolloutGradient update = Gradient(n, 0.0f);
    gradient_at(weights, &update.gradient);
    if (step > 0) update.env_steps = update.episodes_finished = 0;
    ASSERT_TRUE(loop.Apply(update, version).accepted());
  }
  Eigen::VectorXf stepped, looped;
  steps.CopyWeights(&stepped);
  loop.CopyWeights(&looped);
  EXPECT_TRUE(stepped.isApprox(looped, 1e-6f));
  Eigen::VectorXf initial;
  ParameterServer(ParameterServerOptions::From(train)).CopyWeights(&initial);
  EXPECT_GT((stepped - initial).norm(), 1e-3f) << "the steps moved the weights";
  const TrainingCounters counters = steps.counters();
  EXPECT_EQ(counters.updates, 1);
  EXPECT_EQ(counters.env_steps, 20);
  EXPECT_EQ(counters.episodes, 1);
  EXPECT_EQ(steps.SaveState().optimizer_steps, 3);
}

TEST(ParameterServerTest, ApplyStepsRefusesAStaleBatchAndUndoesEveryStepOfANonFiniteOne) {
  ParameterServer server(ClassicOptions());  // max_staleness 2
  const int64_t n = server.num_parameters();
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(server.Apply(Gradient(n, 0.0f), i).accepted());
  int calls = 0;
  const auto half = [&](const Eigen::VectorXf&, Eigen::VectorXf* g) {
    ++calls;
    *g = Eigen::VectorXf::Constant(n, 0.5f);
  };
  EXPECT_EQ(server.ApplySteps(Gradient(n, 0.0f), 0, 4, half).verdict, ApplyVerdict::kStale);
  EXPECT_EQ(calls, 0) << "a stale batch costs no step";
  Eigen::VectorXf before, after;
  server.CopyWeights(&before);
  const ApplyResult diverged =
      server.ApplySteps(Gradient(n, 0.0f), 3, 4, [&](const Eigen::VectorXf& w, Eigen::VectorXf* g) {
        half(w, g);
        if (calls == 3) (*g)[7] = NAN;
      });
  EXPECT_EQ(diverged.verdict, ApplyVerdict::kNonFinite);
  EXPECT_EQ(calls, 3);
  EXPECT_EQ(server.CopyWeights(&after), 3);
  EXPECT_EQ(before, after) << "the two finite steps were undone";
  const TrainingCounters counters = server.counters();
  EXPECT_EQ(counters.updates, 3);
  EXPECT_EQ(counters.env_steps, 60);
  EXPECT_EQ(counters.rejected_stale, 1);
  EXPECT_EQ(counters.rejected_invalid, 1);
}

TEST(ParameterServerTest, ClipsTheGlobalNormBeforeTheStep) {
  ParameterServerOptions options = ClassicOptions();
  options.grad_clip = 1.0;
  ParameterServer server(options);
  Eigen::VectorXf before, after;
  server.CopyWeights(&before);
  const RolloutGradient update = Gradient(server.num_parameters(), 1.0f);
  const ApplyResult result = server.Apply(update, 0);
  EXPECT_NEAR(result.gradient_norm, std::sqrt(static_cast<double>(server.num_parameters())), 1e-2);
  server.CopyWeights(&after);
  EXPECT_NEAR((before - after).norm(), 0.5, 1e-4);  // lr 0.5 times a unit-norm gradient
}

TEST(ParameterServerTest, ConcurrentAppliesAreAllCounted) {
  ParameterServerOptions options = ClassicOptions();
  options.max_staleness = 1'000'000;
  ParameterServer server(options);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&server] {
      for (int i = 0; i < 50; ++i) {
        EXPECT_TRUE(server.Apply(Gradient(server.num_parameters(), 0.0f), 0).accepted());
      }
    });
  }
  for (std::thread& thread : threads) thread.join();
  EXPECT_EQ(server.version(), 200);
  EXPECT_EQ(server.counters().env_steps, 200 * 20);
}

TEST(ParameterServerTest, EvaluateScoresTheGreedyPolicyExactly) {
  const ParameterServerOptions options = ClassicOptions();
  ParameterServer server(options);
  ActorCriticNet net(options.shape, 50);
  server.CopyWeights(&net.mutable_parameters());
  const NetworkPolicies policies = ComputePolicies(&net, Masking::kOn);
  const PolicyScore expected = server.scorer().ScoreDeterministic(policies.greedy);
  const PolicyScore score = server.Evaluate();
  EXPECT_DOUBLE_EQ(score.score, expected.score);
  EXPECT_NEAR(score.optimal_score, 7.93, 0.005);
  EXPECT_FALSE(score.solved);  // an untrained network
}

TEST(ParameterServerTest, SaveAndRestoreStateRoundTrip) {
  ParameterServerOptions options = ClassicOptions();
  options.optimizer.kind = OptimizerKind::kRmsProp;
  ParameterServer a(options), b(options);
  ASSERT_TRUE(a.Apply(Gradient(a.num_parameters(), 0.3f), 0).accepted());
  ASSERT_TRUE(b.RestoreState(a.SaveState()).ok());
  ASSERT_TRUE(a.Apply(Gradient(a.num_parameters(), -0.1f), 1).accepted());
  ASSERT_TRUE(b.Apply(Gradient(b.num_parameters(), -0.1f), 1).accepted());
  Eigen::VectorXf wa, wb;
  EXPECT_EQ(a.CopyWeights(&wa), b.CopyWeights(&wb));
  EXPECT_EQ(wa, wb);  // bit for bit: same weights, same RMSProp statistics

  ParameterServerState bad = a.SaveState();
  bad.weights.resize(10);
  const Status status = b.RestoreState(bad);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("got 10"), std::string::npos) << status.message();
}

}  // namespace
}  // namespace taxirl
