// The frame limit derived from the network: a small multiple of a
// real push, never below what a real push of any encoding needs, and a network whose push
// cannot be one message refused with a message that says what to change.
#include "common/wire/frame_limits.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <string>

#include "common/base/random.h"
#include "common/training/train_options.h"
#include "common/wire/wire_codec.h"

namespace taxirl {
namespace {

using ::testing::HasSubstr;

// A push as a worker sends it: a gradient with every entry non-zero, real counters, an id
// like the default one (host-pid-counter).
int64_t RealPushBytes(const NetworkShape& shape, GradientEncoding encoding) {
  Rng rng(7);
  Eigen::VectorXf gradient(shape.num_parameters());
  for (float& g : gradient) g = static_cast<float>(rng.UniformDouble() - 0.5);
  wire::Envelope envelope;
  wire::GradientPush* push = envelope.mutable_gradient_push();
  push->set_worker_id("build-host-12345-0");
  push->set_version(123456);
  push->set_held_version(123457);
  push->set_want_weights(true);
  EncodeGradient(shape, gradient, encoding, push);
  push->mutable_counters()->set_env_steps(16 * 20);
  push->mutable_counters()->set_episodes(3);
  push->mutable_counters()->set_sum_of_returns(-12.0);
  return static_cast<int64_t>(EncodeEnvelope(&envelope).size());
}

TEST(FrameLimits, TheLimitIsAFewRealPushesOfTheDefaultNetwork) {
  for (Game game : {Game::kClassic, Game::kThreePassengers}) {
    TrainOptions options;
    options.game.game = game;
    const NetworkShape shape = options.network_shape();
    const int64_t real = RealPushBytes(shape, GradientEncoding::kDense);
    EXPECT_GE(LargestPushBytes(shape), real);
    EXPECT_GE(LargestPushBytes(shape), RealPushBytes(shape, GradientEncoding::kSparseWhenSmaller));
    auto limit = FrameLimitBytes(shape);
    ASSERT_TRUE(limit.ok()) << limit.status().message();
    // kFrameLimitFactor real pushes, give or take the worker id and varints.
    EXPECT_GE(*limit, kFrameLimitFactor * real);
    EXPECT_LE(*limit, kFrameLimitFactor * real + 4 * 1024) << shape.Describe();
    // Far below the transport's default of 64 MiB (~2,400 real messages).
    EXPECT_LT(*limit, 8 << 20) << shape.Describe();
  }
}

TEST(FrameLimits, ATinyNetworkStillTakesEveryControlMessage) {
  TrainOptions options;
  options.game.game = Game::kClassic;
  options.encoding = Encoding::kFeatures;
  options.hidden = {1};
  auto limit = FrameLimitBytes(options.network_shape());
  ASSERT_TRUE(limit.ok());
  EXPECT_EQ(*limit, kMinFrameLimitBytes);
}

// Every gradient of --hidden 4096,4096 would exceed the frame limit and be dropped.
TEST(FrameLimits, ANetworkTooLargeForOneMessageIsRefusedWithWhatToChange) {
  TrainOptions options;
  options.game.game = Game::kClassic;
  options.hidden = {4096, 4096};
  auto limit = FrameLimitBytes(options.network_shape());
  ASSERT_FALSE(limit.ok());
  EXPECT_EQ(limit.status().code(), Status::Code::kInvalidArgument);
  EXPECT_THAT(limit.status().message(), HasSubstr("network too large for one message: "));
  EXPECT_THAT(limit.status().message(), HasSubstr("required <= " + std::to_string(kMaxFrameBytes)));
  EXPECT_THAT(limit.status().message(), HasSubstr("use a smaller --hidden"));
  // The size said is the real one: 4 bytes a parameter and a little more.
  const int64_t parameters = options.network_shape().num_parameters();
  EXPECT_THAT(limit.status().message(),
              HasSubstr(std::to_string(LargestPushBytes(options.network_shape()))));
  EXPECT_GT(LargestPushBytes(options.network_shape()), 4 * parameters);
}

}  // namespace
}  // namespace taxirl
