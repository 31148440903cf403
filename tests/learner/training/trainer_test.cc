// The trainer in-process: run folders, the metrics file, the report, and a resume that
// continues exactly where the run stopped.

#include "learner/training/trainer.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "common/base/random.h"
#include "common/files/checkpoint.h"
#include "tests/testing/files.h"
#include "worker/rules/experience_actor.h"
#include "worker/rules/learning_rules.h"

namespace taxirl {
namespace {

TrainOptions Tiny(Algorithm algorithm, int64_t max_steps) {
  TrainOptions options;
  options.algorithm = algorithm;
  options.game.game = Game::kClassic;
  options.hidden = {16};
  options.max_steps = max_steps;
  options.eval_interval = 25;
  options.seed = 7;
  // Stops only at max-steps, so that a split run and a whole one do the same updates.
  options.stop_when_solved = StopWhenSolved::kNo;
  return options;
}

// Runs `trainer` in process with `count` actors, made as `taxi train --in-process --workers
// count` makes them (deploy/cli/in_process.h).
Result<TrainingStats> RunActors(Trainer* trainer, int count = 2) {
  const TrainOptions& options = trainer->options();
  if (LearnsFromExperience(options.algorithm)) {
    std::vector<std::unique_ptr<ExperienceActor>> sources;
    std::vector<ExperienceSource*> actors;
    for (int k = 0; k < count; ++k) {
      sources.push_back(
          std::make_unique<ExperienceActor>(options, Rng::DeriveSeed(options.seed, k)));
      actors.push_back(sources.back().get());
    }
    return trainer->RunInProcess(std::span<ExperienceSource* const>(actors), nullptr);
  }
  std::vector<std::unique_ptr<LearningRule>> rules;
  std::vector<LearningRule*> actors;
  for (int k = 0; k < count; ++k) {
    rules.push_back(MakeLearningRule(options, Rng::DeriveSeed(options.seed, k)));
    actors.push_back(rules.back().get());
  }
  return trainer->RunInProcess(std::span<LearningRule* const>(actors), nullptr);
}

class TrainerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (std::filesystem::temp_directory_path() / "taxi-trainer-XXXXXX").string();
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    folder_ = pattern;
  }
  void TearDown() override { std::filesystem::remove_all(folder_); }

  TrainerOptions InFolder(const std::string& name, ResumeMode resume = ResumeMode::kFresh) {
    TrainerOptions options;
    options.run_dir = (folder_ / name).string();
    options.resume = resume;
    options.config_text = "game = classic\nseed = 7\n";
    options.checkpoint_interval_seconds = 0;
    options.progress_seconds = 0;
    return options;
  }

  // Trains in-process to options.max_steps; returns the final weights.
  Eigen::VectorXf Train(const TrainOptions& options, const TrainerOptions& trainer_options) {
    auto trainer = Trainer::Create(options, trainer_options);
    EXPECT_TRUE(trainer.ok()) << trainer.status().message();
    if (!trainer.ok()) return {};
    auto stats = RunActors(trainer->get());
    EXPECT_TRUE(stats.ok()) << stats.status().message();
    Eigen::VectorXf weights;
    (*trainer)->server().CopyWeights(&weights);
    return weights;
  }

  static std::vector<nlohmann::json> ReadLines(const std::filesystem::path& path) {
    std::ifstream in(path);
    std::vector<nlohmann::json> lines;
    std::string line;
    while (std::getline(in, line)) lines.push_back(nlohmann::json::parse(line));
    return lines;
  }

  std::filesystem::path folder_;
};

TEST_F(TrainerTest, InProcessResumeContinuesBitForBit) {
  for (Algorithm algorithm :
       {Algorithm::kA3c, Algorithm::kA2c, Algorithm::kVpg, Algorithm::kImpala, Algorithm::kPpo}) {
    const std::string name(AlgorithmName(algorithm));
    const Eigen::VectorXf whole = Train(Tiny(algorithm, 4000), InFolder(name + "-whole"));
    Train(Tiny(algorithm, 2000), InFolder(name + "-split"));
    auto checkpoint = LoadCheckpoint((folder_ / (name + "-split") / "checkpoint").string());
    ASSERT_TRUE(checkpoint.ok()) << checkpoint.status().message();
    EXPECT_FALSE(checkpoint->rng_states.empty()) << "the rule's state is saved";
    const Eigen::VectorXf resumed =
        Train(Tiny(algorithm, 4000), InFolder(name + "-split", ResumeMode::kContinue));
    ASSERT_EQ(whole.size(), resumed.size());
    // The same code path over the same numbers: bit equality is the claim.
    EXPECT_TRUE(whole == resumed) << name << ": the resumed run differs from the whole one";
  }
}

