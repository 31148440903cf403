// The one list of every program's TAXIRL_* variables (common/cli/program_variables.h) against
// the programs themselves, and what it is for: `taxi status`, the containers' health
// check, inherits the learner's variables and must not warn about each of them (it
// printed one "is not an option of taxi status" line per variable), while a variable no
// program reads is still a warning that names it.
#include "common/cli/program_variables.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "common/cli/cli_environment.h"
#include "tests/testing/program.h"

namespace taxirl {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using testutil::ProgramResult;
using testutil::RunProgram;

const std::string kBinaryDir = TAXIRL_BINARY_DIR;

// Every program and command, with what its --print-config needs to run (its required
// options and positionals).
const std::vector<std::vector<std::string>> kPrograms = {
    {testutil::kTaxiBinary, "play"},
    {testutil::kTaxiBinary, "model"},
    {testutil::kTaxiBinary, "solve", "--algo", "td"},
    {testutil::kTaxiBinary, "train"},
    {testutil::kTaxiBinary, "sweep"},
    {testutil::kTaxiBinary, "plot", "some-run", "--out", "plot.html"},
    {testutil::kTaxiBinary, "eval"},
    {testutil::kTaxiBinary, "watch"},
    {testutil::kTaxiBinary, "status"},
    {testutil::kTaxiBinary, "keygen", "--out", "keys"},
    {kBinaryDir + "/learner/taxi-learner"},
    {kBinaryDir + "/worker/taxi-worker"},
};

// The long options of a program that are bound to a variable: the names --print-config
// prints ("max-steps=0") that --help shows as "--max-steps" (a positional has no flag).
std::set<std::string> BoundOptions(const std::vector<std::string>& program) {
  std::vector<std::string> argv = program;
  argv.push_back("--print-config");
  const ProgramResult config = RunProgram(argv);
  EXPECT_EQ(config.exit_code, 0) << argv[0] << " " << argv[1] << ": " << config.err;
  argv.back() = "--help";
  const ProgramResult help = RunProgram(argv);
  std::set<std::string> names;
  std::istringstream lines(config.out);
  for (std::string line; std::getline(lines, line);) {
    const std::string name = line.substr(0, line.find('='));
    if (help.out.find("--" + name) != std::string::npos) names.insert(name);
  }
  return names;
}

TEST(ProgramVariablesTest, TheListHoldsEveryProgramsOptionsAndNothingElse) {
  std::set<std::string> every;
  for (const auto& program : kPrograms) {
    const std::set<std::string> names = BoundOptions(program);
    EXPECT_GT(names.size(), 1u) << program.back();
    for (const std::string& name : names) {
      EXPECT_TRUE(IsTaxirlVariable(cli::EnvironmentName(name)))
          << "--" << name << " of " << program[0] << " " << (program.size() > 1 ? program[1] : "")
          << " is missing from common/cli/program_variables.cc";
    }
    every.insert(names.begin(), names.end());
  }
  for (std::string_view name : ProgramOptionNames()) {
    EXPECT_TRUE(every.count(std::string(name))) << "no program has --" << name << " any more";
  }
  EXPECT_TRUE(IsTaxirlVariable("TAXIRL_NATIVE")) << "the build's own";
  EXPECT_FALSE(IsTaxirlVariable("TAXIRL_BOGUS"));
  EXPECT_FALSE(IsTaxirlVariable("MAX_STEPS"));
}

// What deploy/.env.example offers (the compose file's variables) is known: exported in a
// shell, none of it makes a program warn.
TEST(ProgramVariablesTest, EveryVariableOfTheComposeExampleIsKnown) {
  std::ifstream example(std::string(TAXIRL_SOURCE_DIR) + "/deploy/.env.example");
  ASSERT_TRUE(example.good());
  int variables = 0;
  for (std::string line; std::getline(example, line);) {
    if (line.rfind("TAXIRL_", 0) != 0) continue;
    ++variables;
    const std::string name = line.substr(0, line.find('='));
    EXPECT_TRUE(IsTaxirlVariable(name))
        << name << " is missing from common/cli/program_variables.cc";
  }
  EXPECT_GT(variables, 10);
}

// The health check in a container of the learner: silent about the learner's variables.
TEST(ProgramVariablesTest, TaxiStatusIsSilentAboutLearnerVariablesAndWarnsAboutAnUnknownOne) {
  const std::vector<std::string> status = {
      testutil::kTaxiBinary, "status",       "--quiet", "--connect",
      "tcp://127.0.0.1:1",   "--timeout-ms", "100"};
  const std::vector<std::string> learner_environment = {"TAXIRL_BIND=tcp://0.0.0.0:5555",
                                                        "TAXIRL_GAME=classic",
                                                        "TAXIRL_MAX_WORKERS=64",
                                                        "TAXIRL_RUN_DIR=/runs/main",
                                                        "TAXIRL_CURVE_ALLOWED=/keys/allowed.pub",
                                                        "TAXIRL_CHECKPOINT_INTERVAL=30"};
  ProgramResult result = RunProgram(status, learner_environment);
  EXPECT_EQ(result.exit_code, 1) << "nobody answers on port 1: " << result.err;
  EXPECT_THAT(result.err, Not(HasSubstr("warning"))) << result.err;

  std::vector<std::string> with_bogus = learner_environment;
  with_bogus.push_back("TAXIRL_BOGUS=1");
  result = RunProgram(status, with_bogus);
  EXPECT_THAT(result.err,
              HasSubstr("warning: TAXIRL_BOGUS is not an option of taxi status nor of any taxirl "
                        "program (ignored)"))
      << result.err;
  EXPECT_THAT(result.err, Not(HasSubstr("TAXIRL_BIND"))) << result.err;
}

}  // namespace
}  // namespace taxirl
