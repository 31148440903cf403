// `taxi train` run as a user runs it: the real binary, its exit status and its report.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tests/testing/program.h"

namespace {

using ::testing::HasSubstr;
using ::testing::Not;

using ::taxirl::testutil::kTaxiBinary;
using ::taxirl::testutil::ProgramResult;
using ::taxirl::testutil::RunProgram;

class CliTrainTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (std::filesystem::temp_directory_path() / "taxi-train-XXXXXX").string();
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    folder_ = pattern;
  }
  void TearDown() override { std::filesystem::remove_all(folder_); }

  // Runs `taxi train args...`, in a fresh run folder under the test's unless the
  // arguments name one.
  ProgramResult Train(std::vector<std::string> args) {
    std::vector<std::string> argv = {kTaxiBinary, "train"};
    const bool names_folder = std::find(args.begin(), args.end(), "--run-dir") != args.end() ||
                              std::find(args.begin(), args.end(), "--resume") != args.end();
    if (!names_folder) {
      args.push_back("--run-dir");
      args.push_back(Folder("run" + std::to_string(++runs_)));
    }
    argv.insert(argv.end(), args.begin(), args.end());
    return RunProgram(argv);
  }
  std::string Folder(const std::string& name) const { return (folder_ / name).string(); }

  static nlohmann::json Json(const ProgramResult& result) {
    EXPECT_FALSE(result.out.empty()) << result.err;
    return nlohmann::json::parse(result.out, nullptr, /*allow_exceptions=*/false);
  }

  std::filesystem::path folder_;
  int runs_ = 0;
};

// SPEC 7's keys of `taxi train --json`.
constexpr const char* kSpecKeys[] = {"algorithm",
                                     "game",
                                     "gamma",
                                     "seed",
                                     "env_steps",
                                     "updates",
                                     "seconds",
                                     "score",
                                     "optimal_score",
                                     "gap",
                                     "optimal_action_share",
                                     "solved",
                                     "workers",
                                     "steps_per_second",
                                     "rejected_stale",
                                     "checkpoint"};

