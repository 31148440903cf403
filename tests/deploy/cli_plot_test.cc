// `taxi sweep` and `taxi plot` as a user runs them: run folders, the results table and the
// curves, from the real binary.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "tests/testing/files.h"
#include "tests/testing/program.h"

namespace {

using ::taxirl::testutil::kTaxiBinary;
using ::taxirl::testutil::ProgramResult;
using ::taxirl::testutil::RunProgram;
using ::testing::HasSubstr;
using ::testing::Not;

using ::taxirl::testutil::ReadFile;

class CliPlotTest : public ::testing::Test {
 protected:
  // One sweep of three tiny classic seeds for every test of this suite.
  static void SetUpTestSuite() {
    std::string pattern = (std::filesystem::temp_directory_path() / "taxi-plot-XXXXXX").string();
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    folder_ = new std::filesystem::path(pattern);
    sweep_ =
        new ProgramResult(RunProgram({kTaxiBinary, "sweep", "--seeds", "1-3", "--game", "classic",
                                      "--hidden", "16", "--max-steps", "3000", "--eval-interval",
                                      "10", "--out", (*folder_ / "sweep").string(), "--quiet"}));
  }
  static void TearDownTestSuite() {
    std::filesystem::remove_all(*folder_);
    delete folder_;
    delete sweep_;
  }

  static std::filesystem::path* folder_;
  static ProgramResult* sweep_;
};
std::filesystem::path* CliPlotTest::folder_ = nullptr;
ProgramResult* CliPlotTest::sweep_ = nullptr;

TEST_F(CliPlotTest, SweepWritesOneRunPerSeedAndTheTable) {
  ASSERT_EQ(sweep_->exit_code, 0) << sweep_->err;
  const std::filesystem::path sweep = *folder_ / "sweep";
  for (int seed = 1; seed <= 3; ++seed) {
    const auto run = sweep / ("seed" + std::to_string(seed));
    for (const char* file : {"checkpoint", "metrics.jsonl", "report.json"}) {
      EXPECT_TRUE(std::filesystem::exists(run / file)) << run / file;
    }
    const nlohmann::json report = nlohmann::json::parse(ReadFile(run / "report.json"));
    EXPECT_EQ(report["seed"], seed);
  }
  const std::string markdown = ReadFile(sweep / "results.md");
  EXPECT_THAT(markdown,
              HasSubstr("| solved | seconds median (min-max) | env steps median (min-max) |"));
  EXPECT_THAT(markdown, HasSubstr("/3 |"));
  EXPECT_EQ(sweep_->out.find(markdown.substr(0, 40)), 0u) << "the table is printed too";
  const std::string csv = ReadFile(sweep / "results.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 4) << csv;
  EXPECT_THAT(csv, HasSubstr("seed,solved,gap,score,env_steps,seconds,stop_reason,run_dir\n1,"));
  EXPECT_TRUE(std::filesystem::exists(sweep / "curves.html"));
}

TEST_F(CliPlotTest, HtmlHoldsTheDataTheInlinedLibraryAndTheBand) {
  ASSERT_EQ(sweep_->exit_code, 0) << sweep_->err;
  const std::filesystem::path sweep = *folder_ / "sweep";
  const std::string out = (*folder_ / "curves.html").string();
  const ProgramResult r =
      RunProgram({kTaxiBinary, "plot", (sweep / "seed1").string(), (sweep / "seed2").string(),
                  (sweep / "seed3").string(), "--out", out, "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string html = ReadFile(out);
  EXPECT_THAT(html, HasSubstr("Chart.js v3")) << "the library is inlined, no network needed";
  EXPECT_THAT(html, Not(HasSubstr("<script src=")));
  for (const char* name : {"\"seed1\"", "\"seed2\"", "\"seed3\""})
    EXPECT_THAT(html, HasSubstr(name));
  // The first check of seed 1, from its metrics file, is in the page's data.
  std::ifstream metrics(sweep / "seed1" / "metrics.jsonl");
  std::string line;
  std::getline(metrics, line);  // the header
  std::getline(metrics, line);
  const nlohmann::json check = nlohmann::json::parse(line);
  EXPECT_THAT(html,
              HasSubstr("{\"x\":" + nlohmann::json(check["env_steps"].get<double>()).dump() + ","));
  EXPECT_THAT(html, Not(HasSubstr("const BAND = null"))) << "three runs: median and range";
  for (const char* chart :
       {"gap-steps", "gap-seconds", "gap-band", "score", "rate", "losses", "entropy"}) {
    EXPECT_THAT(html, HasSubstr(std::string("'") + chart + "'"));
  }
}

// Run names come from folder names and the title from an option: gnuplot gets them as
// strings, never as commands.
TEST_F(CliPlotTest, AFolderNameOrTitleNeverRunsAsAGnuplotCommand) {
  ASSERT_EQ(sweep_->exit_code, 0) << sweep_->err;
  const std::string marker = "GNUPLOT_PWNED_" + std::to_string(::getpid());
  const std::filesystem::path hostile = *folder_ / ("gp1a'; system \"touch " + marker + "\"; #");
  std::filesystem::copy(*folder_ / "sweep" / "seed1", hostile,
                        std::filesystem::copy_options::recursive);
  const std::filesystem::path title_marker = *folder_ / "TITLE_PWNED";
  const std::string title = "t'\nsystem \"touch " + title_marker.string() + "\"\n#";
  const std::string svg = (*folder_ / "hostile.svg").string();
  const ProgramResult r = RunProgram(
      {kTaxiBinary, "plot", hostile.string(), "--out", svg, "--title", title, "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_FALSE(std::filesystem::exists(std::filesystem::current_path() / marker));
  EXPECT_FALSE(std::filesystem::exists(*folder_ / marker));
  EXPECT_FALSE(std::filesystem::exists(title_marker));
  EXPECT_THAT(ReadFile(svg), HasSubstr("system"))
      << "the name is drawn as the legend, text and all";
  std::filesystem::remove_all(hostile);
  std::filesystem::remove(std::filesystem::current_path() / marker);  // had the attack worked
}

TEST_F(CliPlotTest, SvgComesFromGnuplotAndBadOutputIsRefused) {
  ASSERT_EQ(sweep_->exit_code, 0) << sweep_->err;
  const std::string svg = (*folder_ / "gap.svg").string();
  ProgramResult r = RunProgram(
      {kTaxiBinary, "plot", (*folder_ / "sweep" / "seed1").string(), "--out", svg, "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(ReadFile(svg), HasSubstr("<svg"));
  EXPECT_THAT(ReadFile(svg), HasSubstr("seed1"));

  r = RunProgram({kTaxiBinary, "plot", (*folder_ / "sweep" / "seed1").string(), "--out",
                  (*folder_ / "x.pdf").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("required F.html, F.svg or F.png"));
  r = RunProgram({kTaxiBinary, "plot", (*folder_ / "missing").string(), "--out",
                  (*folder_ / "x.html").string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("cannot read"));
  r = RunProgram({kTaxiBinary, "sweep", "--seeds", "5-2"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--seeds: required A-B"));
}

}  // namespace
