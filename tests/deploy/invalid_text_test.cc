// A byte that is not UTF-8 in an option's value, from any source (the command line, a config
// file, a TAXIRL_* variable, a positional folder), as a user of the real binaries meets it:
// a usage error (exit 2) naming the option and showing the value escaped, never an abort
// later when the value reaches a JSON report, a metrics header or a page.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "tests/testing/program.h"

namespace {

using ::taxirl::testutil::kTaxiBinary;
using ::taxirl::testutil::ProgramResult;
using ::taxirl::testutil::RunProgram;
using ::testing::HasSubstr;

const std::string kLearner = TAXIRL_BINARY_DIR "/learner/taxi-learner";
const std::string kWorker = TAXIRL_BINARY_DIR "/worker/taxi-worker";

class InvalidTextTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (std::filesystem::temp_directory_path() / "taxi-utf8-XXXXXX").string();
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    folder_ = pattern;
  }
  void TearDown() override { std::filesystem::remove_all(folder_); }

  // A path under the test's folder ending in "bad" and the byte 0xFF, and how a message
  // shows it.
  std::string BadPath() const { return (folder_ / "bad\xFF").string(); }
  std::string BadPathShown() const { return (folder_ / "bad").string() + "\\xFF"; }

  // The run was refused as bad usage, and what it printed is plain ASCII: the byte is
  // escaped, not passed to the terminal.
  static void ExpectUsageError(const ProgramResult& r, const std::string& message) {
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_THAT(r.err, HasSubstr(message));
    EXPECT_TRUE(std::all_of(r.err.begin(), r.err.end(), [](char c) {
      return static_cast<unsigned char>(c) < 0x80;
    })) << r.err;
  }

  std::filesystem::path folder_;
};

TEST_F(InvalidTextTest, TrainRunDirOnTheCommandLineIsAUsageErrorNamingTheOption) {
  const ProgramResult r = RunProgram(
      {kTaxiBinary, "train", "--in-process", "--game", "classic", "--run-dir", BadPath()});
  ExpectUsageError(r, "--run-dir: required UTF-8 text, got '" + BadPathShown() + "'");
  EXPECT_FALSE(std::filesystem::exists(BadPath())) << "nothing is created";
}

TEST_F(InvalidTextTest, AConfigFileValueIsAUsageErrorNamingFileLineAndOption) {
  const std::filesystem::path config = folder_ / "train.ini";
  std::ofstream(config) << "game = classic\nrun-dir = " << BadPath() << "\n";
  const ProgramResult r =
      RunProgram({kTaxiBinary, "train", "--in-process", "--config", config.string()});
  ExpectUsageError(r, "line 2: --run-dir: required UTF-8 text, got '" + BadPathShown() + "'");
  EXPECT_THAT(r.err, HasSubstr(config.string()));
}

TEST_F(InvalidTextTest, AVariableIsAUsageErrorNamingTheOptionAndTheVariable) {
  const ProgramResult r = RunProgram({kTaxiBinary, "train", "--in-process", "--game", "classic",
                                      "--run-dir", (folder_ / "run").string()},
                                     {"TAXIRL_CHECKPOINT=" + BadPath()});
  ExpectUsageError(r, "--checkpoint: required UTF-8 text, got '" + BadPathShown() + "'");
  EXPECT_THAT(r.err, HasSubstr("(from TAXIRL_CHECKPOINT=" + BadPathShown() + ")"));
}

TEST_F(InvalidTextTest, TheLearnerAndTheWorkerRefuseItToo) {
  ExpectUsageError(RunProgram({kLearner, "--game", "classic", "--run-dir", BadPath()}),
                   "--run-dir: required UTF-8 text, got '" + BadPathShown() + "'");
  ExpectUsageError(RunProgram({kLearner, "--game", "classic"}, {"TAXIRL_CHECKPOINT=" + BadPath()}),
                   "--checkpoint: required UTF-8 text");
  ExpectUsageError(RunProgram({kWorker, "--connect", "ipc:///nowhere", "--id", "w\xC3"}),
                   "--id: required UTF-8 text, got 'w\\xC3'");
}

TEST_F(InvalidTextTest, SweepOutIsAUsageError) {
  const ProgramResult r = RunProgram({kTaxiBinary, "sweep", "--seeds", "1", "--game", "classic",
                                      "--max-steps", "100", "--out", BadPath()});
  ExpectUsageError(r, "--out: required UTF-8 text, got '" + BadPathShown() + "'");
  EXPECT_FALSE(std::filesystem::exists(BadPath())) << "nothing is created";
}

TEST_F(InvalidTextTest, PlotOfAFolderWhoseNameIsNotUtf8IsAUsageError) {
  std::filesystem::create_directory(BadPath());
  std::ofstream(std::filesystem::path(BadPath()) / "metrics.jsonl") << "{}\n";
  const ProgramResult r = RunProgram(
      {kTaxiBinary, "plot", BadPath(), "--out", (folder_ / "curves.html").string(), "--quiet"});
  ExpectUsageError(r, "runs: required UTF-8 text, got '" + BadPathShown() + "'");
  EXPECT_FALSE(std::filesystem::exists(folder_ / "curves.html"));
}

TEST_F(InvalidTextTest, ValidUtf8BeyondAsciiIsAccepted) {
  const std::string run_dir = (folder_ / "caf\xC3\xA9").string();
  const ProgramResult r =
      RunProgram({kTaxiBinary, "train", "--in-process", "--game", "classic", "--max-steps", "2000",
                  "--run-dir", run_dir, "--quiet", "--json"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(std::filesystem::exists(std::filesystem::path(run_dir) / "report.json")) << r.err;
}

}  // namespace
