#include "common/files/checkpoint.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "common/base/crc32c.h"
#include "common/net/actor_critic_net.h"
#include "common/net/optimizer.h"
#include "common/training/train_options.h"
#include "learner/tabular/exact_score.h"
#include "learner/training/parameter_server.h"
#include "proto/checkpoint.pb.h"
#include "tests/testing/files.h"

namespace taxirl {
namespace {

using ::testing::HasSubstr;

using testutil::ReadFile;

void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(out.good()) << path;
}

// A small but complete checkpoint: an initialised network, Adam state after real steps,
// counters, two random streams and an options map.
Checkpoint SmallCheckpoint(Game game = Game::kClassic, std::vector<int> hidden = {8}) {
  Checkpoint checkpoint;
  checkpoint.algorithm = Algorithm::kA2c;
  checkpoint.game.game = game;
  checkpoint.game.move_success_probability = 0.8;
  checkpoint.game.rewards.step = -1.5;
  checkpoint.game.time_limit = 150;
  checkpoint.gamma = 0.95;
  checkpoint.seed = 0xDEADBEEFCAFEF00DULL;  // > 2^63: the full uint64 range survives
  checkpoint.masking = Masking::kOff;
  checkpoint.options = {{"algo", "a2c"}, {"hidden", "[8]"}, {"learning-rate", "0.0007"}};
  checkpoint.shape.game = game;
  checkpoint.shape.encoding = Encoding::kFeatures;
  checkpoint.shape.hidden = std::move(hidden);
  checkpoint.shape.activation = Activation::kTanh;

  ActorCriticNet net(checkpoint.shape, 1);
  net.Initialize(42);
  checkpoint.weights = net.parameters();
  // Values a decimal or lossy encoding would change.
  checkpoint.weights[0] = -0.0f;
  checkpoint.weights[1] = std::numeric_limits<float>::denorm_min();
  checkpoint.weights[2] = std::nextafter(1.0f, 2.0f);

  OptimizerOptions adam;
  adam.kind = OptimizerKind::kAdam;
  Optimizer optimizer(adam, net.num_parameters());
  Eigen::VectorXf parameters = checkpoint.weights;
  Rng rng(7);
  for (int step = 0; step < 3; ++step) {
    Eigen::VectorXf gradient(net.num_parameters());
    for (Eigen::Index i = 0; i < gradient.size(); ++i) {
      gradient[i] = static_cast<float>(rng.UniformDouble() - 0.5);
    }
    optimizer.Step(1e-3f, gradient, &parameters);
  }
  checkpoint.optimizer.kind = OptimizerKind::kAdam;
  checkpoint.optimizer.steps = optimizer.steps();
  checkpoint.optimizer.state = optimizer.state();
  checkpoint.weight_version = 1234567;
  checkpoint.counters = {.env_steps = 987654321,
                         .episodes = 4321,
                         .updates = 1234567,
                         .rejected_stale = 17,
                         .rejected_invalid = 3,
                         .episode_return_sum = -1234.5,
                         .seconds = 12.345};
  Rng learner(11), worker(12);
  worker.Next();
  checkpoint.rng_states = {{"learner", learner.state()}, {"worker-0", worker.state()}};
  return checkpoint;
}

void ExpectSameCheckpoint(const Checkpoint& a, const Checkpoint& b) {
  EXPECT_EQ(a.algorithm, b.algorithm);
  EXPECT_EQ(a.game.game, b.game.game);
  EXPECT_EQ(a.game.move_success_probability, b.game.move_success_probability);
  EXPECT_EQ(a.game.rewards.step, b.game.rewards.step);
  EXPECT_EQ(a.game.rewards.delivery, b.game.rewards.delivery);
  EXPECT_EQ(a.game.rewards.illegal, b.game.rewards.illegal);
  EXPECT_EQ(a.game.time_limit, b.game.time_limit);
  EXPECT_EQ(a.gamma, b.gamma);
  EXPECT_EQ(a.seed, b.seed);
  EXPECT_EQ(a.masking, b.masking);
  EXPECT_EQ(a.options, b.options);
  EXPECT_EQ(a.shape, b.shape);
  ASSERT_EQ(a.weights.size(), b.weights.size());
  EXPECT_EQ(std::memcmp(a.weights.data(), b.weights.data(), sizeof(float) * a.weights.size()), 0)
      << "weights differ in their bits";
  EXPECT_EQ(a.optimizer.kind, b.optimizer.kind);
  EXPECT_EQ(a.optimizer.steps, b.optimizer.steps);
  ASSERT_EQ(a.optimizer.state.size(), b.optimizer.state.size());
  for (size_t i = 0; i < a.optimizer.state.size(); ++i) {
    ASSERT_EQ(a.optimizer.state[i].size(), b.optimizer.state[i].size());
    EXPECT_EQ(std::memcmp(a.optimizer.state[i].data(), b.optimizer.state[i].data(),
                          sizeof(float) * a.optimizer.state[i].size()),
              0)
        << "optimizer vector " << i << " differs in its bits";
  }
  EXPECT_EQ(a.weight_version, b.weight_version);
  EXPECT_EQ(a.counters, b.counters);
  EXPECT_EQ(a.rng_states, b.rng_states);
}

// Rewrites a valid file's payload through the message, with a correct header: for files
// that are well-formed but say something wrong.
std::string Reframe(const std::string& bytes,
                    const std::function<void(checkpoint::Checkpoint*)>& edit) {
  checkpoint::Checkpoint message;
  EXPECT_TRUE(message.ParseFromArray(bytes.data() + kCheckpointHeaderSize,
                                     static_cast<int>(bytes.size() - kCheckpointHeaderSize)));
  edit(&message);
  std::string payload = message.SerializeAsString();
  std::string framed = bytes.substr(0, kCheckpointHeaderSize) + payload;
  const uint32_t crc = Crc32c(payload);
  const uint64_t length = payload.size();
  for (int i = 0; i < 4; ++i) framed[12 + i] = static_cast<char>((crc >> (8 * i)) & 0xFF);
  for (int i = 0; i < 8; ++i) framed[16 + i] = static_cast<char>((length >> (8 * i)) & 0xFF);
  return framed;
}

class CheckpointTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (std::filesystem::temp_directory_path() / "checkpoint_test.XXXXXX");
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    folder_ = pattern;
  }
  void TearDown() override {
    std::filesystem::permissions(folder_, std::filesystem::perms::owner_all);
    std::filesystem::remove_all(folder_);
  }
  std::string Path(const std::string& name) const { return (folder_ / name).string(); }
  std::vector<std::string> FolderEntries() const {
    std::vector<std::string> names;
    for (const auto& entry : std::filesystem::directory_iterator(folder_)) {
      names.push_back(entry.path().filename().string());
    }
    std::sort(names.begin(), names.end());
    return names;
  }

  std::filesystem::path folder_;
};

