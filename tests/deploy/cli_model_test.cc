// The `taxi` binary as a user runs it: `taxi model` output in both formats, option
// sources (command line, TAXIRL_* variables, --config), bad usage, --help, and `taxi play`
// without a terminal. Every child is killed at a deadline and always reaped: RunTaxi through
// tests/testing/program.h, PlaySession on a pseudo-terminal (tests/testing/terminal.h).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/ioctl.h>
#include <sys/wait.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "common/game/tabular_model.h"
#include "tests/testing/process.h"
#include "tests/testing/program.h"
#include "tests/testing/terminal.h"

namespace taxirl {
namespace {

constexpr const char* kTaxi = ::taxirl::testutil::kTaxiBinary;
constexpr auto kDeadline = std::chrono::seconds(60);

using RunResult = ::taxirl::testutil::ProgramResult;

// Runs `taxi args...`.
RunResult RunTaxi(const std::vector<std::string>& args,
                  const std::vector<std::string>& extra_env = {}) {
  std::vector<std::string> argv = {kTaxi};
  argv.insert(argv.end(), args.begin(), args.end());
  return ::taxirl::testutil::RunProgram(argv, extra_env, kDeadline);
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::vector<std::string> Split(const std::string& line, char separator) {
  std::vector<std::string> fields;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, separator)) fields.push_back(field);
  return fields;
}

std::string Expected(const GameConfig& config, ModelFormat format) {
  std::ostringstream out;
  WriteModel(TabularModel::Build(config), format, out);
  return out.str();
}

GameConfig Config(Game game, double p = 1.0) {
  GameConfig config;
  config.game = game;
  config.move_success_probability = p;
  return config;
}

// ---- taxi model --------------------------------------------------------------------

TEST(TaxiModelCsv, ClassicHasTheHeaderAndOneRowPerOutcome) {
  const RunResult r = RunTaxi({"model", "--game", "classic", "--format", "csv"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::vector<std::string> lines = Lines(r.out);
  ASSERT_FALSE(lines.empty());
  EXPECT_EQ(lines[0], "state,action,probability,next_state,reward,terminal");
  const TabularModel model = TabularModel::Build(Config(Game::kClassic));
  EXPECT_EQ(static_cast<int>(lines.size()) - 1, model.num_outcomes());
  EXPECT_EQ(lines.size() - 1, 3000u);  // dry classic: one outcome per (state, action)
  // Every row: 6 fields; probabilities of each (state, action) sum to 1.
  std::map<std::pair<int, int>, double> total;
  for (size_t i = 1; i < lines.size(); ++i) {
    const std::vector<std::string> f = Split(lines[i], ',');
    ASSERT_EQ(f.size(), 6u) << lines[i];
    total[{std::stoi(f[0]), std::stoi(f[1])}] += std::stod(f[2]);
  }
  EXPECT_EQ(total.size(), 3000u);
  for (const auto& [key, sum] : total) ASSERT_DOUBLE_EQ(sum, 1.0);
  // A few rows by hand: state 0 (taxi at R, passenger at R, bound for R) South -> 100;
  // state 16 (at R, aboard, bound for R) Dropoff -> 0, +20, terminal.
  EXPECT_EQ(lines[1 + 0 * 6 + 0], "0,0,1,100,-1,0");
  EXPECT_EQ(lines[1 + 16 * 6 + 5], "16,5,1,0,20,1");
  EXPECT_EQ(lines[1 + 16 * 6 + 4], "16,4,1,16,-10,0");
  EXPECT_EQ(r.out, Expected(Config(Game::kClassic), ModelFormat::kCsv));
}

TEST(TaxiModelCsv, RainyThreePassengersListsEveryOutcome) {
  const RunResult r = RunTaxi({"model", "--game=three", "--rainy", "0.8", "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.err, "");  // --quiet: no effective options
  const GameConfig config = Config(Game::kThreePassengers, 0.8);
  EXPECT_EQ(static_cast<int>(Lines(r.out).size()) - 1, TabularModel::Build(config).num_outcomes());
  EXPECT_EQ(r.out, Expected(config, ModelFormat::kCsv));
}

TEST(TaxiModelJson, ParsesWithTheExpectedShape) {
  const RunResult r = RunTaxi({"model", "--game", "classic", "--rainy", "0.8", "--format", "json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json doc = nlohmann::json::parse(r.out, nullptr, /*allow_exceptions=*/false);
  ASSERT_FALSE(doc.is_discarded()) << "not one JSON document: " << r.out;
  ASSERT_TRUE(doc.is_object());
  EXPECT_EQ(doc.at("game").get<std::string>(), "classic");
  EXPECT_TRUE(doc.at("rainy").get<bool>());
  EXPECT_EQ(doc.at("num_states").get<double>(), 500);
  EXPECT_EQ(doc.at("num_actions").get<double>(), 6);
  ASSERT_TRUE(doc.at("columns").is_array());
  EXPECT_EQ(doc.at("columns").get<std::vector<std::string>>(),
            (std::vector<std::string>{"state", "action", "probability", "next_state", "reward",
                                      "terminal"}));
  const nlohmann::json& transitions = doc.at("transitions");
  ASSERT_TRUE(transitions.is_array());
  const TabularModel model = TabularModel::Build(Config(Game::kClassic, 0.8));
  ASSERT_EQ(static_cast<int>(transitions.size()), model.num_outcomes());
  for (const nlohmann::json& t : transitions) {
    ASSERT_TRUE(t.is_array());
    ASSERT_EQ(t.size(), 6u);
  }
  // State 248 is (2,2) with passenger Y bound for R; South slips: (3,2) 0.8, (2,3) and
  // (2,1) 0.1 each, in the model's order.
  const int state = EncodeState({2, 2, 2, 0, 0});
  double south_total = 0;
  int south_rows = 0;
  for (const nlohmann::json& row : transitions) {
    if (row[0].get<double>() != state || row[1].get<double>() != static_cast<double>(kSouth)) {
      continue;
    }
    ++south_rows;
    south_total += row[2].get<double>();
    EXPECT_EQ(row[4].get<double>(), -1);
    EXPECT_FALSE(row[5].get<bool>());
    const int next = static_cast<int>(row[3].get<double>());
    if (next == EncodeState({3, 2, 2, 0, 0})) {
      EXPECT_DOUBLE_EQ(row[2].get<double>(), 0.8);
    }
  }
  EXPECT_EQ(south_rows, 3);
  EXPECT_DOUBLE_EQ(south_total, 1.0);
  EXPECT_EQ(r.out, Expected(Config(Game::kClassic, 0.8), ModelFormat::kJson));
}

// ---- option sources ----------------------------------------------------------------

TEST(TaxiOptions, TheEnvironmentVariableChoosesTheGame) {
  const RunResult r = RunTaxi({"model"}, {"TAXIRL_GAME=classic"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(Lines(r.out).size() - 1, 3000u);
  EXPECT_NE(r.err.find("--game=classic"), std::string::npos) << r.err;
  // The command line wins over the environment.
  const RunResult cli = RunTaxi({"model", "--game", "three"}, {"TAXIRL_GAME=classic"});
  ASSERT_EQ(cli.exit_code, 0) << cli.err;
  EXPECT_EQ(static_cast<int>(Lines(cli.out).size()) - 1,
            TabularModel::Build(Config(Game::kThreePassengers)).num_outcomes());
}

// A file that is removed when the test ends.
class TempFile {
 public:
  explicit TempFile(const std::string& contents) {
    char name[] = "/tmp/taxirl_cli_model_test_XXXXXX";
    const int fd = mkstemp(name);
    path_ = name;
    if (fd >= 0) {
      const ssize_t written = write(fd, contents.data(), contents.size());
      EXPECT_EQ(written, static_cast<ssize_t>(contents.size()));
      close(fd);
    }
  }
  ~TempFile() { std::remove(path_.c_str()); }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

TEST(TaxiOptions, AConfigFileSetsOptions) {
  const TempFile config("game = classic\nrainy = 0.8\nformat = csv\n");
  const RunResult r = RunTaxi({"model", "--config", config.path()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, Expected(Config(Game::kClassic, 0.8), ModelFormat::kCsv));
  EXPECT_NE(r.err.find("rainy=0.8"), std::string::npos) << r.err;
}

TEST(TaxiOptions, TheEffectiveOptionsReadBackAsAConfigFile) {
  const RunResult first = RunTaxi({"model", "--game", "classic", "--rainy", "0.5"});
  ASSERT_EQ(first.exit_code, 0) << first.err;
  // stderr is one summary line; --print-config prints every option in the config format.
  EXPECT_EQ(std::count(first.err.begin(), first.err.end(), '\n'), 1) << first.err;
  const RunResult printed =
      RunTaxi({"model", "--game", "classic", "--rainy", "0.5", "--print-config"});
  ASSERT_EQ(printed.exit_code, 0) << printed.err;
  const TempFile config(printed.out);
  const RunResult second = RunTaxi({"model", "--config", config.path()});
  ASSERT_EQ(second.exit_code, 0) << second.err;
  EXPECT_EQ(second.out, first.out);
}

// ---- bad usage and help ------------------------------------------------------------

TEST(TaxiUsage, ABadValueExitsTwoNamingTheOptionAndWhatItAccepts) {
  const RunResult format = RunTaxi({"model", "--format", "xml"});
  EXPECT_EQ(format.exit_code, 2);
  EXPECT_EQ(format.out, "");
  EXPECT_NE(format.err.find("--format"), std::string::npos) << format.err;
  EXPECT_NE(format.err.find("csv"), std::string::npos) << format.err;
  EXPECT_NE(format.err.find("json"), std::string::npos) << format.err;

  const RunResult rainy = RunTaxi({"model", "--rainy", "1.5"});
  EXPECT_EQ(rainy.exit_code, 2);
  EXPECT_NE(rainy.err.find("--rainy"), std::string::npos) << rainy.err;

  const RunResult game = RunTaxi({"model", "--game", "four"});
  EXPECT_EQ(game.exit_code, 2);
  EXPECT_NE(game.err.find("--game"), std::string::npos) << game.err;
  EXPECT_NE(game.err.find("classic"), std::string::npos) << game.err;
}

TEST(TaxiUsage, AnUnknownOptionExitsTwoNamingIt) {
  const RunResult r = RunTaxi({"model", "--bogus-option"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--bogus-option"), std::string::npos) << r.err;
}

TEST(TaxiUsage, ABadEnvironmentValueExitsTwoNamingTheOption) {
  const RunResult r = RunTaxi({"model"}, {"TAXIRL_GAME=four"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--game"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("four"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("classic"), std::string::npos) << r.err;
}

TEST(TaxiUsage, AnUnknownCommandExitsTwo) {
  const RunResult r = RunTaxi({"no-such-command"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("no-such-command"), std::string::npos) << r.err;
}

TEST(TaxiUsage, HelpExitsZero) {
  const RunResult top = RunTaxi({"--help"});
  EXPECT_EQ(top.exit_code, 0);
  EXPECT_NE(top.out.find("model"), std::string::npos);
  EXPECT_NE(top.out.find("play"), std::string::npos);
  const RunResult model = RunTaxi({"model", "--help"});
  EXPECT_EQ(model.exit_code, 0);
  EXPECT_NE(model.out.find("--format"), std::string::npos);
  EXPECT_NE(model.out.find("--game"), std::string::npos);
  const RunResult play = RunTaxi({"play", "--help"});
  EXPECT_EQ(play.exit_code, 0);
  EXPECT_NE(play.out.find("--seed"), std::string::npos);
  EXPECT_NE(play.out.find("Quit: q"), std::string::npos);
}

// ---- taxi play ---------------------------------------------------------------------

// `taxi play ...` on a fresh pseudo-terminal, as a person's terminal would run it: the
// child is a session leader with the pty as its controlling terminal, so Ctrl-C typed
// into it raises SIGINT. `size`, when given, is the terminal's window size from the start.
// The child is killed and reaped if the test did not see it end.
class PlaySession {
 public:
  explicit PlaySession(const std::vector<std::string>& args,
                       const std::vector<std::string>& extra_env = {},
                       std::optional<winsize> size = std::nullopt)
      : terminal_(size) {
    if (!terminal_.opened()) return;
    std::vector<std::string> argv = {kTaxi, "play"};
    argv.insert(argv.end(), args.begin(), args.end());
    // The terminal's colours are the test's to choose: TERM, and NO_COLOR only when given.
    std::vector<std::string> extra = extra_env;
    extra.push_back("TERM=xterm-256color");
    std::vector<std::string> env;
    for (std::string& e : ::taxirl::testutil::CleanEnvironment(extra)) {
      const bool ours = std::find(extra.begin(), extra.end(), e) != extra.end();
      const bool inherited_colour = e.rfind("TERM=", 0) == 0 || e.rfind("NO_COLOR=", 0) == 0;
      if (ours || !inherited_colour) env.push_back(std::move(e));
    }
    process_ = std::make_unique<::taxirl::testutil::BackgroundProcess>(
        argv, ::taxirl::testutil::ChildStdio::Terminal(terminal_.secondary()), env);
  }

  bool started() const { return process_ != nullptr && process_->started(); }

  // A new window size; the kernel sends the game SIGWINCH, as a terminal emulator does.
  void Resize(unsigned short rows, unsigned short columns) {
    ASSERT_TRUE(terminal_.Resize(rows, columns));
  }

  void Type(const std::string& keys) { ASSERT_TRUE(terminal_.Type(keys)); }

  // Reads the screen until `text` appears after what was seen before; false at the deadline.
  bool WaitFor(const std::string& text) {
    const auto deadline = std::chrono::steady_clock::now() + kDeadline;
    for (;;) {
      const size_t found = screen_.find(text, seen_);
      if (found != std::string::npos) {
        seen_ = found + text.size();
        return true;
      }
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0 || terminal_.Read(static_cast<int>(left.count()), &screen_) <= 0) {
        return false;
      }
    }
  }

  // Waits for the child to end, reading its output meanwhile; the wait status, or -1.
  int WaitForExit() {
    const auto deadline = std::chrono::steady_clock::now() + kDeadline;
    while (std::chrono::steady_clock::now() < deadline) {
      if (const std::optional<int> status = process_->Wait(std::chrono::seconds(0))) {
        while (terminal_.Read(0, &screen_) > 0) {
        }
        return *status;
      }
      terminal_.Read(50, &screen_);  // a poll with a timeout: wakes on output or after 50 ms
    }
    return -1;
  }

  // The terminal settings as the child left them.
  termios Settings() const { return terminal_.Settings(); }
  const std::string& screen() const { return screen_; }

 private:
  ::taxirl::testutil::PseudoTerminal terminal_;
  // Killed and reaped if the test did not see it end, before the terminal closes.
  std::unique_ptr<::taxirl::testutil::BackgroundProcess> process_;
  std::string screen_;
  size_t seen_ = 0;
};

TEST(TaxiPlay, APersonDeliversThePassengerWithArrowsAndLettersThenQuits) {
  // Seed 5 starts the taxi at (1,2), the passenger at R, bound for B. NO_COLOR: the
  // screen is plain text, so the test reads it as a person would.
  PlaySession play({"--game", "classic", "--seed", "5", "--quiet"}, {"NO_COLOR=1"});
  ASSERT_TRUE(play.started());
  ASSERT_TRUE(play.WaitFor("Steps 0 of 200")) << play.screen();
  ASSERT_TRUE(play.WaitFor("Move: arrows or w a s d")) << play.screen();
  play.Type("\x1b[Ba\x1b[D\x1b[Aw");  // down, west, west, north, north: onto R
  ASSERT_TRUE(play.WaitFor("Steps 5 of 200")) << play.screen();
  ASSERT_TRUE(play.WaitFor("|[R]:")) << play.screen();
  play.Type("p");
  ASSERT_TRUE(play.WaitFor("Passenger: in the taxi")) << play.screen();
  play.Type("ssd\x1b[Cd\x1b[Bs");  // to B
  ASSERT_TRUE(play.WaitFor("Steps 13 of 200")) << play.screen();
  ASSERT_TRUE(play.WaitFor("|{B}:")) << play.screen();
  play.Type("D");
  ASSERT_TRUE(play.WaitFor("All delivered! Final score 7 in 14 steps.")) << play.screen();
  play.Type("q");
  const int status = play.WaitForExit();
  ASSERT_TRUE(WIFEXITED(status)) << "status " << status;
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_NE(play.screen().find("taxi play: 1 game, best score 7 (seed 5)"), std::string::npos)
      << play.screen();
  const termios settings = play.Settings();
  EXPECT_TRUE(settings.c_lflag & ICANON);
  EXPECT_TRUE(settings.c_lflag & ECHO);
}

TEST(TaxiPlay, CtrlCRestoresTheTerminalAndEndsBySigint) {
  PlaySession play({"--game", "three", "--rainy", "0.8", "--seed", "9", "--quiet"});
  ASSERT_TRUE(play.started());
  ASSERT_TRUE(play.WaitFor(";43m[")) << "an empty taxi, on yellow: " << play.screen();
  ASSERT_TRUE(play.WaitFor("Delivered: 0 of 3")) << play.screen();
  ASSERT_TRUE(play.WaitFor("Move:")) << play.screen();
  // Raw mode is on: no echo and no line buffering while the game runs.
  EXPECT_FALSE(play.Settings().c_lflag & ICANON);
  EXPECT_FALSE(play.Settings().c_lflag & ECHO);
  play.Type("\x03");  // Ctrl-C: the terminal sends SIGINT to the game
  const int status = play.WaitForExit();
  ASSERT_TRUE(WIFSIGNALED(status)) << "status " << status;
  EXPECT_EQ(WTERMSIG(status), SIGINT);
  const termios settings = play.Settings();
  EXPECT_TRUE(settings.c_lflag & ICANON);
  EXPECT_TRUE(settings.c_lflag & ECHO);
  // The cursor is shown again and the alternate screen left.
  EXPECT_NE(play.screen().rfind("\x1b[?25h\x1b[?1049l"), std::string::npos);
}

TEST(TaxiPlay, NewGameStartsOverAndMovesAfterTheEndAreIgnored) {
  PlaySession play({"--game", "classic", "--seed", "5", "--time-limit", "2", "--quiet"},
                   {"NO_COLOR=1"});
  ASSERT_TRUE(play.started());
  ASSERT_TRUE(play.WaitFor("Steps 0 of 2")) << play.screen();
  play.Type("ww");
  ASSERT_TRUE(play.WaitFor("Time is up. Final score -2 in 2 steps.")) << play.screen();
  play.Type("w");  // ignored: the episode is over
  play.Type("r");
  ASSERT_TRUE(play.WaitFor("Game 2 (seed 5)   Score 0   Steps 0 of 2")) << play.screen();
  play.Type("Q");
  const int status = play.WaitForExit();
  ASSERT_TRUE(WIFEXITED(status)) << "status " << status;
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_NE(play.screen().find("taxi play: 2 games, best score -2"), std::string::npos)
      << play.screen();
}

TEST(TaxiPlay, ASmallTerminalGetsAMessageUntilEnlargedAndAWallIsSaid) {
  PlaySession play({"--game", "classic", "--seed", "5", "--quiet"}, {"NO_COLOR=1"},
                   winsize{10, 40, 0, 0});
  ASSERT_TRUE(play.started());
  ASSERT_TRUE(play.WaitFor("The terminal is 40x10; taxi play needs 52x16.")) << play.screen();
  ASSERT_TRUE(play.WaitFor("Enlarge it, or q to quit.")) << play.screen();
  EXPECT_EQ(play.screen().find("Steps 0 of 200"), std::string::npos) << "no board that scrolls";
  play.Resize(40, 120);
  ASSERT_TRUE(play.WaitFor("Steps 0 of 200")) << play.screen();
  // Seed 5 starts the taxi at (1,2), with a wall to its west.
  play.Type("a");
  ASSERT_TRUE(play.WaitFor("Steps 1 of 200")) << play.screen();
  ASSERT_TRUE(play.WaitFor("Bump! A wall is in the way west.")) << play.screen();
  play.Type("q");
  const int status = play.WaitForExit();
  ASSERT_TRUE(WIFEXITED(status)) << "status " << status;
  EXPECT_EQ(WEXITSTATUS(status), 0);
}

TEST(TaxiPlay, WithoutATerminalExitsTwoWithAClearMessage) {
  const RunResult r = RunTaxi({"play", "--game", "classic"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("not a terminal"), std::string::npos) << r.err;
  EXPECT_EQ(r.out.find('\x1b'), std::string::npos) << "no screen control codes";
}

TEST(TaxiPlay, ABadOptionIsReportedBeforeTheTerminalCheck) {
  const RunResult r = RunTaxi({"play", "--rainy", "maybe"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--rainy"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace taxirl
