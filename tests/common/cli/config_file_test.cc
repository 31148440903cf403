// The strict --config check (common/cli/config_file.h) and its use by cli::Parse: a misspelt key
// or random bytes are errors naming the file and the line, and a message never prints a
// 310-digit number.
#include "common/cli/config_file.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <stdlib.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "common/base/random.h"
#include "common/cli/cli.h"

namespace taxirl {
namespace {

using ::testing::HasSubstr;

const std::set<std::string> kKnown = {"gamma", "hidden", "seed", "learning-rate", "quiet"};

TEST(ConfigFileTest, WhatTheProgramsPrintIsAccepted) {
  const std::string text =
      "# taxi-learner: effective options\nquiet=false\ngamma=0.99\nhidden=[256]\n"
      "learning-rate = 0.0014\n\n; a comment\n[default]\n  seed = 3  \r\n";
  EXPECT_TRUE(CheckConfigText(text, "f", kKnown).ok());
  EXPECT_TRUE(CheckConfigText("", "f", kKnown).ok());
}

TEST(ConfigFileTest, AMisspeltKeyNamesFileLineAndTheClosestOption) {
  const Status status =
      CheckConfigText("seed = 1\n\ngammma = 0.5\n", "config file 'x.ini'", kKnown);
  ASSERT_FALSE(status.ok());
  EXPECT_EQ(status.code(), Status::Code::kInvalidArgument);
  EXPECT_THAT(status.message(), HasSubstr("config file 'x.ini' line 3"));
  EXPECT_THAT(status.message(), HasSubstr("unknown option 'gammma'"));
  EXPECT_THAT(status.message(), HasSubstr("did you mean 'gamma'?"));
  EXPECT_THAT(CheckConfigText("zzzzzzzzzz = 1", "f", kKnown).message(),
              ::testing::Not(HasSubstr("did you mean")));
}

TEST(ConfigFileTest, MalformedLinesAreErrors) {
  for (const std::string text : {"gamma 0.5", "[learner]", " = 3", "gam ma = 1", "--gamma = 1"}) {
    const Status status = CheckConfigText(text, "f", kKnown);
    EXPECT_FALSE(status.ok()) << text;
    EXPECT_THAT(status.message(), HasSubstr("f line 1")) << text;
  }
}

TEST(ConfigFileTest, RandomBytesAreAnErrorWithAPrintableShortExcerpt) {
  Rng rng(11);
  for (int trial = 0; trial < 200; ++trial) {
    std::string bytes(300, '\0');
    for (char& c : bytes) c = static_cast<char>(rng.UniformInt(256));
    const Status status = CheckConfigText(bytes, "f", kKnown);
    ASSERT_FALSE(status.ok()) << trial;
    for (char c : status.message()) ASSERT_TRUE(c >= 0x20 && c < 0x7F) << status.message();
    EXPECT_LT(status.message().size(), 200u);
  }
}

TEST(ConfigFileTest, HugeNumbersAreShortenedInMessages) {
  const std::string huge(309, '7');
  EXPECT_EQ(cli::ShortenHugeNumbers("Value -1 not in range 0.000000 to " + huge + ".000000"),
            "Value -1 not in range 0.000000 to the largest number");
  EXPECT_EQ(cli::ShortenHugeNumbers("got 12345 and 1.5"), "got 12345 and 1.5");
}

// cli::Parse end to end, in this process: the file, the environment.
class ParseTest : public ::testing::Test {
 protected:
  void SetUp() override {
    app_.name("prog");
    cli::AddStandardOptions(&app_, &quiet_);
    app_.add_option("--gamma", gamma_);
    app_.add_option("--hidden", hidden_)->delimiter(',');
    path_ = (std::filesystem::temp_directory_path() /
             ("config_file_test." + std::to_string(::getpid()) + ".ini"))
                .string();
  }
  void TearDown() override {
    std::filesystem::remove(path_);
    ::unsetenv("TAXIRL_GAMMMA");
    ::unsetenv("TAXIRL_HIDDEN");
    ::unsetenv("TAXIRL_MAX_WORKERS");
  }
  std::optional<int> Parse(std::vector<std::string> args) {
    args.insert(args.begin(), "prog");
    std::vector<const char*> argv;
    for (const std::string& arg : args) argv.push_back(arg.c_str());
    return cli::Parse(&app_, static_cast<int>(argv.size()), argv.data());
  }