TEST_F(CheckpointTest, RoundTripReproducesEveryFieldBitForBit) {
  const Checkpoint saved = SmallCheckpoint();
  const std::string path = Path("run.ckpt");
  ASSERT_TRUE(SaveCheckpoint(saved, path).ok());
  Result<Checkpoint> loaded = LoadCheckpoint(path);
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  ExpectSameCheckpoint(saved, *loaded);
  // Only the file itself is left: the temporary file was renamed.
  EXPECT_EQ(FolderEntries(), std::vector<std::string>{"run.ckpt"});
}

TEST_F(CheckpointTest, RoundTripOfThreePassengersWithRmsPropAndNoRngStates) {
  Checkpoint saved = SmallCheckpoint(Game::kThreePassengers, {16, 8});
  saved.shape.encoding = Encoding::kOneHot;
  saved.shape.activation = Activation::kRelu;
  ActorCriticNet net(saved.shape, 1);
  net.Initialize(3);
  saved.weights = net.parameters();
  saved.optimizer.kind = OptimizerKind::kRmsProp;
  saved.optimizer.state = {Eigen::VectorXf::Constant(net.num_parameters(), 0.25f)};
  saved.masking = Masking::kOn;
  saved.rng_states.clear();
  saved.options.clear();
  const std::string path = Path("three.ckpt");
  ASSERT_TRUE(SaveCheckpoint(saved, path).ok());
  Result<Checkpoint> loaded = LoadCheckpoint(path);
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  ExpectSameCheckpoint(saved, *loaded);
}

