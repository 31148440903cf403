// `taxi eval` and `taxi watch` run as a user runs them: the real binary on checkpoint files.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <regex>
#include <string>
#include <vector>

#include "common/files/checkpoint.h"
#include "common/game/render.h"
#include "common/game/taxi_world.h"
#include "common/net/actor_critic_net.h"
#include "learner/tabular/exact_score.h"
#include "tests/testing/files.h"
#include "tests/testing/json.h"
#include "tests/testing/program.h"

namespace taxirl {
namespace {

using ::testing::HasSubstr;

using ::taxirl::testutil::kTaxiBinary;
using ::taxirl::testutil::ProgramResult;
using ::taxirl::testutil::RunProgram;

using ::taxirl::testutil::ReadFile;

// Runs `taxi args...`.
ProgramResult RunTaxi(const std::vector<std::string>& args) {
  std::vector<std::string> argv = {kTaxiBinary};
  argv.insert(argv.end(), args.begin(), args.end());
  return RunProgram(argv);
}

std::string JsonValue(const std::string& json, const std::string& key) {
  return testutil::JsonField(json, key);
}

double JsonDouble(const std::string& json, const std::string& key) {
  EXPECT_FALSE(JsonValue(json, key).empty()) << "no key " << key << " in " << json;
  return testutil::JsonNumber(json, key);
}

// The optimal actions of a game: the lowest-index action attaining max Q* among those the
// action mask allows (no masked action is ever optimal, SPEC 5).
std::vector<int> OptimalActions(const ExactScorer& scorer) {
  const int num_states = scorer.model().num_states;
  std::vector<int> actions(num_states, 0);
  for (int s = 0; s < num_states; ++s) {
    const double* q = &scorer.optimal_q()[static_cast<size_t>(s) * kNumActions];
    const ActionMask mask = scorer.model().action_mask[s];
    int best = -1;
    for (int a = 0; a < kNumActions; ++a) {
      if (mask.allows(a) && (best < 0 || q[a] > q[best])) best = a;
    }
    actions[s] = best;
  }
  return actions;
}

// A one-hot network that plays `actions`: hidden unit a fires for the states whose action is
// a, and the output layer copies the hidden units (times `sharpness`) to the logits. Both
// matrices are set on their diagonal or by (unit, state), so the test holds whichever way
// the network stores its output matrix.
Checkpoint PolicyCheckpoint(const GameConfig& game, const std::vector<int>& actions,
                            float sharpness) {
  Checkpoint checkpoint;
  checkpoint.algorithm = Algorithm::kA2c;
  checkpoint.game = game;
  checkpoint.gamma = 0.99;
  checkpoint.seed = 5;
  checkpoint.masking = Masking::kOn;
  checkpoint.shape = {.game = game.game,
                      .encoding = Encoding::kOneHot,
                      .hidden = {kNumActions},
                      .activation = Activation::kRelu};
  ActorCriticNet net(checkpoint.shape, 1);
  Eigen::VectorXf weights = Eigen::VectorXf::Zero(net.num_parameters());
  auto input_layer = net.Weights(weights, 0);
  for (int s = 0; s < static_cast<int>(actions.size()); ++s) input_layer(actions[s], s) = 1.0f;
  auto output_layer = net.Weights(weights, 1);
  for (int a = 0; a < kNumActions; ++a) output_layer(a, a) = sharpness;
  checkpoint.weights = weights;
  checkpoint.optimizer.kind = OptimizerKind::kRmsProp;
  checkpoint.optimizer.state = {Eigen::VectorXf::Zero(net.num_parameters())};
  checkpoint.weight_version = 42;
  checkpoint.counters = {.env_steps = 1000, .episodes = 10, .updates = 42, .seconds = 0.5};
  return checkpoint;
}

// A freshly initialised features network: far from solved.
Checkpoint InitializedCheckpoint(Game game) {
  Checkpoint checkpoint;
  checkpoint.algorithm = Algorithm::kA3c;
  checkpoint.game.game = game;
  checkpoint.seed = 3;
  checkpoint.shape = {.game = game,
                      .encoding = Encoding::kFeatures,
                      .hidden = {16},
                      .activation = Activation::kTanh};
  ActorCriticNet net(checkpoint.shape, 1);
  net.Initialize(3);
  checkpoint.weights = net.parameters();
  checkpoint.optimizer.kind = OptimizerKind::kSgd;
  return checkpoint;
}

struct ExpectedScores {
  PolicyScore greedy;
  PolicyScore stochastic;
};

ExpectedScores ScoreInTest(const Checkpoint& checkpoint) {
  ActorCriticNet net(checkpoint.shape, 1);
  net.SetParameters(std::span<const float>(checkpoint.weights.data(), checkpoint.weights.size()));
  const NetworkPolicies policies = ComputePolicies(&net, checkpoint.masking);
  const ExactScorer scorer(checkpoint.game, checkpoint.gamma);
  return {scorer.ScoreDeterministic(policies.greedy),
          scorer.ScoreStochastic(policies.probabilities)};
}

class CliEvalTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (std::filesystem::temp_directory_path() / "cli_eval_test.XXXXXX");
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    folder_ = pattern;
  }
  void TearDown() override { std::filesystem::remove_all(folder_); }
  std::string Save(const Checkpoint& checkpoint, const std::string& name) {
    const std::string path = (folder_ / name).string();
    const Status status = SaveCheckpoint(checkpoint, path);
    EXPECT_TRUE(status.ok()) << status.ToString();
    return path;
  }

