// The wire codec: round trips, and every check on receipt (SPEC 6: sizes, shapes,
// finiteness, protocol version).

#include "common/wire/wire_codec.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "common/base/random.h"

namespace taxirl {
namespace {

NetworkShape OneHotShape() {
  NetworkShape shape;
  shape.game = Game::kClassic;
  shape.encoding = Encoding::kOneHot;
  shape.hidden = {16, 8};
  return shape;
}

Eigen::VectorXf RandomVector(int64_t n, uint64_t seed) {
  Rng rng(seed);
  Eigen::VectorXf v(n);
  for (int64_t i = 0; i < n; ++i) v[i] = static_cast<float>(rng.UniformDouble() - 0.5);
  return v;
}

// A gradient as a rollout through `states` leaves it: only their first-layer columns set.
Eigen::VectorXf RolloutLikeGradient(const NetworkShape& shape, const std::vector<int>& states) {
  Eigen::VectorXf g = RandomVector(shape.num_parameters(), 7);
  const int width = shape.hidden.front();
  const int64_t offset = shape.weight_offset(0);
  g.segment(offset, int64_t{width} * shape.input_width()).setZero();
  for (int s : states) {
    g.segment(offset + int64_t{s} * width, width) = RandomVector(width, 100 + s);
  }
  return g;
}

TEST(WireCodec, EnvelopeRoundTripStampsProtocolVersion) {
  wire::Envelope out;
  out.mutable_heartbeat()->set_worker_id("w1");
  const std::string frame = EncodeEnvelope(&out);
  wire::Envelope in;
  ASSERT_TRUE(DecodeEnvelope(frame, &in).ok());
  EXPECT_EQ(in.protocol_version(), kProtocolVersion);
  EXPECT_EQ(in.heartbeat().worker_id(), "w1");
}

TEST(WireCodec, EmptyFrameIsCorruption) {
  wire::Envelope in;
  Status status = DecodeEnvelope("", &in);
  EXPECT_EQ(status.code(), Status::Code::kCorruption);
  EXPECT_NE(status.message().find("empty"), std::string::npos);
}

TEST(WireCodec, RandomBytesAreRejectedNeverCrash) {
  Rng rng(3);
  wire::Envelope in;
  int rejected = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    std::string bytes(1 + rng.UniformInt(300), '\0');
    for (char& c : bytes) c = static_cast<char>(rng.UniformInt(256));
    if (!DecodeEnvelope(bytes, &in).ok()) ++rejected;
  }
  // Nearly all random strings fail to parse or carry a wrong version; none may crash.
  EXPECT_GT(rejected, 1990);
}

TEST(WireCodec, OtherProtocolVersionIsFailedPrecondition) {
  wire::Envelope out;
  out.mutable_stats_request();
  out.set_protocol_version(kProtocolVersion + 1);
  std::string frame;
  out.SerializeToString(&frame);
  wire::Envelope in;
  Status status = DecodeEnvelope(frame, &in);
  EXPECT_EQ(status.code(), Status::Code::kFailedPrecondition);
  EXPECT_NE(status.message().find("protocol version"), std::string::npos);
}

TEST(WireCodec, EnvelopeWithoutBodyIsCorruption) {
  wire::Envelope out;
  const std::string frame = EncodeEnvelope(&out);
  wire::Envelope in;
  EXPECT_EQ(DecodeEnvelope(frame, &in).code(), Status::Code::kCorruption);
}

TEST(WireCodec, GameRoundTripAndInvalidGameRejected) {
  GameConfig game;
  game.game = Game::kClassic;
  game.move_success_probability = 0.8;
  game.time_limit = 150;
  shared::GameConfig message;
  GameToProto(game, &message);
  auto back = GameFromProto(message);
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->game, Game::kClassic);
  EXPECT_DOUBLE_EQ(back->move_success_probability, 0.8);
  EXPECT_EQ(back->time_limit, 150);