  CLI::App app_;
  bool quiet_ = false;
  double gamma_ = 0.99;
  std::vector<int> hidden_ = {256};
  std::string path_;
};

TEST_F(ParseTest, AnUnknownKeyInTheConfigFileIsAUsageError) {
  std::ofstream(path_) << "gamma = 0.5\ngammma = 0.5\n";
  ::testing::internal::CaptureStderr();
  const std::optional<int> exit_code = Parse({"--config", path_});
  const std::string err = ::testing::internal::GetCapturedStderr();
  ASSERT_TRUE(exit_code.has_value());
  EXPECT_EQ(*exit_code, cli::kExitUsage);
  EXPECT_THAT(err, HasSubstr(path_ + "' line 2"));
  EXPECT_THAT(err, HasSubstr("gammma"));
}

TEST_F(ParseTest, AGoodConfigFileIsRead) {
  std::ofstream(path_) << "gamma = 0.5\n";
  EXPECT_FALSE(Parse({"--config=" + path_}).has_value());
  EXPECT_EQ(gamma_, 0.5);
}

TEST_F(ParseTest, AConfigPathThatIsNotAFileIsAUsageError) {
  ::testing::internal::CaptureStderr();
  const std::optional<int> exit_code = Parse({"--config", "/dev/zero"});
  const std::string err = ::testing::internal::GetCapturedStderr();
  ASSERT_TRUE(exit_code.has_value());
  EXPECT_EQ(*exit_code, cli::kExitUsage);
  EXPECT_THAT(err, HasSubstr("required a regular file"));
}

TEST_F(ParseTest, AnUnknownTaxirlVariableIsAWarningNamingIt) {
  ::setenv("TAXIRL_GAMMMA", "0.5", 1);
  ::testing::internal::CaptureStderr();
  const std::optional<int> exit_code = Parse({});
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_FALSE(exit_code.has_value());
  EXPECT_THAT(err, HasSubstr("warning: TAXIRL_GAMMMA is not an option of prog"));
  EXPECT_EQ(gamma_, 0.99);
}

// A container's one environment serves several programs: another program's variable is
// not this one's mistake (common/cli/program_variables.h).
TEST_F(ParseTest, AnotherProgramsTaxirlVariableIsNotAWarning) {
  ::setenv("TAXIRL_MAX_WORKERS", "64", 1);
  ::testing::internal::CaptureStderr();
  const std::optional<int> exit_code = Parse({});
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_FALSE(exit_code.has_value());
  EXPECT_EQ(err, "");
}

TEST_F(ParseTest, AListVariableWithEmptyItemsIsAnErrorAsElsewhere) {
  ::setenv("TAXIRL_HIDDEN", ",,", 1);
  ::testing::internal::CaptureStderr();
  const std::optional<int> exit_code = Parse({});
  const std::string err = ::testing::internal::GetCapturedStderr();
  ASSERT_TRUE(exit_code.has_value());
  EXPECT_EQ(*exit_code, cli::kExitUsage);
  EXPECT_THAT(err, HasSubstr("--hidden"));
  EXPECT_THAT(err, HasSubstr("TAXIRL_HIDDEN"));
  ::setenv("TAXIRL_HIDDEN", "64,32", 1);
  EXPECT_FALSE(Parse({}).has_value());
  EXPECT_EQ(hidden_, (std::vector<int>{64, 32}));
}

}  // namespace
}  // namespace taxirl