TEST_F(CheckpointTest, RoundTripGivesTheSameExactScores) {
  Checkpoint saved = SmallCheckpoint();
  saved.game = GameConfig{};
  saved.game.game = Game::kClassic;
  const std::string path = Path("score.ckpt");
  ASSERT_TRUE(SaveCheckpoint(saved, path).ok());
  Result<Checkpoint> loaded = LoadCheckpoint(path);
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();

  const ExactScorer scorer(saved.game, saved.gamma);
  auto scores = [&](const Checkpoint& checkpoint) {
    ActorCriticNet net(checkpoint.shape, 1);
    net.SetParameters(std::span<const float>(checkpoint.weights.data(), checkpoint.weights.size()));
    const NetworkPolicies policies = ComputePolicies(&net, checkpoint.masking);
    return std::pair(scorer.ScoreDeterministic(policies.greedy),
                     scorer.ScoreStochastic(policies.probabilities));
  };
  const auto [greedy_before, stochastic_before] = scores(saved);
  const auto [greedy_after, stochastic_after] = scores(*loaded);
  EXPECT_EQ(greedy_before.score, greedy_after.score);
  EXPECT_EQ(greedy_before.optimal_action_share, greedy_after.optimal_action_share);
  EXPECT_EQ(stochastic_before.score, stochastic_after.score);
}

TEST_F(CheckpointTest, SavingAgainReplacesTheFile) {
  const std::string path = Path("run.ckpt");
  Checkpoint first = SmallCheckpoint();
  ASSERT_TRUE(SaveCheckpoint(first, path).ok());
  Checkpoint second = first;
  second.weight_version = 99;
  second.counters.updates = 99;
  ASSERT_TRUE(SaveCheckpoint(second, path).ok());
  Result<Checkpoint> loaded = LoadCheckpoint(path);
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  EXPECT_EQ(loaded->weight_version, 99);
  EXPECT_EQ(FolderEntries(), std::vector<std::string>{"run.ckpt"});
}