TEST_F(TrainerTest, RunFolderHoldsConfigCheckpointMetricsAndReport) {
  Train(Tiny(Algorithm::kA3c, 3000), InFolder("run"));
  const std::filesystem::path run = folder_ / "run";
  std::ifstream config(run / "config");
  std::stringstream config_text;
  config_text << config.rdbuf();
  EXPECT_EQ(config_text.str(), "game = classic\nseed = 7\n");
  EXPECT_TRUE(std::filesystem::exists(run / "checkpoint"));
  const nlohmann::json report = nlohmann::json::parse(std::ifstream(run / "report.json"));
  EXPECT_EQ(report["algorithm"], "a3c");
  EXPECT_EQ(report["stop_reason"], "max-steps");
  EXPECT_EQ(report["checkpoint"], (run / "checkpoint").string());
  EXPECT_EQ(report["run_dir"], run.string());
  EXPECT_GE(report["env_steps"].get<int64_t>(), 3000);

  const std::vector<nlohmann::json> lines = ReadLines(run / "metrics.jsonl");
  ASSERT_GE(lines.size(), 3u);
  std::set<std::string> actors_seen;
  EXPECT_EQ(lines[0]["event"], "start");
  EXPECT_EQ(lines[0]["algorithm"], "a3c");
  EXPECT_EQ(lines[0]["options"]["seed"], "7");
  EXPECT_TRUE(lines[0].contains("taxirl_version"));
  for (size_t k = 1; k < lines.size(); ++k) {
    const nlohmann::json& check = lines[k];
    EXPECT_EQ(check["event"], "check");
    for (const char* key :
         {"seconds", "env_steps", "episodes", "updates", "score", "gap", "stochastic_score",
          "policy_loss", "value_loss", "entropy", "learning_rate", "gradient_norm",
          "rejected_stale", "rejected_invalid", "rejected_outlier", "rejected_implausible",
          "malformed_frames", "registrations_refused", "refused_handshakes"}) {
      EXPECT_TRUE(check[key].is_number()) << key << " in line " << k << ": " << check.dump();
    }
    for (const auto& [worker, rate] : check["worker_steps_per_second"].items()) {
      actors_seen.insert(worker);
    }
    // Greedy and stochastic scores are two policies: both at most the optimum.
    EXPECT_LE(check["stochastic_score"].get<double>(),
              report["optimal_score"].get<double>() + 1e-9);
  }
  // Each in-process actor's steps are counted under the id of the worker it stands for.
  EXPECT_EQ(actors_seen, (std::set<std::string>{"worker-0", "worker-1"}));
}

TEST_F(TrainerTest, SampledReturnIsNullBeforeAnyEpisodeEnded) {
  TrainOptions options = Tiny(Algorithm::kA3c, 20);
  options.rollouts_per_push = 1;
  options.eval_interval = 1;  // a check after the first 20-step rollout: no episode ended yet
  options.game.time_limit = 200;
  Train(options, InFolder("run"));
  const std::vector<nlohmann::json> lines = ReadLines(folder_ / "run" / "metrics.jsonl");
  ASSERT_GE(lines.size(), 2u);
  EXPECT_TRUE(lines[1]["sampled_return"].is_null()) << lines[1].dump();
}

TEST_F(TrainerTest, ResumedRunAppendsAResumeLineAndItsSecondsContinue) {
  Train(Tiny(Algorithm::kA3c, 1000), InFolder("run"));
  const std::filesystem::path metrics = folder_ / "run" / "metrics.jsonl";
  const size_t first_part = ReadLines(metrics).size();
  const double seconds_before = ReadLines(metrics).back()["seconds"].get<double>();
  Train(Tiny(Algorithm::kA3c, 2000), InFolder("run", ResumeMode::kContinue));
  const std::vector<nlohmann::json> lines = ReadLines(metrics);
  ASSERT_GT(lines.size(), first_part + 1);
  EXPECT_EQ(lines[first_part]["event"], "resume");
  EXPECT_GE(lines[first_part]["env_steps"].get<int64_t>(), 1000);
  EXPECT_GE(lines.back()["seconds"].get<double>(), seconds_before);
  int starts = 0;
  for (const nlohmann::json& line : lines) starts += line["event"] == "start";
  EXPECT_EQ(starts, 1);
}

TEST_F(TrainerTest, FreshRunRefusesAFolderThatHoldsARun) {
  Train(Tiny(Algorithm::kA3c, 500), InFolder("run"));
  auto again = Trainer::Create(Tiny(Algorithm::kA3c, 500), InFolder("run"));
  ASSERT_FALSE(again.ok());
  EXPECT_NE(again.status().message().find("--resume"), std::string::npos)
      << again.status().message();
}

