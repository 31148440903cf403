// IMPALA's two halves: the actor records what it did, and the learner's batched update is,
// on-policy and unclipped, exactly A2C's (V-trace with rho = c = 1 is the n-step return), so
// the gradient is held to an independent implementation; off-policy, the importance weights
// change it.

#include "learner/experience/impala.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "worker/rules/actor_critic.h"
#include "worker/rules/experience_actor.h"

namespace taxirl {
namespace {

TrainOptions Small(Game game) {
  TrainOptions options;
  options.algorithm = Algorithm::kImpala;
  options.game.game = game;
  options.game.time_limit = 30;  // truncations inside the batch
  options.hidden = {16};
  options.actor_envs = 4;
  options.unroll = 12;
  return options;
}

Eigen::VectorXf InitialWeights(const NetworkShape& shape, uint64_t seed) {
  ActorCriticNet net(shape, 1);
  net.Initialize(seed);
  return net.parameters();
}

TEST(ExperienceActorTest, RecordsEveryStepWithItsBehaviourProbabilityAndWhereItLed) {
  const TrainOptions options = Small(Game::kThreePassengers);
  ExperienceActor actor(options, 5);
  *actor.weights_buffer() = InitialWeights(options.network_shape(), 2);
  ActorCriticNet net(options.network_shape(), 1);
  net.mutable_parameters() = *actor.weights_buffer();
  ExperienceBatch batch;
  int truncations = 0;
  for (int round = 0; round < 3; ++round) {
    actor.Collect(&batch);
    ASSERT_EQ(batch.num_envs, options.actor_envs);
    ASSERT_EQ(batch.steps, options.unroll);
    ASSERT_EQ(batch.env_steps(), options.actor_envs * options.unroll);
    for (int i = 0; i < batch.num_envs * batch.steps; ++i) {
      net.ForwardAt(0, batch.states[i]);
      const ActionMask mask = PolicyMask(batch.states[i], options.masking);
      ASSERT_TRUE(mask.allows(batch.actions[i])) << "step " << i;
      EXPECT_NEAR(batch.behaviour_log_probs[i],
                  MaskedLogProbability(net.output(0), mask, batch.actions[i]), 1e-5);
      EXPECT_LE(batch.behaviour_log_probs[i], 0.0f);
      const bool last = (i + 1) % batch.steps == 0;
      if (batch.ends[i] == SegmentStepEnd::kContinues && !last) {
        EXPECT_EQ(batch.next_states[i], batch.states[i + 1]) << "step " << i;
      }
      truncations += batch.ends[i] == SegmentStepEnd::kTruncated;
    }
  }
  EXPECT_GT(truncations, 0) << "the batch crosses the time limit";
  EXPECT_EQ(batch.episodes_finished > 0, true);
}

// The same rollout both ways: ExperienceActor and A2C's ActorCritic step the same games
// with the same seeds and draws.
TEST(ImpalaLearnerTest, OnPolicyUnclippedUpdateIsA2csOnTheSameRollout) {
  for (Game game : {Game::kClassic, Game::kThreePassengers}) {
    SCOPED_TRACE(GameName(game));
    TrainOptions options = Small(game);
    TrainOptions a2c = options;
    a2c.algorithm = Algorithm::kA2c;
    a2c.a2c_envs = options.actor_envs;
    a2c.a2c_steps = options.unroll;
    const Eigen::VectorXf weights = InitialWeights(options.network_shape(), 3);
    const std::span<const float> view(weights.data(), weights.size());

    ExperienceActor actor(options, 7);
    ActorCritic reference(ActorCriticOptionsFrom(a2c), a2c.network_shape(), a2c.game, 7);
    ImpalaLearner learner(options);
    for (int round = 0; round < 3; ++round) {
      *actor.weights_buffer() = weights;
      ExperienceBatch batch;
      actor.Collect(&batch);
      RolloutGradient impala, expected;
      learner.ComputeGradient(view, batch, &impala);
      reference.ComputeGradient(view, &expected);
      ASSERT_EQ(impala.env_steps, expected.env_steps);
      ASSERT_EQ(impala.episodes_finished, expected.episodes_finished);
      ASSERT_NEAR(impala.episode_return_sum, expected.episode_return_sum, 1e-9);
      ASSERT_EQ(impala.gradient.size(), expected.gradient.size());
      ASSERT_GT(expected.gradient.norm(), 1e-3) << "a gradient worth comparing";
      const float scale = std::max(1.0f, expected.gradient.cwiseAbs().maxCoeff());
      for (int64_t p = 0; p < expected.gradient.size(); ++p) {
        ASSERT_NEAR(impala.gradient[p], expected.gradient[p], 1e-4f * scale)
            << "round " << round << " parameter " << p;
      }
      EXPECT_NEAR(impala.entropy, expected.entropy, 1e-5);
    }
  }
}

// Acted with other weights, the batch is off-policy: the importance weights (clipped at
// rho_bar = c_bar = 1) change the update, and tighter clips change it again.
TEST(ImpalaLearnerTest, OffPolicyBatchesAreCorrectedByTheClippedImportanceWeights) {
  TrainOptions options = Small(Game::kClassic);
  ExperienceActor actor(options, 9);
  *actor.weights_buffer() = InitialWeights(options.network_shape(), 4);
  ExperienceBatch batch;
  actor.Collect(&batch);
  const Eigen::VectorXf learner_weights = InitialWeights(options.network_shape(), 5);
  const std::span<const float> view(learner_weights.data(), learner_weights.size());

  ImpalaLearner clipped(options);
  RolloutGradient with_weights, on_policy, tighter;
  clipped.ComputeGradient(view, batch, &with_weights);
  // The same batch as if the learner's own policy had acted: log mu = log pi.
  ExperienceBatch relabelled = batch;
  ActorCriticNet net(options.network_shape(), 1);
  net.SetParameters(view);
  for (size_t i = 0; i < batch.states.size(); ++i) {
    net.ForwardAt(0, batch.states[i]);
    relabelled.behaviour_log_probs[i] = MaskedLogProbability(
        net.output(0), PolicyMask(batch.states[i], options.masking), batch.actions[i]);
  }
  clipped.ComputeGradient(view, relabelled, &on_policy);
  options.rho_bar = options.c_bar = 0.5;
  ImpalaLearner tight(options);
  tight.ComputeGradient(view, batch, &tighter);
  EXPECT_GT((with_weights.gradient - on_policy.gradient).norm(), 1e-3 * on_policy.gradient.norm());
  EXPECT_GT((tighter.gradient - with_weights.gradient).norm(), 1e-3 * with_weights.gradient.norm());
  for (const RolloutGradient* g : {&with_weights, &on_policy, &tighter}) {
    EXPECT_TRUE(g->gradient.allFinite());
  }
}

}  // namespace
}  // namespace taxirl