  message.set_game(shared::GameConfig::GAME_UNSPECIFIED);
  EXPECT_FALSE(GameFromProto(message).ok());
  GameToProto(game, &message);
  message.set_time_limit(0);
  EXPECT_FALSE(GameFromProto(message).ok());
}

TEST(WireCodec, ShapeRoundTripAndMismatchesRejected) {
  const NetworkShape shape = OneHotShape();
  shared::NetworkShape message;
  ShapeToProto(shape, &message);
  auto back = ShapeFromProto(message, Game::kClassic);
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(*back, shape);

  // The same message read for the other game has the wrong input width.
  EXPECT_FALSE(ShapeFromProto(message, Game::kThreePassengers).ok());
  message.set_num_parameters(shape.num_parameters() + 1);
  auto wrong = ShapeFromProto(message, Game::kClassic);
  ASSERT_FALSE(wrong.ok());
  EXPECT_NE(wrong.status().message().find("parameters"), std::string::npos);
}

TEST(WireCodec, TrainOptionsRoundTrip) {
  TrainOptions options;
  options.algorithm = Algorithm::kVpg;
  options.t_max = 7;
  options.vpg_episodes = 3;
  options.vpg_baseline = Baseline::kNone;
  options.entropy_beta = 0.02;
  options.reward_scale = 0.1;
  options.masking = Masking::kOff;
  wire::TrainOptions message;
  TrainOptionsToWire(options, &message);
  TrainOptions back;
  ASSERT_TRUE(TrainOptionsFromWire(message, &back).ok());
  EXPECT_EQ(back.algorithm, Algorithm::kVpg);
  EXPECT_EQ(back.t_max, 7);
  EXPECT_EQ(back.vpg_episodes, 3);
  EXPECT_EQ(back.vpg_baseline, Baseline::kNone);
  EXPECT_DOUBLE_EQ(back.entropy_beta, 0.02);
  EXPECT_DOUBLE_EQ(back.reward_scale, 0.1);
  EXPECT_EQ(back.masking, Masking::kOff);

  message.set_algorithm("no-such-algorithm");
  EXPECT_FALSE(TrainOptionsFromWire(message, &back).ok());
  TrainOptionsToWire(options, &message);
  message.set_t_max(0);
  EXPECT_FALSE(TrainOptionsFromWire(message, &back).ok());
}

// A peer's sizes are held to the same upper bounds as the command line's: a worker refuses
// a rollout it could not allocate instead of asking for it.
TEST(WireCodec, TrainOptionsPastTheSizeBoundsAreRefusedByName) {
  const TrainOptions options;
  wire::TrainOptions message;
  TrainOptionsToWire(options, &message);
  message.set_t_max(2'000'000'000);
  TrainOptions back;
  Status status = TrainOptionsFromWire(message, &back);
  EXPECT_EQ(status.code(), Status::Code::kInvalidArgument);
  EXPECT_NE(status.message().find("t-max: required in [1, 100000], got 2000000000"),
            std::string::npos)
      << status.message();

  TrainOptionsToWire(options, &message);
  message.set_rollouts_per_push(-1);
  status = TrainOptionsFromWire(message, &back);
  EXPECT_NE(status.message().find("rollouts-per-push"), std::string::npos) << status.message();
}

TEST(WireCodec, WeightsRoundTripBitForBit) {
  const Eigen::VectorXf weights = RandomVector(1234, 1);
  wire::WeightsReply message;
  EncodeWeights(weights, 42, &message);
  Eigen::VectorXf back;
  ASSERT_TRUE(DecodeWeights(message, weights.size(), &back).ok());
  EXPECT_EQ(message.version(), 42u);
  EXPECT_EQ(back, weights);
}

TEST(WireCodec, WeightsOfWrongSizeOrNotFiniteRejected) {
  Eigen::VectorXf weights = RandomVector(100, 1);
  wire::WeightsReply message;
  EncodeWeights(weights, 1, &message);
  Eigen::VectorXf back;
  Status status = DecodeWeights(message, 101, &back);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("wanted 101 weights, got 100"), std::string::npos);
  weights[17] = std::numeric_limits<float>::infinity();
  EncodeWeights(weights, 1, &message);
  EXPECT_FALSE(DecodeWeights(message, 100, &back).ok());
}

