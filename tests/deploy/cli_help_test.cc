// --help and usage errors as a person meets them: options under their headings, values
// shown short, no document the user does not have, choices in any case, and a guess for a
// mistyped choice, option or command.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "tests/testing/json.h"
#include "tests/testing/program.h"

namespace taxirl {
namespace {

using ::taxirl::testutil::ProgramResult;
using ::taxirl::testutil::RunProgram;
using ::testing::HasSubstr;
using ::testing::Not;

constexpr char kLearner[] = TAXIRL_BINARY_DIR "/learner/taxi-learner";
constexpr char kWorker[] = TAXIRL_BINARY_DIR "/worker/taxi-worker";

ProgramResult RunTaxi(const std::vector<std::string>& args,
                      const std::vector<std::string>& env = {}) {
  std::vector<std::string> argv = {testutil::kTaxiBinary};
  argv.insert(argv.end(), args.begin(), args.end());
  return RunProgram(argv, env);
}

// The text under `heading` ("Game:") up to the next heading line.
std::string Section(const std::string& help, const std::string& heading) {
  const size_t start = help.find("\n" + heading + ":\n");
  if (start == std::string::npos) return "";
  const size_t body = start + heading.size() + 3;
  size_t end = body;
  while (true) {
    end = help.find('\n', end);
    if (end == std::string::npos || end + 1 >= help.size()) return help.substr(body);
    // A heading starts at column 0 with a capital letter; option lines are indented.
    const char next = help[end + 1];
    if (next >= 'A' && next <= 'Z') return help.substr(body, end - body);
    ++end;
  }
}

TEST(CliHelp, TrainOptionsAreGroupedUnderTheirHeadings) {
  const std::vector<std::vector<std::string>> programs = {
      {testutil::kTaxiBinary, "train"}, {testutil::kTaxiBinary, "sweep"}, {kLearner}};
  for (std::vector<std::string> argv : programs) {
    argv.push_back("--help");
    const ProgramResult help = RunProgram(argv);
    ASSERT_EQ(help.exit_code, 0) << help.err;
    EXPECT_THAT(Section(help.out, "Game"), HasSubstr("--game {classic,three}")) << argv[0];
    EXPECT_THAT(Section(help.out, "Game"), HasSubstr("--rainy P|off")) << argv[0];
    EXPECT_THAT(Section(help.out, "Network"), HasSubstr("--hidden N,...")) << argv[0];
    EXPECT_THAT(Section(help.out, "Network"), Not(HasSubstr("--game"))) << argv[0];
    EXPECT_THAT(Section(help.out, "Learning rule"), HasSubstr("--algo {a3c,a2c,vpg,impala,ppo}"))
        << argv[0];
    EXPECT_THAT(Section(help.out, "Learning rule"), HasSubstr("--entropy-beta X")) << argv[0];
    EXPECT_THAT(Section(help.out, "Run"), HasSubstr("--max-steps N")) << argv[0];
    EXPECT_THAT(Section(help.out, "Service"), HasSubstr("--max-staleness N")) << argv[0];
    EXPECT_THAT(Section(help.out, "Output"), HasSubstr("--checkpoint VALUE")) << argv[0];
  }
  const ProgramResult learner = RunProgram({kLearner, "--help"});
  EXPECT_THAT(Section(learner.out, "Service"), HasSubstr("--bind VALUE"));
  EXPECT_THAT(Section(learner.out, "Output"), HasSubstr("--log-level {debug,info,warn,error}"));
  const ProgramResult train = RunTaxi({"train", "--help"});
  EXPECT_THAT(Section(train.out, "Service"), HasSubstr("--workers N in [1, 256]"));
  const ProgramResult worker = RunProgram({kWorker, "--help"});
  ASSERT_EQ(worker.exit_code, 0) << worker.err;
  EXPECT_THAT(Section(worker.out, "Service"), HasSubstr("--connect VALUE"));
  EXPECT_THAT(Section(worker.out, "Run"), HasSubstr("--seed N"));
}

TEST(CliHelp, ValuesAreShownShortWithDefaultsAndWithoutTheSpec) {
  std::vector<std::vector<std::string>> programs = {{kLearner}, {kWorker}};
  for (const char* command :
       {"play", "model", "solve", "train", "sweep", "plot", "eval", "watch", "status", "keygen"}) {
    programs.push_back({testutil::kTaxiBinary, command});
  }
  for (std::vector<std::string> argv : programs) {
    const std::string name = argv.back();
    argv.push_back("--help");
    const ProgramResult help = RunProgram(argv);
    ASSERT_EQ(help.exit_code, 0) << name << ": " << help.err;
    for (const char* noise : {"TEXT", "FLOAT", "UINT", "INT:", "(Env:", "SPEC"}) {
      EXPECT_THAT(help.out, Not(HasSubstr(noise))) << name << "\n" << help.out;
    }
    EXPECT_THAT(help.out, HasSubstr("TAXIRL_<OPTION>")) << name;
  }
  const ProgramResult train = RunTaxi({"train", "--help"});
  EXPECT_THAT(train.out, HasSubstr("--gamma X"));
  EXPECT_THAT(train.out, HasSubstr("(default 0.99)"));
  EXPECT_THAT(train.out, HasSubstr("--time-limit N in [1, 1000000]"));
  const ProgramResult eval = RunTaxi({"eval", "--help"});
  EXPECT_THAT(eval.out, HasSubstr("(not with --policy)"));
}

TEST(CliHelp, ChoicesAreReadInAnyCase) {
  const ProgramResult lower = RunTaxi({"model", "--game", "classic", "--format", "csv"});
  const ProgramResult mixed = RunTaxi({"model", "--game", "Classic", "--format", "CSV"});
  ASSERT_EQ(mixed.exit_code, 0) << mixed.err;
  EXPECT_EQ(mixed.out, lower.out);
  // The effective options name the choice as the program writes it.
  EXPECT_THAT(mixed.err, HasSubstr("--game=classic"));

  const ProgramResult solve =
      RunTaxi({"solve", "--algo", "Q-Learning", "--game", "CLASSIC", "--json", "--quiet"});
  ASSERT_EQ(solve.exit_code, 0) << solve.err;
  EXPECT_EQ(testutil::JsonField(solve.out, "algorithm"), "q-learning");
  EXPECT_EQ(testutil::JsonField(solve.out, "game"), "classic");
  const ProgramResult rainy = RunTaxi({"model", "--rainy", "OFF", "--print-config"});
  ASSERT_EQ(rainy.exit_code, 0) << rainy.err;
  EXPECT_THAT(rainy.out, HasSubstr("rainy=\"off\""));
  const ProgramResult environment = RunTaxi({"model", "--print-config"}, {"TAXIRL_GAME=Three"});
  ASSERT_EQ(environment.exit_code, 0) << environment.err;
  EXPECT_THAT(environment.out, HasSubstr("game=\"three\""));
}

TEST(CliHelp, AMistypedChoiceOptionOrCommandGetsTheNearestName) {
  ProgramResult run = RunTaxi({"model", "--game", "clasic"});
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.err, HasSubstr("--game: required one of classic, three, got 'clasic' "
                                 "(did you mean 'classic'?)"));
  run = RunTaxi({"solve", "--algo", "q-lerning"});
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.err, HasSubstr("(did you mean 'q-learning'?)"));
  run = RunTaxi({"model"}, {"TAXIRL_GAME=thre"});
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.err, HasSubstr("(did you mean 'three'?)"));
  EXPECT_THAT(run.err, HasSubstr("(from TAXIRL_GAME=thre)"));
  // Far from every choice: no guess.
  run = RunTaxi({"model", "--game", "chess"});
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.err, HasSubstr("required one of classic, three, got 'chess'"));
  EXPECT_THAT(run.err, Not(HasSubstr("did you mean")));

  run = RunTaxi({"train", "--gama", "0.9"});
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.err, HasSubstr("--gama"));
  EXPECT_THAT(run.err, HasSubstr("(did you mean --gamma?)"));
  run = RunProgram({kLearner, "--max-step=10"});
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.err, HasSubstr("(did you mean --max-steps?)"));

  run = RunTaxi({"slove"});
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_THAT(run.err, HasSubstr("unknown command 'slove' (did you mean 'solve'?)"));
}

}  // namespace
}  // namespace taxirl
