// `--learning-rate 1e30` or `--step-reward 1e308` make every gradient refused, so nothing
// can be learned. The run stops as cannot-learn: exit 1, a message that names the likely
// cause, a log of tens of lines (not one warning per push), in-process and distributed
// (taxi train launching a learner and a worker).
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "tests/testing/json.h"
#include "tests/testing/program.h"

namespace taxirl {
namespace {

using ::testing::HasSubstr;
using testutil::JsonField;
using testutil::ProgramResult;
using testutil::RunProgram;

int Lines(const std::string& text) {
  std::istringstream in(text);
  int lines = 0;
  for (std::string line; std::getline(in, line);) ++lines;
  return lines;
}

class CannotLearnTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = "/tmp/taxirl-cannot-learn-XXXXXX";
    ASSERT_NE(mkdtemp(pattern.data()), nullptr);
    folder_ = pattern;
  }
  void TearDown() override { std::filesystem::remove_all(folder_); }

  ProgramResult Train(std::vector<std::string> args, const std::vector<std::string>& env = {}) {
    std::vector<std::string> argv = {testutil::kTaxiBinary,
                                     "train",
                                     "--quiet",
                                     "--json",
                                     "--game",
                                     "classic",
                                     "--max-steps",
                                     "3000000",
                                     "--run-dir",
                                     (folder_ / ("run" + std::to_string(runs_++))).string()};
    argv.insert(argv.end(), args.begin(), args.end());
    return RunProgram(argv, env, std::chrono::seconds(120));
  }

  std::filesystem::path folder_;
  int runs_ = 0;
};

TEST_F(CannotLearnTest, InProcessAHugeLearningRateOrRewardStopsWithExit1AndTheCause) {
  ProgramResult r = Train({"--in-process", "--learning-rate", "1e30"});
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_EQ(JsonField(r.out, "stop_reason"), "cannot-learn") << r.out;
  EXPECT_THAT(r.err, HasSubstr("cannot learn"));
  EXPECT_THAT(r.err, HasSubstr("--learning-rate, now 1e+30"));
  EXPECT_LT(Lines(r.err), 20) << r.err;

  r = Train({"--in-process", "--step-reward", "1e308"});
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_EQ(JsonField(r.out, "stop_reason"), "cannot-learn") << r.out;
  EXPECT_THAT(r.err, HasSubstr("rewards too large (--step-reward"));
  EXPECT_LT(Lines(r.err), 20) << r.err;

  // taxi eval of what the runs left (weights that overflow; rewards whose optimum is
  // infinite): not "score -nan" and exit 0 any more, but the scores and an error.
  for (int run = 0; run < 2; ++run) {
    const std::string checkpoint =
        (folder_ / ("run" + std::to_string(run)) / "checkpoint").string();
    SCOPED_TRACE(checkpoint);
    const ProgramResult eval =
        RunProgram({testutil::kTaxiBinary, "eval", "--quiet", "--checkpoint", checkpoint});
    EXPECT_EQ(eval.exit_code, 1) << eval.out << eval.err;
    EXPECT_THAT(eval.err, HasSubstr("error: the exact scores are not finite numbers"));
  }
}

// Distributed, the worker's every push is refused by the learner: the learner stops after
// --cannot-learn-seconds (a learner option, from the environment the launched learner
// inherits) without an applied gradient, and neither side logs a line per refused push (the
// worker wrote 100,000 in 30 s).
TEST_F(CannotLearnTest, DistributedAHugeLearningRateOrRewardStopsWithExit1AndAShortLog) {
  for (const std::vector<std::string>& bad : {std::vector<std::string>{"--learning-rate", "1e30"},
                                              std::vector<std::string>{"--step-reward", "1e308"}}) {
    SCOPED_TRACE(bad[0]);
    std::vector<std::string> args = {"--workers", "1"};
    args.insert(args.end(), bad.begin(), bad.end());
    const ProgramResult r = Train(args, {"TAXIRL_CANNOT_LEARN_SECONDS=3"});
    EXPECT_EQ(r.exit_code, 1) << r.err.substr(0, 4000);
    EXPECT_EQ(JsonField(r.out, "stop_reason"), "cannot-learn") << r.out;
    EXPECT_THAT(r.err, HasSubstr("cannot learn"));
    EXPECT_THAT(r.err, HasSubstr("Likely causes"));
    // 10 lines a second on each side at most: fewer lines than refusals (without the
    // limit each refusal was a line on both sides), and a few hundred at most.
    const double refused = testutil::JsonNumber(r.out, "rejected_invalid");
    EXPECT_GE(refused, 200) << r.out;
    EXPECT_LT(Lines(r.err), refused) << r.err.substr(0, 4000);
    EXPECT_LT(Lines(r.err), 400) << r.err.substr(0, 4000);
    EXPECT_THAT(r.err, ::testing::Not(HasSubstr("TAXIRL_CANNOT_LEARN_SECONDS"))) << "no warning";
  }
}

// taxi train takes the learner's --cannot-learn-seconds itself and hands it on; in one
// process, where the refusal count alone decides, the option is a usage error.
TEST_F(CannotLearnTest, TaxiTrainPassesCannotLearnSecondsToTheLearner) {
  const ProgramResult r =
      Train({"--workers", "1", "--learning-rate", "1e30", "--cannot-learn-seconds", "2"});
  EXPECT_EQ(r.exit_code, 1) << r.err.substr(0, 4000);
  EXPECT_EQ(JsonField(r.out, "stop_reason"), "cannot-learn") << r.out;
  // Idle for the 2 s asked, not the learner's default 30.
  const std::string idle = "none applied for ";
  const size_t at = r.err.find(idle);
  ASSERT_NE(at, std::string::npos) << r.err.substr(0, 4000);
  const double seconds = std::stod(r.err.substr(at + idle.size()));
  EXPECT_GE(seconds, 2.0);
  EXPECT_LT(seconds, 30.0);

  const ProgramResult in_process = Train({"--in-process", "--cannot-learn-seconds", "2"});
  EXPECT_EQ(in_process.exit_code, 2) << in_process.err;
  EXPECT_THAT(in_process.err, HasSubstr("--cannot-learn-seconds"));
  EXPECT_THAT(in_process.err, HasSubstr("applies to distributed training only"));

  const ProgramResult negative = Train({"--workers", "1", "--cannot-learn-seconds", "-1"});
  EXPECT_EQ(negative.exit_code, 2) << negative.err;
  EXPECT_THAT(negative.err, HasSubstr("--cannot-learn-seconds"));
}

}  // namespace
}  // namespace taxirl
