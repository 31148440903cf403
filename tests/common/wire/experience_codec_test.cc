// The experience push on the wire: a real actor's batch round-trips exactly, and a batch a
// real actor could not have collected is refused with the step and the rule it broke.

#include "common/wire/experience_codec.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <functional>
#include <string>

#include "worker/rules/experience_actor.h"

namespace taxirl {
namespace {

using ::testing::HasSubstr;

TrainOptions Small(Game game) {
  TrainOptions options;
  options.algorithm = Algorithm::kImpala;
  options.game.game = game;
  options.game.time_limit = 25;  // truncations inside the batch
  options.hidden = {8};
  options.actor_envs = 3;
  options.unroll = 30;
  return options;
}

wire::ExperiencePush RealPush(const TrainOptions& options, ExperienceBatch* batch) {
  ExperienceActor actor(options, 4);
  ActorCriticNet net(options.network_shape(), 1);
  net.Initialize(1);
  *actor.weights_buffer() = net.parameters();
  actor.Collect(batch);
  wire::ExperiencePush push;
  EncodeExperience(*batch, &push);
  return push;
}

TEST(ExperienceCodecTest, ARealActorsBatchRoundTripsExactly) {
  for (Game game : {Game::kClassic, Game::kThreePassengers}) {
    const TrainOptions options = Small(game);
    ExperienceBatch sent, received;
    const wire::ExperiencePush push = RealPush(options, &sent);
    wire::ExperiencePush parsed;
    ASSERT_TRUE(parsed.ParseFromString(push.SerializeAsString()));
    const Status status = DecodeExperience(parsed, options, &received);
    ASSERT_TRUE(status.ok()) << status.message();
    EXPECT_EQ(received.states, sent.states);
    EXPECT_EQ(received.actions, sent.actions);
    EXPECT_EQ(received.rewards, sent.rewards);
    EXPECT_EQ(received.ends, sent.ends);
    EXPECT_EQ(received.behaviour_log_probs, sent.behaviour_log_probs);
    for (size_t i = 0; i < sent.ends.size(); ++i) {
      if (sent.ends[i] != SegmentStepEnd::kTerminal) {
        EXPECT_EQ(received.next_states[i], sent.next_states[i]) << "step " << i;
      }
    }
    EXPECT_EQ(received.episodes_finished, sent.episodes_finished);
    EXPECT_EQ(received.episode_return_sum, sent.episode_return_sum);
  }
}

// Each forgery of a real push, and the words its refusal must hold.
TEST(ExperienceCodecTest, ForgedBatchesAreRefusedNamingTheRuleTheyBreak) {
  const TrainOptions options = Small(Game::kClassic);
  ExperienceBatch batch;
  const wire::ExperiencePush real = RealPush(options, &batch);
  int illegal_step = -1, continuing_step = -1;
  for (size_t i = 0; i < batch.states.size(); ++i) {
    const ActionMask mask = PolicyMask(batch.states[i], Masking::kOn);
    if (illegal_step < 0 && mask.count() < kNumActions) illegal_step = static_cast<int>(i);
    if (continuing_step < 0 && batch.ends[i] == SegmentStepEnd::kContinues && i % 30 != 29) {
      continuing_step = static_cast<int>(i);
    }
  }
  ASSERT_GE(illegal_step, 0);
  ASSERT_GE(continuing_step, 0);
  struct Forgery {
    std::string name;
    std::function<void(wire::ExperiencePush*)> forge;
    std::string refusal;
  };
  const std::vector<Forgery> forgeries = {
      {"wrong length", [](wire::ExperiencePush* p) { p->mutable_rewards()->RemoveLast(); },
       "values in every per-step field"},
      {"wrong batch size", [](wire::ExperiencePush* p) { p->set_steps(31); }, "segments of 30"},
      {"action outside the mask",
       [&](wire::ExperiencePush* p) {
         const ActionMask mask = PolicyMask(batch.states[illegal_step], Masking::kOn);
         int action = 0;
         while (mask.allows(action)) ++action;
         (*p->mutable_actions())[illegal_step] = static_cast<char>(action);
       },
       "is not allowed in state"},
      {"reward of 1e30", [&](wire::ExperiencePush* p) { p->set_rewards(continuing_step, 1e30f); },
       "no outcome of action"},
      {"impossible next state",
       [&](wire::ExperiencePush* p) {
         p->set_states(continuing_step + 1, (p->states(continuing_step + 1) + 250) % 500);
       },
       "no outcome of action"},
      {"state outside the game", [](wire::ExperiencePush* p) { p->set_states(0, 500); },
       "is not one of the game's 500"},
      {"positive log-probability",
       [](wire::ExperiencePush* p) { p->set_behaviour_log_probs(2, 0.5f); }, "finite and <= 0"},
      {"NaN log-probability",
       [](wire::ExperiencePush* p) { p->set_behaviour_log_probs(3, std::nanf("")); },
       "finite and <= 0"},
      {"episodes miscounted",
       [](wire::ExperiencePush* p) {
         p->mutable_counters()->set_episodes(p->counters().episodes() + 5);
       },
       "episodes (the steps that end them)"},
      {"unknown ending", [](wire::ExperiencePush* p) { (*p->mutable_ends())[4] = 7; },
       "is not 0, 1 or 2"},
  };
  for (const Forgery& forgery : forgeries) {
    SCOPED_TRACE(forgery.name);
    wire::ExperiencePush push = real;
    forgery.forge(&push);
    ExperienceBatch out;
    const Status status = DecodeExperience(push, options, &out);
    ASSERT_FALSE(status.ok());
    EXPECT_THAT(status.message(), HasSubstr(forgery.refusal));
  }
}

}  // namespace
}  // namespace taxirl