TEST_F(TrainerTest, ResumeRefusesACheckpointOfAnotherAlgorithmNamingBoth) {
  Train(Tiny(Algorithm::kA3c, 500), InFolder("a3c"));
  auto resumed =
      Trainer::Create(Tiny(Algorithm::kVpg, 1000), InFolder("a3c", ResumeMode::kContinue));
  ASSERT_FALSE(resumed.ok());
  EXPECT_NE(resumed.status().message().find("trained with --algo a3c"), std::string::npos)
      << resumed.status().message();
  EXPECT_NE(resumed.status().message().find("the run's algorithm, vpg"), std::string::npos)
      << resumed.status().message();
}

// A generator in the all-zero state draws only zeros: a checkpoint that says so is refused,
// not resumed into a run that never explores.
TEST_F(TrainerTest, ResumeRefusesARandomStreamInTheAllZeroState) {
  Train(Tiny(Algorithm::kA3c, 500), InFolder("zeros"));
  const std::string path = (folder_ / "zeros" / "checkpoint").string();
  auto checkpoint = LoadCheckpoint(path);
  ASSERT_TRUE(checkpoint.ok()) << checkpoint.status().message();
  bool zeroed = false;
  for (NamedRngState& state : checkpoint->rng_states) {
    if (state.name.rfind("worker-1/", 0) != 0 || zeroed) continue;
    state.state = {};
    zeroed = true;
  }
  ASSERT_TRUE(zeroed);
  ASSERT_TRUE(SaveCheckpoint(*checkpoint, path).ok());
  auto trainer =
      Trainer::Create(Tiny(Algorithm::kA3c, 1000), InFolder("zeros", ResumeMode::kContinue));
  ASSERT_TRUE(trainer.ok()) << trainer.status().message();
  const Result<TrainingStats> resumed = RunActors(trainer->get());
  ASSERT_FALSE(resumed.ok());
  EXPECT_NE(
      resumed.status().message().find("required a state a generator can be in, got all zeros"),
      std::string::npos)
      << resumed.status().message();
}

// Killed before its first checkpoint, a run has metrics but nothing to continue from:
// resuming it is refused and what it wrote stays.
TEST_F(TrainerTest, ResumeWithoutACheckpointIsRefusedAndKeepsTheMetrics) {
  Train(Tiny(Algorithm::kA3c, 500), InFolder("killed"));
  const std::filesystem::path run = folder_ / "killed";
  std::filesystem::remove(run / "checkpoint");
  const std::string before = testutil::ReadFile(run / "metrics.jsonl");
  ASSERT_FALSE(before.empty());
  auto resumed =
      Trainer::Create(Tiny(Algorithm::kA3c, 1000), InFolder("killed", ResumeMode::kContinue));
  ASSERT_FALSE(resumed.ok());
  EXPECT_NE(resumed.status().message().find("holds no checkpoint"), std::string::npos)
      << resumed.status().message();
  EXPECT_EQ(testutil::ReadFile(run / "metrics.jsonl"), before);
}

TEST_F(TrainerTest, MetricsHistoryIsTheFileLineForLine) {
  auto trainer = Trainer::Create(Tiny(Algorithm::kA3c, 1500), InFolder("run"));
  ASSERT_TRUE(trainer.ok());
  ASSERT_TRUE(RunActors(trainer->get()).ok());
  const std::vector<std::string> history = (*trainer)->MetricsHistory();
  std::ifstream in(folder_ / "run" / "metrics.jsonl");
  std::vector<std::string> file;
  for (std::string line; std::getline(in, line);) file.push_back(line);
  EXPECT_EQ(history, file);
}

// `--learning-rate 1e30` makes every gradient refused: the run stops as cannot-learn and
// says why, instead of warning at every push until max-steps.
TEST_F(TrainerTest, ARunWhoseEveryUpdateIsRefusedStopsAsCannotLearn) {
  TrainOptions options = Tiny(Algorithm::kA3c, 2'000'000);
  options.learning_rate = 1e30;
  TrainerOptions trainer_options = InFolder("diverged");
  trainer_options.cannot_learn_refusals = 50;
  auto trainer = Trainer::Create(options, trainer_options);
  ASSERT_TRUE(trainer.ok()) << trainer.status().message();
  auto stats = RunActors(trainer->get());
  ASSERT_TRUE(stats.ok()) << stats.status().message();
  EXPECT_EQ(stats->stop_reason, kCannotLearn);
  EXPECT_NE(stats->stop_detail.find("50 gradients were all refused"), std::string::npos)
      << stats->stop_detail;
  EXPECT_NE(stats->stop_detail.find("--learning-rate, now 1e+30"), std::string::npos)
      << stats->stop_detail;
  EXPECT_LT(stats->env_steps, 2'000'000) << "stopped long before max-steps";
  EXPECT_GE(stats->rejected_invalid, 50);
}