TEST_F(CheckpointTest, MakeCheckpointTakesTheRunsConfigAndState) {
  TrainOptions options;
  options.algorithm = Algorithm::kVpg;
  options.game.game = Game::kClassic;
  options.game.move_success_probability = 0.8;
  options.gamma = 0.9;
  options.seed = 77;
  options.hidden = {16, 4};
  options.activation = Activation::kTanh;
  options.optimizer = OptimizerKind::kAdam;
  options.masking = Masking::kOff;
  const NetworkShape shape = options.network_shape();
  ActorCriticNet net(shape, 1);
  net.Initialize(5);
  Optimizer optimizer(options.optimizer_options(), net.num_parameters());
  Eigen::VectorXf parameters = net.parameters();
  optimizer.Step(1e-3f, Eigen::VectorXf::Constant(net.num_parameters(), 0.5f), &parameters);
  const CheckpointCounters counters{.env_steps = 10, .episodes = 2, .updates = 1};

  const Checkpoint checkpoint =
      MakeCheckpoint(options, parameters, optimizer.state(), optimizer.steps(), 1, counters,
                     {{"learner", Rng(9).state()}});
  EXPECT_EQ(checkpoint.algorithm, Algorithm::kVpg);
  EXPECT_EQ(checkpoint.game.game, Game::kClassic);
  EXPECT_EQ(checkpoint.game.move_success_probability, 0.8);
  EXPECT_EQ(checkpoint.gamma, 0.9);
  EXPECT_EQ(checkpoint.seed, 77u);
  EXPECT_EQ(checkpoint.masking, Masking::kOff);
  EXPECT_EQ(checkpoint.shape, shape);
  EXPECT_TRUE(checkpoint.weights == parameters);
  EXPECT_EQ(checkpoint.optimizer.kind, OptimizerKind::kAdam);
  EXPECT_EQ(checkpoint.optimizer.steps, 1);
  ASSERT_EQ(checkpoint.optimizer.state.size(), 2u);
  EXPECT_TRUE(checkpoint.optimizer.state[1] == optimizer.state()[1]);
  EXPECT_EQ(checkpoint.weight_version, 1);
  EXPECT_EQ(checkpoint.counters, counters);
  ASSERT_EQ(checkpoint.rng_states.size(), 1u);
  EXPECT_EQ(checkpoint.rng_states[0].state, Rng(9).state());
  // The options map holds the effective options under their command-line names.
  ASSERT_TRUE(checkpoint.options.contains("algo"));
  EXPECT_EQ(checkpoint.options.at("algo"), "vpg");
  EXPECT_EQ(checkpoint.options.at("game"), "classic");
  EXPECT_EQ(checkpoint.options.at("rainy"), "0.8");
  EXPECT_EQ(checkpoint.options.at("seed"), "77");
  EXPECT_EQ(checkpoint.options.at("optimizer"), "adam");
  EXPECT_THAT(checkpoint.options.at("hidden"), HasSubstr("16"));

  const std::string path = Path("made.ckpt");
  ASSERT_TRUE(SaveCheckpoint(checkpoint, path).ok());
  Result<Checkpoint> loaded = LoadCheckpoint(path);
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  ExpectSameCheckpoint(checkpoint, *loaded);
}

// Resuming: a parameter server restored from the file continues exactly where the saved
// one was, and the next update lands on the same bits.
TEST_F(CheckpointTest, ParameterServerResumesBitForBitFromACheckpoint) {
  TrainOptions options;
  options.game.game = Game::kClassic;
  options.hidden = {16};
  ParameterServer server(ParameterServerOptions::From(options));
  Rng rng(21);
  auto some_gradient = [&] {
    RolloutGradient update;
    update.gradient.resize(server.num_parameters());
    for (Eigen::Index i = 0; i < update.gradient.size(); ++i) {
      update.gradient[i] = static_cast<float>(rng.UniformDouble() - 0.5);
    }
    update.env_steps = 80;
    update.episodes_finished = 1;
    update.episode_return_sum = -200.0;
    return update;
  };
  for (int i = 0; i < 3; ++i)
    ASSERT_TRUE(server.Apply(some_gradient(), server.version()).accepted());

  ParameterServerState state = server.SaveState();
  const TrainingCounters& c = state.counters;
  const Checkpoint saved = MakeCheckpoint(options, state.weights, state.optimizer_state,
                                          state.optimizer_steps, state.version,
                                          {.env_steps = c.env_steps,
                                           .episodes = c.episodes,
                                           .updates = c.updates,
                                           .rejected_stale = c.rejected_stale,
                                           .rejected_invalid = c.rejected_invalid,
                                           .episode_return_sum = c.episode_return_sum,
                                           .seconds = 1.0});
  const std::string path = Path("server.ckpt");
  ASSERT_TRUE(SaveCheckpoint(saved, path).ok());
  Result<Checkpoint> loaded =
      LoadCheckpoint(path, {.game = options.game, .shape = options.network_shape()});
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();

  ParameterServer resumed(ParameterServerOptions::From(options));
  ParameterServerState restored;
  restored.weights = loaded->weights;
  restored.optimizer_state = loaded->optimizer.state;
  restored.optimizer_steps = loaded->optimizer.steps;
  restored.version = loaded->weight_version;
  restored.counters = {.env_steps = loaded->counters.env_steps,
                       .episodes = loaded->counters.episodes,
                       .episode_return_sum = loaded->counters.episode_return_sum,
                       .updates = loaded->counters.updates,
                       .rejected_stale = loaded->counters.rejected_stale,
                       .rejected_invalid = loaded->counters.rejected_invalid};
  ASSERT_TRUE(resumed.RestoreState(std::move(restored)).ok());
  EXPECT_EQ(resumed.version(), server.version());
  EXPECT_EQ(resumed.counters().env_steps, 240);

  const RolloutGradient next = some_gradient();
  ASSERT_TRUE(server.Apply(next, server.version()).accepted());
  ASSERT_TRUE(resumed.Apply(next, resumed.version()).accepted());
  Eigen::VectorXf original_weights, resumed_weights;
  EXPECT_EQ(server.CopyWeights(&original_weights), resumed.CopyWeights(&resumed_weights));
  ASSERT_EQ(original_weights.size(), resumed_weights.size());
  EXPECT_EQ(std::memcmp(original_weights.data(), resumed_weights.data(),
                        sizeof(float) * original_weights.size()),
            0);
}

