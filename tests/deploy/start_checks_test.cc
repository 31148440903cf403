// What the programs refuse at start, tried as a user or an attacker would: each case is the
// real program, and each must fail at once with a clear message and the SPEC 7 exit
// status, never abort, hang or go on silently.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "tests/testing/files.h"
#include "tests/testing/program.h"

namespace taxirl {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;
using testutil::kTaxiBinary;
using testutil::ProgramResult;
using testutil::RunProgram;

constexpr char kLearner[] = TAXIRL_BINARY_DIR "/learner/taxi-learner";
constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;

using ::taxirl::testutil::ReadFile;

class StartChecksTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (fs::temp_directory_path() / "start_checks.XXXXXX").string();
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
  }
  void TearDown() override { fs::remove_all(dir_); }

  // A learner that would train classic on loopback; the cases add what makes it refuse.
  ProgramResult Learner(std::vector<std::string> args, std::vector<std::string> env = {}) {
    std::vector<std::string> argv = {kLearner, "--quiet", "--game", "classic"};
    argv.insert(argv.end(), args.begin(), args.end());
    return RunProgram(argv, env, std::chrono::seconds(60));
  }

  fs::path dir_;
};

// A plain bind to every interface must not be accepted silently.
TEST_F(StartChecksTest, APlainNetworkBindIsRefusedWithHowToTurnCurveOn) {
  for (const char* bind : {"tcp://0.0.0.0:0", "tcp://*:0"}) {
    const ProgramResult result = Learner({"--bind", bind});
    EXPECT_EQ(result.exit_code, kExitUsage) << bind << "\n" << result.err;
    EXPECT_THAT(result.err, HasSubstr("taxi keygen"));
    EXPECT_THAT(result.err, HasSubstr("--curve-key"));
    EXPECT_THAT(result.err, HasSubstr("--insecure"));
  }
}

// An existing checkpoint must not be overwritten without a word.
TEST_F(StartChecksTest, AnExistingCheckpointIsNotOverwrittenWithoutResumeOrForce) {
  const fs::path checkpoint = dir_ / "run.ckpt";
  std::ofstream(checkpoint) << "an earlier run's work";
  const ProgramResult result =
      Learner({"--bind", "tcp://127.0.0.1:*", "--checkpoint", checkpoint.string()});
  EXPECT_EQ(result.exit_code, kExitUsage) << result.err;
  EXPECT_THAT(result.err, HasSubstr("already exists"));
  EXPECT_THAT(result.err, HasSubstr("--resume"));
  EXPECT_THAT(result.err, HasSubstr("--force"));
  EXPECT_EQ(ReadFile(checkpoint), "an earlier run's work");
}

// An unwritable checkpoint folder must be reported before the run, not after it.
TEST_F(StartChecksTest, AnUnwritableCheckpointFolderIsReportedAtTheStart) {
  for (const std::string& path :
       {std::string("/proc/self/run.ckpt"), (dir_ / "no/such/folder/run.ckpt").string()}) {
    const ProgramResult result = Learner({"--bind", "tcp://127.0.0.1:*", "--checkpoint", path});
    EXPECT_EQ(result.exit_code, kExitFailure) << path << "\n" << result.err;
    EXPECT_THAT(result.err, HasSubstr("could not be written at the end")) << path;
  }
}

// Read naively, /dev/zero aborts with std::bad_alloc and a FIFO hangs forever.
TEST_F(StartChecksTest, EvalRefusesDevicesFifosAndFoldersWithoutAbortOrHang) {
  const fs::path fifo = dir_ / "fifo.ckpt";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  for (const std::string& path : {std::string("/dev/zero"), fifo.string(), dir_.string()}) {
    const ProgramResult result =
        RunProgram({kTaxiBinary, "eval", "--checkpoint", path}, {}, std::chrono::seconds(60));
    EXPECT_EQ(result.exit_code, kExitFailure) << path << "\n" << result.err;
    EXPECT_THAT(result.err, HasSubstr("required a regular file")) << path;
  }
  const ProgramResult resumed =
      Learner({"--bind", "tcp://127.0.0.1:*", "--resume", "--checkpoint", "/dev/zero"});
  EXPECT_NE(resumed.exit_code, 0);
  EXPECT_GT(resumed.exit_code, 0) << "killed by a signal";
  EXPECT_THAT(resumed.err, Not(HasSubstr("bad_alloc")));
}