TEST(WireCodec, DenseGradientRoundTrip) {
  const NetworkShape shape = OneHotShape();
  const Eigen::VectorXf gradient = RandomVector(shape.num_parameters(), 2);
  wire::GradientPush push;
  EncodeGradient(shape, gradient, GradientEncoding::kDense, &push);
  EXPECT_FALSE(push.has_sparse());
  Eigen::VectorXf back;
  ASSERT_TRUE(DecodeGradient(shape, push, &back).ok());
  EXPECT_EQ(back, gradient);
}

TEST(WireCodec, SparseGradientRoundTripIsExactAndSmaller) {
  const NetworkShape shape = OneHotShape();
  const Eigen::VectorXf gradient = RolloutLikeGradient(shape, {3, 17, 250, 499});
  wire::GradientPush dense, sparse;
  EncodeGradient(shape, gradient, GradientEncoding::kDense, &dense);
  EncodeGradient(shape, gradient, GradientEncoding::kSparseWhenSmaller, &sparse);
  ASSERT_TRUE(sparse.has_sparse());
  EXPECT_EQ(sparse.sparse().rows_size(), 4);
  EXPECT_LT(sparse.ByteSizeLong() * 4, dense.ByteSizeLong());
  Eigen::VectorXf back;
  ASSERT_TRUE(DecodeGradient(shape, sparse, &back).ok());
  EXPECT_EQ(back, gradient);
}

TEST(WireCodec, SparseIsNotUsedWhenItWouldBeLarger) {
  NetworkShape shape = OneHotShape();
  shape.encoding = Encoding::kFeatures;  // every input column is touched
  const Eigen::VectorXf gradient = RandomVector(shape.num_parameters(), 4);
  wire::GradientPush push;
  EncodeGradient(shape, gradient, GradientEncoding::kSparseWhenSmaller, &push);
  EXPECT_FALSE(push.has_sparse());
}

TEST(WireCodec, WrongSizeGradientRejectedWithSizes) {
  const NetworkShape shape = OneHotShape();
  wire::GradientPush push;
  EncodeGradient(shape, RandomVector(shape.num_parameters() - 1, 5), GradientEncoding::kDense,
                 &push);
  Eigen::VectorXf back;
  Status status = DecodeGradient(shape, push, &back);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find(std::to_string(shape.num_parameters())), std::string::npos);
  EXPECT_NE(status.message().find(std::to_string(shape.num_parameters() - 1)), std::string::npos);
}

TEST(WireCodec, NonFiniteGradientRejected) {
  const NetworkShape shape = OneHotShape();
  for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                    -std::numeric_limits<float>::infinity()}) {
    Eigen::VectorXf gradient = RandomVector(shape.num_parameters(), 6);
    gradient[shape.num_parameters() - 1] = bad;
    wire::GradientPush push;
    EncodeGradient(shape, gradient, GradientEncoding::kDense, &push);
    Eigen::VectorXf back;
    EXPECT_FALSE(DecodeGradient(shape, push, &back).ok()) << bad;
  }
  // And inside the sparse rows.
  Eigen::VectorXf gradient = RolloutLikeGradient(shape, {5});
  gradient[shape.weight_offset(0) + 5 * shape.hidden.front() + 2] = NAN;
  wire::GradientPush push;
  EncodeGradient(shape, gradient, GradientEncoding::kSparseWhenSmaller, &push);
  ASSERT_TRUE(push.has_sparse());
  Eigen::VectorXf back;
  EXPECT_FALSE(DecodeGradient(shape, push, &back).ok());
}