TEST_F(CheckpointTest, MissingFileIsRejected) {
  const std::string path = Path("absent.ckpt");
  Result<Checkpoint> loaded = LoadCheckpoint(path);
  ASSERT_FALSE(loaded.ok());
  EXPECT_EQ(loaded.status().code(), Status::Code::kIoError);
  EXPECT_THAT(loaded.status().message(), HasSubstr(path));
  EXPECT_THAT(loaded.status().message(), HasSubstr("No such file"));
}

TEST_F(CheckpointTest, EveryTruncationIsRejected) {
  const std::string path = Path("run.ckpt");
  ASSERT_TRUE(SaveCheckpoint(SmallCheckpoint(), path).ok());
  const std::string bytes = ReadFile(path);
  ASSERT_GT(bytes.size(), kCheckpointHeaderSize + 100);
  // Every prefix: empty, inside the magic, inside the header, header only, inside the
  // payload, one byte short.
  for (size_t length = 0; length < bytes.size(); ++length) {
    Result<Checkpoint> parsed =
        ParseCheckpoint(std::span(bytes.data(), length), "prefix", CheckpointExpectations{});
    ASSERT_FALSE(parsed.ok()) << "a prefix of " << length << " bytes was accepted";
    EXPECT_EQ(parsed.status().code(), Status::Code::kCorruption) << length;
    EXPECT_THAT(parsed.status().message(), HasSubstr("truncated")) << length;
  }
  // And through a file, with the path in the message.
  for (size_t length :
       {size_t{0}, size_t{5}, kCheckpointHeaderSize, bytes.size() / 2, bytes.size() - 1}) {
    WriteBytes(path, bytes.substr(0, length));
    Result<Checkpoint> loaded = LoadCheckpoint(path);
    ASSERT_FALSE(loaded.ok()) << length;
    EXPECT_THAT(loaded.status().message(), HasSubstr(path));
    EXPECT_THAT(loaded.status().message(), HasSubstr("truncated"));
  }
}

TEST_F(CheckpointTest, TrailingBytesAreRejected) {
  const std::string path = Path("run.ckpt");
  ASSERT_TRUE(SaveCheckpoint(SmallCheckpoint(), path).ok());
  WriteBytes(path, ReadFile(path) + "x");
  Result<Checkpoint> loaded = LoadCheckpoint(path);
  ASSERT_FALSE(loaded.ok());
  EXPECT_THAT(loaded.status().message(), HasSubstr("1 unexpected bytes after"));
}

