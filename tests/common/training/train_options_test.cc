// TrainOptions::Validate bounds every size from above as well as from below: a size just
// past its bound is refused with a message that names it, and so is a product of sizes
// that would not fit the network's columns or its work space.

#include "common/training/train_options.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <functional>
#include <ostream>
#include <string>

namespace taxirl {
namespace {

using ::testing::HasSubstr;

struct PastTheBound {
  std::string name;
  std::function<void(TrainOptions*)> change;
  std::string message;  // a part of the refusal
};

// Test names and failure messages show the case by its name.
void PrintTo(const PastTheBound& size, std::ostream* out) { *out << size.name; }

class SizePastItsBoundTest : public ::testing::TestWithParam<PastTheBound> {};

TEST_P(SizePastItsBoundTest, IsRefusedByName) {
  TrainOptions options;
  ASSERT_TRUE(options.Validate().ok());
  GetParam().change(&options);
  const Status status = options.Validate();
  ASSERT_FALSE(status.ok());
  EXPECT_EQ(status.code(), Status::Code::kInvalidArgument);
  EXPECT_THAT(status.message(), HasSubstr(GetParam().message));
}

INSTANTIATE_TEST_SUITE_P(
    EverySize, SizePastItsBoundTest,
    ::testing::Values(
        PastTheBound{"TMax", [](TrainOptions* o) { o->t_max = kMaxTMax + 1; },
                     "t-max: required in [1, 100000], got 100001"},
        PastTheBound{"A2cEnvs", [](TrainOptions* o) { o->a2c_envs = kMaxA2cEnvs + 1; },
                     "a2c-envs: required in [1, 4096], got 4097"},
        PastTheBound{"A2cSteps", [](TrainOptions* o) { o->a2c_steps = kMaxA2cSteps + 1; },
                     "a2c-steps: required in [1, 100000], got 100001"},
        PastTheBound{"VpgEpisodes", [](TrainOptions* o) { o->vpg_episodes = kMaxVpgEpisodes + 1; },
                     "vpg-episodes: required in [1, 4096], got 4097"},
        PastTheBound{"ActorEnvs", [](TrainOptions* o) { o->actor_envs = kMaxActorEnvs + 1; },
                     "actor-envs: required in [1, 1024], got 1025"},
        PastTheBound{"Unroll", [](TrainOptions* o) { o->unroll = kMaxUnroll + 1; },
                     "unroll: required in [1, 1000], got 1001"},
        PastTheBound{"EvalInterval",
                     [](TrainOptions* o) { o->eval_interval = kMaxEvalInterval + 1; },
                     "eval-interval: required in [1, 1000000000], got 1000000001"},
        PastTheBound{"MaxStaleness", [](TrainOptions* o) { o->max_staleness = kMaxStaleness + 1; },
                     "max-staleness: required in [0, 1000000], got 1000001"},
        PastTheBound{"RolloutsPerPush",
                     [](TrainOptions* o) { o->rollouts_per_push = kMaxRolloutsPerPush + 1; },
                     "rollouts-per-push: required in [1, 1024], got 1025"},
        PastTheBound{"HiddenWidth", [](TrainOptions* o) { o->hidden = {kMaxHiddenWidth + 1}; },
                     "hidden widths in [1, 4096], got 4097"},
        PastTheBound{"HiddenLayers",
                     [](TrainOptions* o) { o->hidden.assign(kMaxHiddenLayers + 1, 16); },
                     "1 to 8 hidden layers, got 9"},
        PastTheBound{"A2cColumns",
                     [](TrainOptions* o) {
                       o->algorithm = Algorithm::kA2c;
                       o->a2c_envs = kMaxA2cEnvs;
                       o->a2c_steps = 1000;
                     },
                     "a2c-envs 4096 x a2c-steps 1000: required at most 1048576 network columns, "
                     "got 4100097"},
        PastTheBound{"VpgColumns",
                     [](TrainOptions* o) {
                       o->algorithm = Algorithm::kVpg;
                       o->vpg_episodes = kMaxVpgEpisodes;
                       o->game.time_limit = 2'000'000'000;
                     },
                     "vpg-episodes 4096 x time-limit 2000000000: required at most 1048576 "
                     "network columns, got 8192000000000"},
        PastTheBound{"ImpalaColumns",
                     [](TrainOptions* o) {
                       o->algorithm = Algorithm::kImpala;
                       o->actor_envs = kMaxActorEnvs;
                       o->unroll = kMaxUnroll;
                     },
                     "actor-envs 1024 x unroll 1000: required at most 1048576 network columns, "
                     "got 2048000"},
        PastTheBound{"WorkSpace",
                     [](TrainOptions* o) {
                       o->t_max = kMaxTMax;
                       o->hidden = {kMaxHiddenWidth, kMaxHiddenWidth};
                     },
                     "t-max 100000 with hidden [4096,4096]: required a network work space of "
                     "at most 1024 MiB"}),
    [](const ::testing::TestParamInfo<PastTheBound>& info) { return info.param.name; });

TEST(TrainOptionsTest, EachSizeAtItsBoundIsAccepted) {
  TrainOptions options;
  options.t_max = kMaxTMax;
  options.a2c_envs = kMaxA2cEnvs;
  options.a2c_steps = kMaxA2cSteps;  // only the running algorithm's product is bounded
  options.vpg_episodes = kMaxVpgEpisodes;
  options.actor_envs = kMaxActorEnvs;
  options.unroll = kMaxUnroll;
  options.eval_interval = kMaxEvalInterval;
  options.max_staleness = kMaxStaleness;
  options.rollouts_per_push = kMaxRolloutsPerPush;
  const Status status = options.Validate();
  EXPECT_TRUE(status.ok()) << status.message();
}

TEST(TrainOptionsTest, NetworkColumnsAreTheRulesBatchInInt64) {
  TrainOptions options;
  options.t_max = 20;
  EXPECT_EQ(options.network_columns(), 22);
  options.algorithm = Algorithm::kA2c;
  options.a2c_envs = 16;
  options.a2c_steps = 5;
  EXPECT_EQ(options.network_columns(), 97);
  options.algorithm = Algorithm::kVpg;
  options.vpg_episodes = 4;
  options.game.time_limit = 200;
  EXPECT_EQ(options.network_columns(), 800);
  options.algorithm = Algorithm::kImpala;
  options.actor_envs = 16;
  options.unroll = 20;
  EXPECT_EQ(options.network_columns(), 640);
  EXPECT_EQ(ActorCriticColumns(100'000'000, 2'000'000'000), 200'000'000'100'000'001);
}

}  // namespace
}  // namespace taxirl