// A misspelt key, random bytes and TAXIRL_HIDDEN=,, must not be ignored silently.
TEST_F(StartChecksTest, BadConfigFilesAndVariablesAreUsageErrors) {
  const fs::path misspelt = dir_ / "misspelt.ini";
  std::ofstream(misspelt) << "game = classic\ngammma = 0.5\n";
  ProgramResult result = Learner({"--config", misspelt.string()});
  EXPECT_EQ(result.exit_code, kExitUsage) << result.err;
  EXPECT_THAT(result.err, HasSubstr(misspelt.string() + "' line 2"));
  EXPECT_THAT(result.err, HasSubstr("gammma"));

  const fs::path noise = dir_ / "noise.ini";
  std::string bytes;
  for (int i = 0; i < 300; ++i) bytes += static_cast<char>((i * 131 + 7) % 256);
  std::ofstream(noise, std::ios::binary) << bytes;
  result = Learner({"--config", noise.string()});
  EXPECT_EQ(result.exit_code, kExitUsage) << result.err;
  EXPECT_THAT(result.err, HasSubstr("line 1"));

  result = Learner({"--bind", "tcp://127.0.0.1:*"}, {"TAXIRL_HIDDEN=,,"});
  EXPECT_EQ(result.exit_code, kExitUsage) << result.err;
  EXPECT_THAT(result.err, HasSubstr("TAXIRL_HIDDEN"));

  result = Learner({"--bind", "tcp://0.0.0.0:0"}, {"TAXIRL_GAMMMA=0.5"});
  EXPECT_THAT(result.err, HasSubstr("warning: TAXIRL_GAMMMA is not an option"));
}

// A size past its upper bound is a usage error naming it, whichever way it comes in: the
// command line, a config file or a TAXIRL_* variable, for the learner and `taxi train`.
TEST_F(StartChecksTest, SizesPastTheirBoundsAreUsageErrorsFromEverySource) {
  const fs::path config = dir_ / "a2c.ini";
  std::ofstream(config) << "algo = a2c\na2c-envs = 100000000\n";
  struct Source {
    std::vector<std::string> args;
    std::vector<std::string> env;
    std::string refusal;
  };
  const std::vector<Source> sources = {
      {{"--t-max", "2000000000"}, {}, "t-max: required in [1, 100000], got 2000000000"},
      {{"--config", config.string()}, {}, "a2c-envs: required in [1, 4096], got 100000000"},
      {{"--algo", "vpg"},
       {"TAXIRL_VPG_EPISODES=2000000000"},
       "vpg-episodes: required in [1, 4096], got 2000000000"},
  };
  for (const Source& source : sources) {
    std::vector<std::string> learner_args = {"--bind", "tcp://127.0.0.1:*"};
    learner_args.insert(learner_args.end(), source.args.begin(), source.args.end());
    ProgramResult result = Learner(learner_args, source.env);
    EXPECT_EQ(result.exit_code, kExitUsage) << source.refusal << "\n" << result.err;
    EXPECT_THAT(result.err, HasSubstr(source.refusal));

    std::vector<std::string> train = {kTaxiBinary,    "train",     "--quiet",
                                      "--in-process", "--run-dir", (dir_ / "run").string()};
    train.insert(train.end(), source.args.begin(), source.args.end());
    result = RunProgram(train, source.env, std::chrono::seconds(60));
    EXPECT_EQ(result.exit_code, kExitUsage) << source.refusal << "\n" << result.err;
    EXPECT_THAT(result.err, HasSubstr(source.refusal));
  }
}

// --workers 10000 must not fork until it fails, nor -1 print a 310-digit number.
TEST_F(StartChecksTest, WorkersOutsideTheStatedRangeAreRefusedReadably) {
  for (const char* workers : {"10000", "-1", "0"}) {
    const ProgramResult result = RunProgram({kTaxiBinary, "train", "--quiet", "--workers", workers},
                                            {}, std::chrono::seconds(60));
    EXPECT_EQ(result.exit_code, kExitUsage) << workers << "\n" << result.err;
    EXPECT_THAT(result.err, HasSubstr("--workers"));
    EXPECT_THAT(result.err, HasSubstr("256"));
    EXPECT_LT(result.err.size(), 400u) << result.err;
  }
}

}  // namespace
}  // namespace taxirl
