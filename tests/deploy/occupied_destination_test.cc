// Every program that writes a checkpoint or a page, given a destination something already
// occupies: an earlier run's file, a symbolic link, a FIFO or a device node. Each must
// refuse at once with a usage error (exit 2), start nothing, make no run folder and leave
// the destination exactly as it was. (A page is the exception for a regular file: an
// existing page is redrawn, but only by a plot that succeeds.)
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "tests/testing/occupied_path.h"
#include "tests/testing/program.h"

namespace taxirl {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;
using testutil::kTaxiBinary;
using testutil::Occupant;
using testutil::ProgramResult;
using testutil::RunProgram;

constexpr char kLearner[] = TAXIRL_BINARY_DIR "/learner/taxi-learner";
constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;

// A run small enough to finish at once, should a program wrongly start it.
const std::vector<std::string> kTinyRun = {"--quiet", "--game",      "classic", "--hidden",
                                           "16",      "--max-steps", "3000"};

std::vector<std::string> Concat(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// What follows "error: " on the first line that has it: the message without the program's name.
std::string ErrorMessage(const std::string& err) {
  const size_t at = err.find("error: ");
  if (at == std::string::npos) return "";
  const size_t start = at + 7;
  return err.substr(start, err.find('\n', start) - start);
}

class OccupiedDestinationTest : public ::testing::TestWithParam<Occupant> {
 protected:
  void SetUp() override {
    std::string pattern = (fs::temp_directory_path() / "occupied.XXXXXX").string();
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    dir_ = pattern;
    occupied_ = (dir_ / "occupied").string();
    if (std::optional<std::string> skipped = testutil::MakeOccupant(GetParam(), occupied_)) {
      GTEST_SKIP() << *skipped;
    }
    before_ = testutil::EntryAt(occupied_);
    ASSERT_TRUE(before_.has_value());
  }
  void TearDown() override { fs::remove_all(dir_); }

  // The refusal of `occupied_` as a checkpoint, the same from every program: an earlier run's
  // file is not overwritten without --resume or --force, and nothing else is ever replaced.
  std::string Refusal() const {
    if (GetParam() == Occupant::kRegularFile) {
      return "checkpoint '" + occupied_ +
             "' already exists: give --resume to continue that run, --force to overwrite it, or "
             "another --checkpoint";
    }
    return "checkpoint '" + occupied_ + "': required a regular file, got " +
           std::string(testutil::OccupantName(GetParam()));
  }

  void ExpectRefusedAndLeftAlone(const ProgramResult& result, const std::string& refusal) const {
    EXPECT_EQ(result.exit_code, kExitUsage) << result.err;
    EXPECT_EQ(ErrorMessage(result.err), refusal) << result.err;
    EXPECT_EQ(testutil::EntryAt(occupied_), before_) << "the destination was changed";
  }

  fs::path dir_;
  std::string occupied_;
  std::optional<testutil::Entry> before_;
};

TEST_P(OccupiedDestinationTest, TrainInProcessRefusesBeforeMakingItsRunFolder) {
  const fs::path run = dir_ / "run";
  const ProgramResult result =
      RunProgram(Concat({kTaxiBinary, "train", "--in-process"},
                        Concat(kTinyRun, {"--checkpoint", occupied_, "--run-dir", run.string()})));
  ExpectRefusedAndLeftAlone(result, Refusal());
  EXPECT_FALSE(fs::exists(run));
}

// The front door refuses as its learner would, before it starts the learner or a worker.
TEST_P(OccupiedDestinationTest, TrainDistributedRefusesAtOnceWithTheLearnersMessage) {
  const fs::path run = dir_ / "run";
  const auto started = std::chrono::steady_clock::now();
  const ProgramResult result =
      RunProgram(Concat({kTaxiBinary, "train", "--workers", "2"},
                        Concat(kTinyRun, {"--checkpoint", occupied_, "--run-dir", run.string()})));
  const auto took = std::chrono::steady_clock::now() - started;
  ExpectRefusedAndLeftAlone(result, Refusal());
  EXPECT_FALSE(fs::exists(run)) << "no run folder, not even its config";
  EXPECT_THAT(result.err, Not(HasSubstr("taxi-learner"))) << "the learner was started";
  EXPECT_THAT(result.err, Not(HasSubstr("taxi-worker"))) << "a worker was started";
  // Started workers would retry their learner for 5 s before the front door gave up.
  EXPECT_LT(took, std::chrono::seconds(4));

  const ProgramResult learner = RunProgram({kLearner, "--quiet", "--game", "classic", "--bind",
                                            "tcp://127.0.0.1:*", "--checkpoint", occupied_});
  EXPECT_EQ(learner.exit_code, kExitUsage) << learner.err;
  EXPECT_EQ(ErrorMessage(result.err), ErrorMessage(learner.err));
}

TEST_P(OccupiedDestinationTest, SweepRefusesBeforeMakingItsFolder) {
  const fs::path sweep = dir_ / "sweep";
  const ProgramResult result =
      RunProgram(Concat({kTaxiBinary, "sweep", "--seeds", "1-2"},
                        Concat(kTinyRun, {"--checkpoint", occupied_, "--out", sweep.string()})));
  ExpectRefusedAndLeftAlone(result, Refusal());
  EXPECT_FALSE(fs::exists(sweep));
}

// --force lets the learner overwrite an earlier run's checkpoint, never a link, a FIFO or a
// device.
TEST_P(OccupiedDestinationTest, LearnerRefusesWithoutForceAndAnythingButAFileWithIt) {
  const std::vector<std::string> learner = {kLearner,       "--quiet", "--game",
                                            "classic",      "--bind",  "tcp://127.0.0.1:*",
                                            "--checkpoint", occupied_};
  ExpectRefusedAndLeftAlone(RunProgram(learner), Refusal());
  if (GetParam() == Occupant::kRegularFile) return;
  ExpectRefusedAndLeftAlone(RunProgram(Concat(learner, {"--force"})), Refusal());
  ExpectRefusedAndLeftAlone(RunProgram(Concat(learner, {"--resume"})), Refusal());
}

// An existing page is redrawn, but only by a plot that succeeds; anything else in its place
// is refused before a run is read.
TEST_P(OccupiedDestinationTest, PlotRefusesALinkAFifoOrADeviceAndRedrawsAPageOnlyOnSuccess) {
  const ProgramResult result =
      RunProgram({kTaxiBinary, "plot", (dir_ / "no-such-run").string(), "--out", occupied_});
  if (GetParam() == Occupant::kRegularFile) {
    EXPECT_EQ(result.exit_code, kExitFailure) << result.err;
    EXPECT_THAT(result.err, HasSubstr("cannot read"));
    EXPECT_EQ(testutil::EntryAt(occupied_), before_);
    return;
  }
  ExpectRefusedAndLeftAlone(result, "--out '" + occupied_ + "': required a regular file, got " +
                                        std::string(testutil::OccupantName(GetParam())));
}

INSTANTIATE_TEST_SUITE_P(EveryOccupant, OccupiedDestinationTest,
                         ::testing::ValuesIn(testutil::kOccupants),
                         [](const ::testing::TestParamInfo<Occupant>& info) {
                           switch (info.param) {
                             case Occupant::kRegularFile:
                               return "RegularFile";
                             case Occupant::kSymbolicLink:
                               return "SymbolicLink";
                             case Occupant::kFifo:
                               return "Fifo";
                             case Occupant::kDeviceNode:
                               return "DeviceNode";
                           }
                           return "Unknown";
                         });

}  // namespace
}  // namespace taxirl