TEST_F(CheckpointTest, EveryBitFlipIsRejected) {
  const std::string path = Path("run.ckpt");
  ASSERT_TRUE(SaveCheckpoint(SmallCheckpoint(), path).ok());
  const std::string bytes = ReadFile(path);
  for (size_t position = 0; position < bytes.size(); ++position) {
    for (int bit = 0; bit < 8; ++bit) {
      std::string flipped = bytes;
      flipped[position] = static_cast<char>(flipped[position] ^ (1 << bit));
      Result<Checkpoint> parsed = ParseCheckpoint(flipped, "flipped", CheckpointExpectations{});
      ASSERT_FALSE(parsed.ok()) << "bit " << bit << " of byte " << position << " flipped";
      if (position >= kCheckpointHeaderSize) {
        EXPECT_THAT(parsed.status().message(), HasSubstr("checksum mismatch")) << position;
      }
    }
  }
  // Through a file: a flip in the middle of the weights.
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x10;
  WriteBytes(path, flipped);
  Result<Checkpoint> loaded = LoadCheckpoint(path);
  ASSERT_FALSE(loaded.ok());
  EXPECT_EQ(loaded.status().code(), Status::Code::kCorruption);
  EXPECT_THAT(loaded.status().message(), HasSubstr(path));
  EXPECT_THAT(loaded.status().message(), HasSubstr("checksum mismatch"));
}

TEST_F(CheckpointTest, WrongMagicIsRejected) {
  const std::string path = Path("other.bin");
  WriteBytes(path, std::string("PK\x03\x04 this is a zip file, not a checkpoint", 42));
  Result<Checkpoint> loaded = LoadCheckpoint(path);
  ASSERT_FALSE(loaded.ok());
  EXPECT_EQ(loaded.status().code(), Status::Code::kCorruption);
  EXPECT_THAT(loaded.status().message(), HasSubstr(path));
  EXPECT_THAT(loaded.status().message(), HasSubstr("not a taxirl checkpoint"));
  EXPECT_THAT(loaded.status().message(), HasSubstr("PK\\x03\\x04"));
}

TEST_F(CheckpointTest, AnotherFormatVersionIsRejected) {
  const std::string path = Path("run.ckpt");
  ASSERT_TRUE(SaveCheckpoint(SmallCheckpoint(), path).ok());
  std::string bytes = ReadFile(path);
  bytes[8] = 2;  // the version, little-endian
  WriteBytes(path, bytes);
  Result<Checkpoint> loaded = LoadCheckpoint(path);
  ASSERT_FALSE(loaded.ok());
  EXPECT_THAT(loaded.status().message(), HasSubstr(path));
  EXPECT_THAT(loaded.status().message(), HasSubstr("format version 2"));
  EXPECT_THAT(loaded.status().message(), HasSubstr("reads version 1"));
}

TEST_F(CheckpointTest, AnotherShapeIsRejectedWhenAShapeIsExpected) {
  const std::string path = Path("run.ckpt");
  const Checkpoint saved = SmallCheckpoint(Game::kClassic, {8});
  ASSERT_TRUE(SaveCheckpoint(saved, path).ok());
  NetworkShape expected = saved.shape;
  ASSERT_TRUE(LoadCheckpoint(path, {.shape = expected}).ok());
  expected.hidden = {16};
  Result<Checkpoint> loaded = LoadCheckpoint(path, {.shape = expected});
  ASSERT_FALSE(loaded.ok());
  EXPECT_EQ(loaded.status().code(), Status::Code::kInvalidArgument);
  EXPECT_THAT(loaded.status().message(), HasSubstr(path));
  EXPECT_THAT(loaded.status().message(), HasSubstr("another network shape"));
  EXPECT_THAT(loaded.status().message(), HasSubstr(saved.shape.Describe()));
  EXPECT_THAT(loaded.status().message(), HasSubstr(expected.Describe()));
  expected = saved.shape;
  expected.activation = Activation::kRelu;
  EXPECT_FALSE(LoadCheckpoint(path, {.shape = expected}).ok());
}