TEST_F(TrainerTest, ARunThatLearnsIsNeverStoppedAsCannotLearn) {
  TrainOptions options = Tiny(Algorithm::kA3c, 4000);
  TrainerOptions trainer_options = InFolder("learns");
  trainer_options.cannot_learn_refusals = 1;  // one refusal would stop it
  auto trainer = Trainer::Create(options, trainer_options);
  ASSERT_TRUE(trainer.ok()) << trainer.status().message();
  auto stats = RunActors(trainer->get());
  ASSERT_TRUE(stats.ok());
  EXPECT_EQ(stats->stop_reason, "max-steps");
  EXPECT_EQ(stats->rejected_invalid, 0);
}

// On a full disk the metrics file must not be cut mid-line without a word. The
// failure is now said (once) and the run goes on to its end and its checkpoint.
TEST_F(TrainerTest, AMetricsWriteThatFailsIsReportedAndTheRunGoesOn) {
  TrainerOptions trainer_options = InFolder("full-disk");
  trainer_options.metrics = "/dev/full";  // every write: ENOSPC
  auto trainer = Trainer::Create(Tiny(Algorithm::kA3c, 500), trainer_options);
  ASSERT_TRUE(trainer.ok()) << trainer.status().message();
  auto stats = RunActors(trainer->get());
  ASSERT_TRUE(stats.ok()) << stats.status().message();
  EXPECT_EQ(stats->stop_reason, "max-steps");
  EXPECT_GT(stats->evaluations, 1);
  EXPECT_NE(stats->metrics_error.find("/dev/full"), std::string::npos) << stats->metrics_error;
  EXPECT_NE(stats->metrics_error.find("No space left"), std::string::npos) << stats->metrics_error;
  EXPECT_TRUE(stats->checkpoint_error.empty()) << stats->checkpoint_error;
  EXPECT_TRUE(std::filesystem::exists((*trainer)->checkpoint_path()));
}

// The service scores its checks on a thread of their own while updates go on (in-process
// here, so that the rule keeps updating during every check). Each metrics line reports the
// counters of the state it scored, and a run stopped as solved ends with the state that
// was scored solved, not with the updates applied after its snapshot.
TEST_F(TrainerTest, ChecksOnTheirOwnThreadReportAndKeepTheStateTheyScored) {
  TrainOptions options = Tiny(Algorithm::kA3c, 5'000'000);
  options.hidden = TrainOptions{}.hidden;
  options.eval_interval = 5;
  options.stop_when_solved = StopWhenSolved::kYes;
  TrainerOptions trainer_options = InFolder("own-thread");
  trainer_options.checks_on_own_thread = true;
  auto trainer = Trainer::Create(options, trainer_options);
  ASSERT_TRUE(trainer.ok()) << trainer.status().message();
  auto stats = RunActors(trainer->get());
  ASSERT_TRUE(stats.ok()) << stats.status().message();
  ASSERT_EQ(stats->stop_reason, "solved");

  const std::vector<nlohmann::json> lines = ReadLines(folder_ / "own-thread" / "metrics.jsonl");
  ASSERT_GE(lines.size(), 2u);
  for (size_t k = 2; k < lines.size(); ++k) {
    EXPECT_GE(lines[k]["updates"].get<int64_t>(),
              lines[k - 1]["updates"].get<int64_t>() + options.updates_per_check())
        << "line " << k;
    EXPECT_FALSE(lines[k - 1]["solved"].get<bool>()) << "a check after the solved one, line " << k;
  }
  // The last line is the solved check, and the run's state is the one it scored.
  const nlohmann::json& solved = lines.back();
  EXPECT_TRUE(solved["solved"].get<bool>());
  EXPECT_EQ(stats->updates, solved["updates"].get<int64_t>());
  EXPECT_EQ(stats->env_steps, solved["env_steps"].get<int64_t>());
  EXPECT_EQ(stats->version, solved["version"].get<int64_t>());
  EXPECT_EQ(stats->evaluations, static_cast<int64_t>(lines.size()) - 1);
  const PolicyScore final_score = (*trainer)->server().Evaluate();
  EXPECT_TRUE(final_score.solved);
  EXPECT_DOUBLE_EQ(final_score.gap, solved["gap"].get<double>());
  auto checkpoint = LoadCheckpoint((folder_ / "own-thread" / "checkpoint").string());
  ASSERT_TRUE(checkpoint.ok()) << checkpoint.status().message();
  EXPECT_EQ(checkpoint->weight_version, stats->version);
  Eigen::VectorXf weights;
  (*trainer)->server().CopyWeights(&weights);
  EXPECT_EQ(checkpoint->weights, weights);
}

}  // namespace
}  // namespace taxirl