TEST_F(CliTrainTest, InProcessA3cSolvesClassicAndReportsSpec7Json) {
  const ProgramResult r = Train({"--in-process", "--algo", "a3c", "--game", "classic", "--seed",
                                 "1", "--max-steps", "400000", "--json", "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json report = Json(r);
  ASSERT_TRUE(report.is_object()) << r.out;
  for (const char* key : kSpecKeys) EXPECT_TRUE(report.contains(key)) << key;
  EXPECT_EQ(report["algorithm"], "a3c");
  EXPECT_EQ(report["game"], "classic");
  EXPECT_EQ(report["seed"], 1);
  EXPECT_EQ(report["solved"], true);
  // Classic's optimal score is 2379 / 300 = 7.93; two computations of it, one tolerance.
  EXPECT_NEAR(report["optimal_score"].get<double>(), 7.93, 1e-9);
  EXPECT_LT(report["gap"].get<double>(), 0.01);
  // Progress goes to stderr: steps, rate, sampled return, exact score and gap, the folder.
  EXPECT_THAT(r.err, HasSubstr("steps/s"));
  EXPECT_THAT(r.err, HasSubstr("return"));
  EXPECT_THAT(r.err, HasSubstr("gap"));
  EXPECT_THAT(r.err, HasSubstr(Folder("run1")));
}

TEST_F(CliTrainTest, StopsAtMaxStepsWithTheHumanReport) {
  const ProgramResult r = Train({"--in-process", "--algo", "a2c", "--game", "three", "--max-steps",
                                 "8000", "--eval-interval", "1000", "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("taxi train: a2c on three passengers"));
  EXPECT_THAT(r.out, HasSubstr("env steps:      8000 "));  // 16 envs x 5 steps x 100
  EXPECT_THAT(r.out, HasSubstr("solved:         no (gap "));
  EXPECT_THAT(r.out, HasSubstr("solved needs < 0.01"));
  EXPECT_THAT(r.out, HasSubstr("run:            " + Folder("run1")));
  EXPECT_THAT(r.out, HasSubstr("checkpoint:     " + Folder("run1") + "/checkpoint"));
}

TEST_F(CliTrainTest, VpgAndOneHotRun) {
  const ProgramResult r =
      Train({"--in-process", "--algo", "vpg", "--game", "classic", "--encoding", "onehot",
             "--activation", "tanh", "--max-steps", "5000", "--json", "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(Json(r)["algorithm"], "vpg");
}

TEST_F(CliTrainTest, StartsWithOneSummaryLineAndPrintConfigListsEveryOption) {
  ProgramResult r = Train({"--in-process", "--game", "classic", "--max-steps", "100", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("taxi train: --game=classic --max-steps=100"));
  EXPECT_THAT(r.err, HasSubstr("--print-config lists all"));
  EXPECT_THAT(r.err, Not(HasSubstr("entropy-beta"))) << "the options are one line now";

  r = RunProgram({kTaxiBinary, "train", "--game", "classic", "--print-config"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("entropy-beta"));
  EXPECT_THAT(r.out, HasSubstr("reward-scale"));
  EXPECT_THAT(r.out, HasSubstr("game=\"classic\""));
}

TEST_F(CliTrainTest, RunFolderRepeatsAndResumesTheRunAndEvalReadsItsCheckpoint) {
  const std::string run = Folder("first");
  ProgramResult r = Train({"--in-process", "--game", "classic", "--hidden", "16", "--max-steps",
                           "2000", "--run-dir", run, "--json", "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* file : {"config", "checkpoint", "metrics.jsonl", "report.json"}) {
    EXPECT_TRUE(std::filesystem::exists(std::filesystem::path(run) / file)) << file;
  }
  const nlohmann::json first = Json(r);
  EXPECT_EQ(first["checkpoint"], run + "/checkpoint");
  EXPECT_EQ(first, nlohmann::json::parse(std::ifstream(run + "/report.json")));

  // `taxi eval` reads the checkpoint the run left.
  r = RunProgram({kTaxiBinary, "eval", "--checkpoint", run + "/checkpoint", "--json", "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(Json(r)["env_steps"], first["env_steps"]);

  // The config repeats the run: the same options, the same numbers.
  r = Train({"--config", run + "/config", "--run-dir", Folder("again"), "--json", "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json again = Json(r);
  EXPECT_EQ(again["env_steps"], first["env_steps"]);
  EXPECT_EQ(again["gap"], first["gap"]) << "an in-process run is deterministic";

  // --resume continues it, with its own config and a new limit.
  r = Train({"--resume", run, "--max-steps", "4000", "--json", "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json resumed = Json(r);
  EXPECT_GE(resumed["env_steps"].get<int64_t>(), 4000);
  EXPECT_EQ(resumed["game"], "classic");
  EXPECT_GE(resumed["seconds"].get<double>(), first["seconds"].get<double>());
  std::ifstream metrics(run + "/metrics.jsonl");
  int resumes = 0;
  for (std::string line; std::getline(metrics, line);) {
    resumes += nlohmann::json::parse(line)["event"] == "resume";
  }
  EXPECT_EQ(resumes, 1);

  // A fresh run into a folder that holds one is refused.
  r = Train({"--in-process", "--game", "classic", "--max-steps", "100", "--run-dir", run});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("--resume"));
}

TEST_F(CliTrainTest, InProcessAndDistributedReportTheSameKeys) {
  const std::vector<std::string> tiny = {"--game",      "classic", "--hidden", "16",
                                         "--max-steps", "3000",    "--json",   "--quiet"};
  std::vector<std::string> in_process = tiny, distributed = tiny;
  in_process.push_back("--in-process");
  distributed.insert(distributed.end(), {"--workers", "1", "--run-dir", Folder("distributed")});
  const ProgramResult a = Train(in_process);
  const ProgramResult b = Train(distributed);
  ASSERT_EQ(a.exit_code, 0) << a.err;
  ASSERT_EQ(b.exit_code, 0) << b.err;
  // Named: items() refers to the object, which must outlive the loop.
  const nlohmann::json report_a = Json(a), report_b = Json(b);
  std::vector<std::string> keys_a, keys_b;
  for (const auto& [key, value] : report_a.items()) keys_a.push_back(key);
  for (const auto& [key, value] : report_b.items()) keys_b.push_back(key);
  EXPECT_EQ(keys_a, keys_b);
  EXPECT_EQ(Json(b)["mode"], "distributed");
  EXPECT_EQ(Json(b)["checkpoint"], Folder("distributed") + "/checkpoint");
  for (const char* file : {"config", "checkpoint", "metrics.jsonl", "report.json"}) {
    EXPECT_TRUE(std::filesystem::exists(folder_ / "distributed" / file)) << file;
  }
}

TEST_F(CliTrainTest, DistributedHumanReportIsHeadedByTheLearnerAndStatesGapAndBar) {
  const ProgramResult r =
      Train({"--game", "classic", "--hidden", "16", "--max-steps", "3000", "--eval-interval", "20",
             "--workers", "1", "--run-dir", Folder("learner"), "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("taxi-learner: a3c on classic"));
  EXPECT_THAT(r.out, HasSubstr(", distributed, "));
  EXPECT_THAT(r.out, ::testing::Not(HasSubstr("taxi train:")));
  EXPECT_THAT(r.out, HasSubstr("solved:         no (gap "));
  EXPECT_THAT(r.out, HasSubstr("solved needs < 0.01"));
}

TEST_F(CliTrainTest, BadOptionsExitWithUsageStatusAndSayWhatIsAccepted) {
  ProgramResult r = Train({"--in-process", "--algo", "no-such-algorithm"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--algo"));
  r = Train({"--in-process", "--t-max", "0"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("t-max: required in [1, 100000], got 0"));
  r = Train({"--in-process", "--gamma", "1.5"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("gamma: required (0, 1), got 1.5"));
  r = Train({"--in-process", "--hidden", "128,0"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("got 0"));
}

// An option only the service can use is refused in one process, before anything is
// written, with exit 2 and the option named; an in-process run's config lists only options
// the run used, its workers (the actors) among them.
TEST_F(CliTrainTest, InProcessRefusesDistributedOnlyOptionsAndItsConfigListsOnlyWhatItUsed) {
  const std::vector<std::pair<std::string, std::string>> distributed_only = {
      {"--pushes-in-flight", "1"}, {"--max-weights-lag", "1"},
      {"--http", "127.0.0.1:0"},   {"--pin", "off"},
      {"--worker-nice", "3"},      {"--cannot-learn-seconds", "5"},
      {"--http-public", ""}};
  for (const auto& [option, value] : distributed_only) {
    std::vector<std::string> args = {"--in-process", "--run-dir", Folder("refused"), option};
    if (!value.empty()) args.push_back(value);
    const ProgramResult r = Train(args);
    EXPECT_EQ(r.exit_code, 2) << option << ": " << r.err;
    EXPECT_THAT(r.err, HasSubstr(option + ": applies to distributed training only"));
    EXPECT_FALSE(std::filesystem::exists(Folder("refused"))) << option;
  }

  const std::string run = Folder("used");
  const ProgramResult r =
      Train({"--in-process", "--workers", "3", "--rollouts-per-push", "4", "--game", "classic",
             "--hidden", "16", "--max-steps", "3000", "--run-dir", run, "--json", "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(Json(r)["workers"], 3);
  std::ifstream config(run + "/config");
  std::vector<std::string> keys;
  for (std::string line; std::getline(config, line);) {
    keys.push_back(line.substr(0, line.find_first_of(" =")));
    if (keys.back() == "workers") {
      EXPECT_EQ(line, "workers=3");
    }
    if (keys.back() == "rollouts-per-push") {
      EXPECT_EQ(line, "rollouts-per-push=4");
    }
  }
  EXPECT_THAT(keys, ::testing::Contains("workers"));
  EXPECT_THAT(keys, ::testing::Contains("rollouts-per-push"));
  for (const auto& [option, value] : distributed_only) {
    EXPECT_THAT(keys, Not(::testing::Contains(option.substr(2)))) << "in the config: " << option;
  }
}

// Over the service every metrics line has the losses and entropy, for every rule, and the
// header lists the run's options, as in one process.
TEST_F(CliTrainTest, DistributedMetricsHaveTheLossesAndTheOptions) {
  for (const char* algorithm : {"a3c", "a2c", "vpg"}) {
    SCOPED_TRACE(algorithm);
    const std::string run = Folder(std::string("distributed-") + algorithm);
    const ProgramResult r =
        Train({"--algo", algorithm, "--workers", "2", "--game", "classic", "--hidden", "16",
               "--max-steps", "20000", "--stop-when-solved", "no", "--run-dir", run, "--quiet"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    std::ifstream metrics(run + "/metrics.jsonl");
    std::vector<nlohmann::json> lines;
    for (std::string line; std::getline(metrics, line);)
      lines.push_back(nlohmann::json::parse(line));
    ASSERT_GE(lines.size(), 2u);
    EXPECT_EQ(lines[0]["options"]["algo"], algorithm) << lines[0].dump();
    EXPECT_EQ(lines[0]["options"]["workers"], "2") << lines[0].dump();
    for (size_t k = 1; k < lines.size(); ++k) {
      for (const char* key : {"policy_loss", "value_loss", "entropy", "gradient_norm"}) {
        EXPECT_TRUE(lines[k][key].is_number())
            << key << " in line " << k << ": " << lines[k].dump();
      }
    }
  }
}

// IMPALA and PPO: workers (or in-process actors) that only act, a learner that learns from
// their experience, solving both games with the defaults in both modes. PPO's default
// per-minibatch advantage normalisation (SPEC 8) stalls in about one seed of eight
// (bench/RESULTS.md), and a distributed run's interleaving is not seeded, so over the service
// PPO runs without it; in one process, where seed 1 is one fixed run, with the default.
TEST_F(CliTrainTest, ImpalaAndPpoSolveBothGamesInBothModes) {
  for (const char* algorithm : {"impala", "ppo"}) {
    for (const char* game : {"classic", "three"}) {
      for (const char* mode : {"--in-process", "--pin"}) {
        SCOPED_TRACE(std::string(algorithm) + " " + game + " " + mode);
        std::vector<std::string> args = {"--algo",  algorithm, "--game",  game, "--max-steps",
                                         "5000000", "--json",  "--quiet", mode};
        if (std::string(mode) == "--pin") args.push_back("on");
        if (std::string(mode) == "--pin" && std::string(algorithm) == "ppo") {
          args.insert(args.end(), {"--ppo-normalize", "none"});
        }
        const ProgramResult r = Train(args);
        ASSERT_EQ(r.exit_code, 0) << r.err;
        const nlohmann::json report = Json(r);
        EXPECT_EQ(report["algorithm"], algorithm);
        EXPECT_TRUE(report["solved"].get<bool>()) << report.dump();
      }
    }
  }
}

}  // namespace