TEST_F(CheckpointTest, AnotherGameIsRejectedWhenAGameIsExpected) {
  const std::string path = Path("run.ckpt");
  const Checkpoint saved = SmallCheckpoint(Game::kClassic);
  ASSERT_TRUE(SaveCheckpoint(saved, path).ok());
  ASSERT_TRUE(LoadCheckpoint(path, {.game = saved.game}).ok());

  GameConfig three = saved.game;
  three.game = Game::kThreePassengers;
  Result<Checkpoint> loaded = LoadCheckpoint(path, {.game = three});
  ASSERT_FALSE(loaded.ok());
  EXPECT_THAT(loaded.status().message(), HasSubstr(path));
  EXPECT_THAT(loaded.status().message(), HasSubstr("another game"));
  EXPECT_THAT(loaded.status().message(), HasSubstr("game classic instead of three"));

  GameConfig other_reward = saved.game;
  other_reward.rewards.delivery = 30.0;
  loaded = LoadCheckpoint(path, {.game = other_reward});
  ASSERT_FALSE(loaded.ok());
  EXPECT_THAT(loaded.status().message(), HasSubstr("delivery reward 20 instead of 30"));

  GameConfig dry = saved.game;
  dry.move_success_probability = 1.0;
  loaded = LoadCheckpoint(path, {.game = dry});
  ASSERT_FALSE(loaded.ok());
  EXPECT_THAT(loaded.status().message(), HasSubstr("move success probability 0.8 instead of 1"));
}

TEST_F(CheckpointTest, NonFiniteWeightsAreRejectedOnLoadAndOnSave) {
  const std::string path = Path("run.ckpt");
  ASSERT_TRUE(SaveCheckpoint(SmallCheckpoint(), path).ok());
  const std::string good = ReadFile(path);
  for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                    -std::numeric_limits<float>::infinity()}) {
    WriteBytes(path, Reframe(good, [bad](checkpoint::Checkpoint* m) { m->set_weights(5, bad); }));
    Result<Checkpoint> loaded = LoadCheckpoint(path);
    ASSERT_FALSE(loaded.ok()) << bad;
    EXPECT_EQ(loaded.status().code(), Status::Code::kInvalidArgument);
    EXPECT_THAT(loaded.status().message(), HasSubstr(path));
    EXPECT_THAT(loaded.status().message(), HasSubstr("weights: required finite values"));
    EXPECT_THAT(loaded.status().message(), HasSubstr("at index 5"));
  }
  WriteBytes(path, Reframe(good, [](checkpoint::Checkpoint* m) {
               m->mutable_optimizer()->mutable_slots(1)->set_values(
                   0, std::numeric_limits<float>::quiet_NaN());
             }));
  Result<Checkpoint> loaded = LoadCheckpoint(path);
  ASSERT_FALSE(loaded.ok());
  EXPECT_THAT(loaded.status().message(), HasSubstr("optimizer state 'second_moment'"));

  Checkpoint nan = SmallCheckpoint();
  nan.weights[3] = std::numeric_limits<float>::quiet_NaN();
  const std::string fresh = Path("nan.ckpt");
  Status status = SaveCheckpoint(nan, fresh);
  ASSERT_FALSE(status.ok());
  EXPECT_EQ(status.code(), Status::Code::kInvalidArgument);
  EXPECT_THAT(status.message(), HasSubstr("NaN at index 3"));
  EXPECT_FALSE(std::filesystem::exists(fresh));
}

TEST_F(CheckpointTest, WeightsOfTheWrongSizeAreRejected) {
  const std::string path = Path("run.ckpt");
  const Checkpoint saved = SmallCheckpoint();
  ASSERT_TRUE(SaveCheckpoint(saved, path).ok());
  const std::string good = ReadFile(path);
  WriteBytes(path,
             Reframe(good, [](checkpoint::Checkpoint* m) { m->mutable_weights()->RemoveLast(); }));
  Result<Checkpoint> loaded = LoadCheckpoint(path);
  ASSERT_FALSE(loaded.ok());
  EXPECT_THAT(
      loaded.status().message(),
      HasSubstr("weights: required " + std::to_string(saved.weights.size()) + " floats for " +
                saved.shape.Describe() + ", got " + std::to_string(saved.weights.size() - 1)));

  WriteBytes(path, Reframe(good, [](checkpoint::Checkpoint* m) {
               m->mutable_optimizer()->mutable_slots(0)->mutable_values()->Add(1.0f);
             }));
  loaded = LoadCheckpoint(path);
  ASSERT_FALSE(loaded.ok());
  EXPECT_THAT(loaded.status().message(), HasSubstr("optimizer state 'first_moment'"));

  // A shape whose stored parameter count disagrees with what the layout gives.
  WriteBytes(path, Reframe(good, [](checkpoint::Checkpoint* m) {
               m->mutable_shape()->set_num_parameters(m->shape().num_parameters() + 1);
             }));
  loaded = LoadCheckpoint(path);
  ASSERT_FALSE(loaded.ok());
  EXPECT_THAT(loaded.status().message(),
              HasSubstr("network shape: stated as input width 19 and 224 parameters"));
}