  std::filesystem::path folder_;
};

TEST_F(CliEvalTest, JsonReportGivesTheExactScoresComputedHere) {
  const Checkpoint checkpoint = InitializedCheckpoint(Game::kClassic);
  const std::string path = Save(checkpoint, "initial.ckpt");
  const ExpectedScores expected = ScoreInTest(checkpoint);

  const ProgramResult run = RunTaxi({"eval", "--checkpoint", path, "--json", "--quiet"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(run.err, "");
  const std::string& json = run.out;
  EXPECT_EQ(std::count(json.begin(), json.end(), '\n'), 1) << "one JSON object, one line";
  EXPECT_EQ(JsonValue(json, "algorithm"), "a3c");
  EXPECT_EQ(JsonValue(json, "game"), "classic");
  EXPECT_EQ(JsonDouble(json, "gamma"), 0.99);
  EXPECT_EQ(JsonValue(json, "seed"), "3");
  // Shortest round-trip numbers: the binary and the test agree to the last bit.
  EXPECT_EQ(JsonDouble(json, "score"), expected.greedy.score);
  EXPECT_EQ(JsonDouble(json, "optimal_score"), expected.greedy.optimal_score);
  EXPECT_EQ(JsonDouble(json, "gap"), expected.greedy.gap);
  EXPECT_EQ(JsonDouble(json, "optimal_action_share"), expected.greedy.optimal_action_share);
  EXPECT_EQ(JsonValue(json, "solved"), "false");
  EXPECT_EQ(JsonDouble(json, "stochastic_score"), expected.stochastic.score);
  EXPECT_EQ(JsonDouble(json, "stochastic_gap"), expected.stochastic.gap);
  EXPECT_EQ(JsonValue(json, "checkpoint"), path);
  EXPECT_EQ(JsonValue(json, "sampled_greedy_mean_return"), "") << "sampling is off by default";
  EXPECT_NEAR(expected.greedy.optimal_score, 7.93, 0.005);
}

// The whole path a user takes: train a small run in process, save, score the file.
TEST_F(CliEvalTest, TrainedCheckpointScoresAsTheTrainingReportAndAsComputedHere) {
  const std::string path = (folder_ / "trained.ckpt").string();
  const ProgramResult train =
      RunTaxi({"train", "--in-process", "--algo", "a2c", "--game", "classic", "--seed", "2",
               "--hidden", "32", "--max-steps", "30000", "--eval-interval", "50", "--checkpoint",
               path, "--json", "--quiet"});
  ASSERT_EQ(train.exit_code, 0) << train.err;
  Result<Checkpoint> checkpoint = LoadCheckpoint(path);
  ASSERT_TRUE(checkpoint.ok()) << checkpoint.status().ToString();
  EXPECT_EQ(checkpoint->algorithm, Algorithm::kA2c);
  EXPECT_EQ(checkpoint->seed, 2u);
  EXPECT_EQ(checkpoint->shape.hidden, std::vector<int>{32});
  EXPECT_EQ(checkpoint->options.at("max-steps"), "30000");
  EXPECT_GE(checkpoint->counters.env_steps, 30000);
  EXPECT_EQ(checkpoint->weight_version, checkpoint->counters.updates);
  const ExpectedScores expected = ScoreInTest(*checkpoint);

  const ProgramResult eval = RunTaxi({"eval", "--checkpoint", path, "--json", "--quiet"});
  ASSERT_EQ(eval.exit_code, 0) << eval.err;
  EXPECT_EQ(JsonDouble(eval.out, "score"), expected.greedy.score);
  EXPECT_EQ(JsonDouble(eval.out, "stochastic_score"), expected.stochastic.score);
  EXPECT_EQ(JsonValue(eval.out, "updates"), std::to_string(checkpoint->counters.updates));
  // The training report scored the same final weights.
  EXPECT_NEAR(JsonDouble(train.out, "score"), expected.greedy.score, 1e-9);
}

TEST_F(CliEvalTest, OptimalNetworkIsReportedSolved) {
  GameConfig game;
  game.game = Game::kClassic;
  const ExactScorer scorer(game, 0.99);
  const Checkpoint checkpoint = PolicyCheckpoint(game, OptimalActions(scorer), 20.0f);
  const std::string path = Save(checkpoint, "optimal.ckpt");
  const ExpectedScores expected = ScoreInTest(checkpoint);
  ASSERT_TRUE(expected.greedy.solved);

  const ProgramResult run =
      RunTaxi({"eval", "--checkpoint", path, "--json", "--quiet", "--sample-episodes", "200"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(JsonValue(run.out, "solved"), "true");
  EXPECT_EQ(JsonDouble(run.out, "score"), expected.greedy.score);
  EXPECT_LT(JsonDouble(run.out, "gap"), kSolvedGap);
  EXPECT_EQ(JsonDouble(run.out, "optimal_action_share"), 1.0);
  EXPECT_EQ(JsonDouble(run.out, "stochastic_score"), expected.stochastic.score);
  // exp(-20) per wrong action: the stochastic policy is within a hair of the greedy one.
  EXPECT_NEAR(JsonDouble(run.out, "stochastic_score"), expected.greedy.score, 1e-3);
  // Beside the exact score: an optimal dry-classic episode returns 20 - (steps - 1) with
  // 1 to ~20 steps, so the sampled mean lies in a band around 7.93.
  EXPECT_EQ(JsonValue(run.out, "sampled_episodes"), "200");
  const double sampled = JsonDouble(run.out, "sampled_greedy_mean_return");
  EXPECT_GT(sampled, 5.0);
  EXPECT_LT(sampled, 11.0);
}

TEST_F(CliEvalTest, HumanReportNamesBothPoliciesAndTheVerdict) {
  GameConfig game;
  game.game = Game::kClassic;
  const ExactScorer scorer(game, 0.99);
  const std::string path =
      Save(PolicyCheckpoint(game, OptimalActions(scorer), 20.0f), "optimal.ckpt");
  const ProgramResult run = RunTaxi({"eval", "--checkpoint", path});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_THAT(run.out, HasSubstr("checkpoint " + path));
  EXPECT_THAT(run.out, HasSubstr("a2c on classic"));
  EXPECT_THAT(run.out, HasSubstr("onehot 500 -> 6 -> 7, relu, masking on"));
  EXPECT_THAT(run.out, HasSubstr("weight version 42"));
  EXPECT_THAT(run.out, HasSubstr("greedy:     score 7.93"));
  EXPECT_THAT(run.out, HasSubstr("optimal actions 100.0%, solved"));
  EXPECT_THAT(run.out, HasSubstr("stochastic: score"));
  // The effective options go to stderr, as for every command.
  EXPECT_THAT(run.err, HasSubstr("checkpoint="));
}

TEST_F(CliEvalTest, ThreePassengerCheckpointIsScoredOnItsOwnGame) {
  const Checkpoint checkpoint = InitializedCheckpoint(Game::kThreePassengers);
  const std::string path = Save(checkpoint, "three.ckpt");
  const ExpectedScores expected = ScoreInTest(checkpoint);
  const ProgramResult run = RunTaxi({"eval", "--checkpoint", path, "--json", "--quiet"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(JsonValue(run.out, "game"), "three");
  EXPECT_EQ(JsonDouble(run.out, "score"), expected.greedy.score);
  EXPECT_NEAR(JsonDouble(run.out, "optimal_score"), 23.18, 0.005);
}

TEST_F(CliEvalTest, CorruptOrMissingCheckpointFailsWithExitOneAndSaysWhy) {
  const std::string path = Save(InitializedCheckpoint(Game::kClassic), "run.ckpt");
  std::string bytes = ReadFile(path);
  bytes[bytes.size() - 10] ^= 0x01;
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;

  for (const char* command : {"eval", "watch"}) {
    ProgramResult run = RunTaxi({command, "--checkpoint", path, "--quiet"});
    EXPECT_EQ(run.exit_code, 1) << command;
    EXPECT_THAT(run.err, HasSubstr(path)) << command;
    EXPECT_THAT(run.err, HasSubstr("checksum mismatch")) << command;
    EXPECT_EQ(run.out, "") << command;

    const std::string missing = (folder_ / "missing.ckpt").string();
    run = RunTaxi({command, "--checkpoint", missing, "--quiet"});
    EXPECT_EQ(run.exit_code, 1) << command;
    EXPECT_THAT(run.err, HasSubstr(missing)) << command;
    EXPECT_THAT(run.err, HasSubstr("No such file or directory")) << command;
  }
}

TEST_F(CliEvalTest, BadUsageExitsWithTwo) {
  ProgramResult run = RunTaxi({"eval"});
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.err, HasSubstr("--checkpoint"));
  const std::string path = Save(InitializedCheckpoint(Game::kClassic), "run.ckpt");
  run = RunTaxi({"watch", "--checkpoint", path, "--greedy", "--stochastic"});
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.err, HasSubstr("excludes"));
  run = RunTaxi({"watch", "--checkpoint", path, "--delay-ms", "-5"});
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.err, HasSubstr("--delay-ms"));
}

TEST_F(CliEvalTest, WatchShowsEveryStepOfTheEpisodeAndItsReturn) {
  GameConfig game;
  game.game = Game::kClassic;
  const ExactScorer scorer(game, 0.99);
  const std::vector<int> optimal = OptimalActions(scorer);
  const std::string path = Save(PolicyCheckpoint(game, optimal, 20.0f), "optimal.ckpt");

  // The episode the binary should show: the optimal policy from the start of seed 9.
  TaxiWorld world(game);
  int state = world.Reset(9).state;
  std::vector<int> states = {state};
  double expected_return = 0.0;
  while (true) {
    const StepResult step = world.Step(optimal[state]);
    expected_return += step.reward;
    state = step.state;
    states.push_back(state);
    if (step.terminated || step.truncated) {
      ASSERT_TRUE(step.terminated) << "the optimal policy delivers";
      break;
    }
  }
  const int steps = static_cast<int>(states.size()) - 1;

  const ProgramResult run = RunTaxi({"watch", "--checkpoint", path, "--delay-ms", "0", "--episodes",
                                     "1", "--seed", "9", "--quiet"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  // Not a terminal: plain frames, no escape codes, one frame per state of the episode.
  EXPECT_EQ(run.out.find('\x1b'), std::string::npos);
  const std::regex frame_title("episode 1 of 1\n");
  const auto frames = std::distance(
      std::sregex_iterator(run.out.begin(), run.out.end(), frame_title), std::sregex_iterator());
  EXPECT_EQ(frames, static_cast<long>(states.size()));
  // Each frame is the renderer's picture of the state the test computed, in order.
  size_t position = 0;
  for (size_t i = 0; i < states.size(); ++i) {
    const std::string map = RenderMap(states[i], ColorMode::kPlain);
    position = run.out.find(map, position);
    ASSERT_NE(position, std::string::npos) << "frame " << i << " not shown in order";
    position += map.size();
  }
  char summary[96];
  std::snprintf(summary, sizeof summary, "episode 1: return %g in %d steps, delivered",
                expected_return, steps);
  EXPECT_THAT(run.out, HasSubstr(summary));
  EXPECT_THAT(run.out, HasSubstr("mean return over 1 episode: "));
}

TEST_F(CliEvalTest, WatchRunsSeveralStochasticEpisodesToTheirEnd) {
  const std::string path = Save(InitializedCheckpoint(Game::kThreePassengers), "three.ckpt");
  const ProgramResult run = RunTaxi({"watch", "--checkpoint", path, "--delay-ms", "0", "--episodes",
                                     "2", "--stochastic", "--quiet"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_THAT(run.out, HasSubstr("stochastic policy"));
  EXPECT_THAT(run.out, HasSubstr("episode 1: return "));
  EXPECT_THAT(run.out, HasSubstr("episode 2: return "));
  EXPECT_THAT(run.out, HasSubstr("mean return over 2 episodes: "));
}

// ---- a tabular policy and another rain ----------------------------------------------

// Both programs score with learner/tabular/exact_score.h, but in their own process and after their
// own reading of the file; 1e-9 (absolute, on scores of size ~10-300) leaves room for a
// different summation order and nothing else.
constexpr double kSameScore = 1e-9;

TEST_F(CliEvalTest, TabularPolicyScoresAsSolveScoresIt) {
  // A short Q-learning budget leaves a policy that is far from optimal, so the scores say
  // something about this policy and not only about the optimum.
  const std::string policy = (folder_ / "q.csv").string();
  const ProgramResult solved =
      RunTaxi({"solve", "--algo", "q-learning", "--game", "classic", "--max-steps", "20000",
               "--keep-going", "--out", policy, "--json", "--quiet"});
  ASSERT_EQ(solved.exit_code, 0) << solved.err;
  ASSERT_GT(JsonDouble(solved.out, "gap"), 1.0) << solved.out;

  const ProgramResult dry = RunTaxi({"eval", "--policy", policy, "--json", "--quiet"});
  ASSERT_EQ(dry.exit_code, 0) << dry.err;
  EXPECT_EQ(JsonValue(dry.out, "algorithm"), "tabular");
  EXPECT_EQ(JsonValue(dry.out, "game"), "classic");
  EXPECT_EQ(JsonValue(dry.out, "policy"), policy);
  for (const char* key : {"score", "optimal_score", "gap", "optimal_action_share"}) {
    EXPECT_NEAR(JsonDouble(dry.out, key), JsonDouble(solved.out, key), kSameScore) << key;
  }
  EXPECT_EQ(JsonValue(dry.out, "solved"), "false");
  EXPECT_EQ(JsonValue(dry.out, "stochastic_score"), "") << "a tabular policy is deterministic";

  // In the rain: as `taxi solve` evaluates the same file on the rainy game.
  const ProgramResult evaluated =
      RunTaxi({"solve", "--algo", "direct-evaluation", "--policy", policy, "--game", "classic",
               "--rainy", "0.8", "--episodes", "10", "--json", "--quiet"});
  ASSERT_EQ(evaluated.exit_code, 0) << evaluated.err;
  const ProgramResult rainy =
      RunTaxi({"eval", "--policy", policy, "--rainy", "0.8", "--json", "--quiet"});
  ASSERT_EQ(rainy.exit_code, 0) << rainy.err;
  EXPECT_THAT(JsonValue(rainy.out, "game_config"), HasSubstr("rainy p=0.8"));
  EXPECT_DOUBLE_EQ(JsonDouble(rainy.out, "rainy"), 0.8);
  for (const char* key : {"score", "optimal_score", "gap", "optimal_action_share"}) {
    EXPECT_NEAR(JsonDouble(rainy.out, key), JsonDouble(evaluated.out, key), kSameScore) << key;
  }
  EXPECT_GT(std::abs(JsonDouble(rainy.out, "optimal_score") - JsonDouble(dry.out, "optimal_score")),
            1.0)
      << "the rain changes the game";

  const ProgramResult text = RunTaxi({"eval", "--policy", policy, "--rainy", "0.8"});
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_THAT(text.out, HasSubstr("tabular policy " + policy));
  EXPECT_THAT(text.out, HasSubstr("scored on:  classic, rainy p=0.8"));
  EXPECT_THAT(text.out, HasSubstr("not solved (needs gap < 0.01)"));
}

TEST_F(CliEvalTest, RainyScoresACheckpointInAnotherRainAndSaysWhereItWasTrained) {
  GameConfig dry;
  dry.game = Game::kClassic;
  const Checkpoint checkpoint =
      PolicyCheckpoint(dry, OptimalActions(ExactScorer(dry, 0.99)), 20.0f);
  const std::string path = Save(checkpoint, "dry.ckpt");
  GameConfig rain = dry;
  rain.move_success_probability = 0.7;
  ActorCriticNet net(checkpoint.shape, 1);
  net.SetParameters(std::span<const float>(checkpoint.weights.data(), checkpoint.weights.size()));
  const NetworkPolicies policies = ComputePolicies(&net, checkpoint.masking);
  const ExactScorer scorer(rain, checkpoint.gamma);
  const PolicyScore greedy = scorer.ScoreDeterministic(policies.greedy);
  const PolicyScore stochastic = scorer.ScoreStochastic(policies.probabilities);

  const ProgramResult run =
      RunTaxi({"eval", "--checkpoint", path, "--rainy", "0.7", "--json", "--quiet"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NEAR(JsonDouble(run.out, "score"), greedy.score, kSameScore);
  EXPECT_NEAR(JsonDouble(run.out, "optimal_score"), greedy.optimal_score, kSameScore);
  EXPECT_NEAR(JsonDouble(run.out, "stochastic_score"), stochastic.score, kSameScore);
  EXPECT_THAT(JsonValue(run.out, "game_config"), HasSubstr("rainy p=0.7"));
  EXPECT_THAT(JsonValue(run.out, "trained_game_config"), HasSubstr("dry roads"));

  const ProgramResult text = RunTaxi({"eval", "--checkpoint", path, "--rainy", "0.7"});
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_THAT(text.out, HasSubstr("scored on:  classic, rainy p=0.7"));
  EXPECT_THAT(text.out, HasSubstr("(--rainy; trained on classic, dry roads"));
  const ProgramResult own = RunTaxi({"eval", "--checkpoint", path});
  EXPECT_THAT(own.out, HasSubstr("(as trained)"));
}

TEST_F(CliEvalTest, NeedsExactlyOnePolicyAndAPolicyFileOfAGame) {
  const std::string checkpoint = Save(InitializedCheckpoint(Game::kClassic), "run.ckpt");
  const std::string policy = (folder_ / "short.csv").string();
  std::ofstream(policy) << "state,action\n0,1\n1,2\n";
  ProgramResult run = RunTaxi({"eval", "--checkpoint", checkpoint, "--policy", policy});
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.err, HasSubstr("excludes"));
  run = RunTaxi({"eval", "--policy", policy});
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.err, HasSubstr("required one row per state of a game"));
  EXPECT_EQ(run.out, "");
  run = RunTaxi({"eval", "--checkpoint", checkpoint, "--rainy", "1.5"});
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.err, HasSubstr("--rainy"));
}

}  // namespace
}  // namespace taxirl