// The finiteness check reads exponent bits: every non-finite pattern at every position is
// refused, and the extremes of the finite floats are not.
TEST(WireCodec, FinitenessIsDecidedByEveryValuesBits) {
  const NetworkShape shape = OneHotShape();
  const float negative_nan = -std::numeric_limits<float>::quiet_NaN();
  const float signalling_nan = std::numeric_limits<float>::signaling_NaN();
  for (int64_t position : {int64_t{0}, int64_t{1}, int64_t{17}, shape.num_parameters() / 2,
                           shape.num_parameters() - 2}) {
    for (float bad : {negative_nan, signalling_nan}) {
      Eigen::VectorXf gradient = RandomVector(shape.num_parameters(), 7);
      gradient[position] = bad;
      wire::GradientPush push;
      EncodeGradient(shape, gradient, GradientEncoding::kDense, &push);
      Eigen::VectorXf back;
      EXPECT_FALSE(DecodeGradient(shape, push, &back).ok()) << position;
    }
  }
  Eigen::VectorXf gradient = RandomVector(shape.num_parameters(), 8);
  gradient[0] = std::numeric_limits<float>::max();
  gradient[1] = std::numeric_limits<float>::lowest();
  gradient[2] = std::numeric_limits<float>::denorm_min();
  gradient[3] = -0.0f;
  wire::GradientPush push;
  EncodeGradient(shape, gradient, GradientEncoding::kDense, &push);
  Eigen::VectorXf back;
  ASSERT_TRUE(DecodeGradient(shape, push, &back).ok());
  EXPECT_EQ(back[0], std::numeric_limits<float>::max());
  EXPECT_EQ(back[2], std::numeric_limits<float>::denorm_min());
}

TEST(WireCodec, MalformedSparseRowsRejected) {
  const NetworkShape shape = OneHotShape();
  const Eigen::VectorXf gradient = RolloutLikeGradient(shape, {1, 2});
  wire::GradientPush good;
  EncodeGradient(shape, gradient, GradientEncoding::kSparseWhenSmaller, &good);
  ASSERT_TRUE(good.has_sparse());
  Eigen::VectorXf back;

  wire::GradientPush push = good;
  push.mutable_sparse()->set_rows(1, 1);  // not ascending
  EXPECT_FALSE(DecodeGradient(shape, push, &back).ok());
  push = good;
  push.mutable_sparse()->set_rows(1, shape.input_width());  // out of range
  EXPECT_FALSE(DecodeGradient(shape, push, &back).ok());
  push = good;
  push.mutable_sparse()->add_values(0.0f);  // values do not match the rows
  EXPECT_FALSE(DecodeGradient(shape, push, &back).ok());
  push = good;
  push.mutable_sparse()->set_row_width(shape.hidden.front() + 1);  // another layout
  EXPECT_FALSE(DecodeGradient(shape, push, &back).ok());
  push = good;
  push.mutable_dense()->RemoveLast();
  EXPECT_FALSE(DecodeGradient(shape, push, &back).ok());
}

TEST(WireCodec, CountersChecked) {
  wire::RolloutCounters counters;
  counters.set_env_steps(20);
  counters.set_episodes(1);
  counters.set_sum_of_returns(-3.0);
  EXPECT_TRUE(CheckCounters(counters).ok());
  counters.set_env_steps(-1);
  EXPECT_FALSE(CheckCounters(counters).ok());
  counters.set_env_steps(20);
  counters.set_sum_of_returns(NAN);
  EXPECT_FALSE(CheckCounters(counters).ok());
}

TEST(WireCodec, ErrorEnvelopeCarriesCodeAndSupportedVersion) {
  wire::Envelope in;
  ASSERT_TRUE(DecodeEnvelope(EncodeError(wire::Error::ERROR_MALFORMED, "why"), &in).ok());
  ASSERT_TRUE(in.has_error());
  EXPECT_EQ(in.error().code(), wire::Error::ERROR_MALFORMED);
  EXPECT_EQ(in.error().message(), "why");
  EXPECT_EQ(in.error().supported_protocol_version(), kProtocolVersion);
}

}  // namespace
}  // namespace taxirl