TEST_F(CheckpointTest, UnknownEnumerationsAndBadRngStatesAreRejected) {
  const std::string path = Path("run.ckpt");
  ASSERT_TRUE(SaveCheckpoint(SmallCheckpoint(), path).ok());
  const std::string good = ReadFile(path);
  struct Case {
    std::function<void(checkpoint::Checkpoint*)> edit;
    std::string message;
  };
  const std::vector<Case> cases = {
      {[](checkpoint::Checkpoint* m) { m->mutable_game()->clear_game(); }, "game: required"},
      {[](checkpoint::Checkpoint* m) { m->set_algorithm("dqn"); }, "got 'dqn'"},
      {[](checkpoint::Checkpoint* m) { m->clear_masking(); }, "masking: required"},
      {[](checkpoint::Checkpoint* m) { m->mutable_shape()->clear_encoding(); }, "encoding"},
      {[](checkpoint::Checkpoint* m) { m->mutable_optimizer()->set_algorithm("lion"); },
       "got 'lion'"},
      {[](checkpoint::Checkpoint* m) { m->mutable_rng_states(0)->add_words(1); },
       "random stream 'learner': required 4 state words, got 5"},
      {[](checkpoint::Checkpoint* m) { m->set_gamma(1.5); }, "gamma: required in (0, 1)"},
      {[](checkpoint::Checkpoint* m) { m->mutable_game()->set_time_limit(0); }, "game config"},
      {[](checkpoint::Checkpoint* m) { m->mutable_counters()->set_episodes(-1); }, "counters"},
  };
  for (const Case& c : cases) {
    WriteBytes(path, Reframe(good, c.edit));
    Result<Checkpoint> loaded = LoadCheckpoint(path);
    ASSERT_FALSE(loaded.ok()) << c.message;
    EXPECT_THAT(loaded.status().message(), HasSubstr(path));
    EXPECT_THAT(loaded.status().message(), HasSubstr(c.message));
  }
}

TEST_F(CheckpointTest, SaveRefusesAnInconsistentCheckpoint) {
  Checkpoint mixed = SmallCheckpoint(Game::kClassic);
  mixed.game.game = Game::kThreePassengers;  // the shape still says classic
  const std::string path = Path("mixed.ckpt");
  Status status = SaveCheckpoint(mixed, path);
  ASSERT_FALSE(status.ok());
  EXPECT_EQ(status.code(), Status::Code::kInvalidArgument);
  EXPECT_THAT(status.message(), HasSubstr(path));
  EXPECT_THAT(status.message(), HasSubstr("network shape is for game 'classic'"));
  EXPECT_TRUE(FolderEntries().empty());
}

TEST_F(CheckpointTest, SaveIntoAMissingFolderFailsClearly) {
  const std::string path = Path("no/such/folder/run.ckpt");
  Status status = SaveCheckpoint(SmallCheckpoint(), path);
  ASSERT_FALSE(status.ok());
  EXPECT_EQ(status.code(), Status::Code::kIoError);
  EXPECT_THAT(status.message(), HasSubstr(path));
  EXPECT_THAT(status.message(), HasSubstr("No such file or directory"));
}

}  // namespace
}  // namespace taxirl
