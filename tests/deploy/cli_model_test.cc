// The `taxi` binary as a user runs it: `taxi model` output in both formats, option
// sources (command line, TAXIRL_* variables, --config), bad usage, --help, and `taxi play`
// without a terminal. Every child is killed at a deadline and always reaped: RunTaxi through
// tests/testing/program.h, PlaySession on a pseudo-terminal.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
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
#include <optional>
#include <sstream>
#include <string>
#include <variant>
#include <vector>

#include "common/game/tabular_model.h"
#include "tests/testing/program.h"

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

// ---- a small JSON reader, enough to check the shape of `taxi model --format json` ----

struct Json;
using JsonArray = std::vector<Json>;
using JsonObject = std::map<std::string, Json>;
struct Json {
  std::variant<std::nullptr_t, bool, double, std::string, JsonArray, JsonObject> value;
  bool is_array() const { return std::holds_alternative<JsonArray>(value); }
  bool is_object() const { return std::holds_alternative<JsonObject>(value); }
  const JsonArray& array() const { return std::get<JsonArray>(value); }
  const JsonObject& object() const { return std::get<JsonObject>(value); }
  double number() const { return std::get<double>(value); }
  bool boolean() const { return std::get<bool>(value); }
  const std::string& string() const { return std::get<std::string>(value); }
};

class JsonParser {
 public:
  explicit JsonParser(const std::string& text) : text_(text) {}

  // Nullopt-like: sets error() on malformed input.
  Json ParseDocument() {
    Json value = ParseValue();
    SkipSpace();
    if (pos_ != text_.size()) Fail("trailing characters");
    return value;
  }
  const std::string& error() const { return error_; }

 private:
  void Fail(const std::string& what) {
    if (error_.empty()) error_ = what + " at offset " + std::to_string(pos_);
    pos_ = text_.size();
  }
  void SkipSpace() {
    while (pos_ < text_.size() && std::isspace(static_cast<unsigned char>(text_[pos_]))) ++pos_;
  }
  bool Consume(char c) {
    SkipSpace();
    if (pos_ < text_.size() && text_[pos_] == c) {
      ++pos_;
      return true;
    }
    return false;
  }
  Json ParseValue() {
    SkipSpace();
    if (pos_ >= text_.size()) {
      Fail("unexpected end");
      return {};
    }
    const char c = text_[pos_];
    if (c == '{') return ParseObject();
    if (c == '[') return ParseArray();
    if (c == '"') return Json{ParseString()};
    if (text_.compare(pos_, 4, "true") == 0) return pos_ += 4, Json{true};
    if (text_.compare(pos_, 5, "false") == 0) return pos_ += 5, Json{false};
    if (text_.compare(pos_, 4, "null") == 0) return pos_ += 4, Json{nullptr};
    const char* begin = text_.c_str() + pos_;
    char* end = nullptr;
    const double number = std::strtod(begin, &end);
    if (end == begin) {
      Fail("not a value");
      return {};
    }
    pos_ += static_cast<size_t>(end - begin);
    return Json{number};
  }
  std::string ParseString() {
    std::string s;
    ++pos_;  // opening quote
    while (pos_ < text_.size() && text_[pos_] != '"') {
      if (text_[pos_] == '\\') ++pos_;  // the model writes no escapes beyond \" and \\.
      s += text_[pos_++];
    }
    if (!Consume('"')) Fail("unterminated string");
    return s;
  }
  Json ParseArray() {
    JsonArray array;
    ++pos_;
    if (Consume(']')) return Json{std::move(array)};
    do {
      array.push_back(ParseValue());
    } while (Consume(','));
    if (!Consume(']')) Fail("expected ] or ,");
    return Json{std::move(array)};
  }
  Json ParseObject() {
    JsonObject object;
    ++pos_;
    if (Consume('}')) return Json{std::move(object)};
    do {
      SkipSpace();
      if (pos_ >= text_.size() || text_[pos_] != '"') {
        Fail("expected a key");
        break;
      }
      std::string key = ParseString();
      if (!Consume(':')) Fail("expected :");
      object[key] = ParseValue();
    } while (Consume(','));
    if (!Consume('}')) Fail("expected } or ,");
    return Json{std::move(object)};
  }

  const std::string& text_;
  size_t pos_ = 0;
  std::string error_;
};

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
  JsonParser parser(r.out);
  const Json doc = parser.ParseDocument();
  ASSERT_EQ(parser.error(), "");
  ASSERT_TRUE(doc.is_object());
  const JsonObject& o = doc.object();
  EXPECT_EQ(o.at("game").string(), "classic");
  EXPECT_TRUE(o.at("rainy").boolean());
  EXPECT_EQ(o.at("num_states").number(), 500);
  EXPECT_EQ(o.at("num_actions").number(), 6);
  ASSERT_TRUE(o.at("columns").is_array());
  std::vector<std::string> columns;
  for (const Json& c : o.at("columns").array()) columns.push_back(c.string());
  EXPECT_EQ(columns, (std::vector<std::string>{"state", "action", "probability", "next_state",
                                               "reward", "terminal"}));
  const JsonArray& transitions = o.at("transitions").array();
  const TabularModel model = TabularModel::Build(Config(Game::kClassic, 0.8));
  ASSERT_EQ(static_cast<int>(transitions.size()), model.num_outcomes());
  for (const Json& t : transitions) ASSERT_EQ(t.array().size(), 6u);
  // State 248 is (2,2) with passenger Y bound for R; South slips: (3,2) 0.8, (2,3) and
  // (2,1) 0.1 each, in the model's order.
  const int state = EncodeState({2, 2, 2, 0, 0});
  double south_total = 0;
  int south_rows = 0;
  for (const Json& t : transitions) {
    const JsonArray& row = t.array();
    if (row[0].number() != state || row[1].number() != static_cast<double>(kSouth)) continue;
    ++south_rows;
    south_total += row[2].number();
    EXPECT_EQ(row[4].number(), -1);
    EXPECT_FALSE(row[5].boolean());
    const int next = static_cast<int>(row[3].number());
    if (next == EncodeState({3, 2, 2, 0, 0})) {
      EXPECT_DOUBLE_EQ(row[2].number(), 0.8);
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
// The destructor kills and reaps the child if the test did not.
class PlaySession {
 public:
  explicit PlaySession(const std::vector<std::string>& args,
                       const std::vector<std::string>& extra_env = {},
                       std::optional<winsize> size = std::nullopt) {
    primary_ = posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
    if (primary_ < 0 || grantpt(primary_) != 0 || unlockpt(primary_) != 0) return;
    if (size && ioctl(primary_, TIOCSWINSZ, &*size) != 0) return;
    const char* name = ptsname(primary_);
    if (name == nullptr) return;
    const std::string secondary_name = name;
    std::vector<std::string> argv_storage = {kTaxi, "play"};
    argv_storage.insert(argv_storage.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (std::string& a : argv_storage) argv.push_back(a.data());
    argv.push_back(nullptr);
    std::vector<std::string> extra = extra_env;
    extra.push_back("TERM=xterm-256color");
    std::vector<std::string> env_storage = ::taxirl::testutil::CleanEnvironment(extra);
    std::vector<char*> envp;
    for (std::string& e : env_storage) {
      const bool ours = std::find(extra.begin(), extra.end(), e) != extra.end();
      const bool inherited_colour = e.rfind("TERM=", 0) == 0 || e.rfind("NO_COLOR=", 0) == 0;
      if (ours || !inherited_colour) envp.push_back(e.data());
    }
    envp.push_back(nullptr);
    pid_ = fork();
    if (pid_ == 0) {  // the child: only async-signal-safe calls until exec
      setsid();
      const int secondary = open(secondary_name.c_str(), O_RDWR);
      if (secondary < 0) _exit(127);
      ioctl(secondary, TIOCSCTTY, 0);
      dup2(secondary, STDIN_FILENO);
      dup2(secondary, STDOUT_FILENO);
      dup2(secondary, STDERR_FILENO);
      if (secondary > STDERR_FILENO) close(secondary);
      execve(kTaxi, argv.data(), envp.data());
      _exit(127);
    }
  }
  ~PlaySession() {
    if (pid_ > 0 && !reaped_) {
      kill(pid_, SIGKILL);
      int status;
      waitpid(pid_, &status, 0);
    }
    if (primary_ >= 0) close(primary_);
  }

  bool started() const { return pid_ > 0 && primary_ >= 0; }

  // A new window size; the kernel sends the game SIGWINCH, as a terminal emulator does.
  void Resize(unsigned short rows, unsigned short columns) {
    const winsize size{rows, columns, 0, 0};
    ASSERT_EQ(ioctl(primary_, TIOCSWINSZ, &size), 0);
  }

  void Type(const std::string& keys) {
    ASSERT_EQ(write(primary_, keys.data(), keys.size()), static_cast<ssize_t>(keys.size()));
  }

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
      if (left.count() <= 0 || !ReadSome(static_cast<int>(left.count()))) return false;
    }
  }

  // Waits for the child to end, reading its output meanwhile; the wait status, or -1.
  int WaitForExit() {
    const auto deadline = std::chrono::steady_clock::now() + kDeadline;
    while (std::chrono::steady_clock::now() < deadline) {
      int status = 0;
      const pid_t done = waitpid(pid_, &status, WNOHANG);
      if (done == pid_) {
        reaped_ = true;
        while (ReadSome(0)) {
        }
        return status;
      }
      ReadSome(50);  // a poll with a timeout: wakes on output or after 50 ms
    }
    return -1;
  }

  // The terminal settings as the child left them.
  termios Settings() const {
    termios t{};
    tcgetattr(primary_, &t);
    return t;
  }
  const std::string& screen() const { return screen_; }

 private:
  bool ReadSome(int timeout_ms) {
    pollfd fd = {primary_, POLLIN, 0};
    if (poll(&fd, 1, timeout_ms) <= 0) return false;
    char buffer[4096];
    const ssize_t n = read(primary_, buffer, sizeof(buffer));
    if (n <= 0) return false;  // EIO once the child has closed the terminal
    screen_.append(buffer, static_cast<size_t>(n));
    return true;
  }

  int primary_ = -1;
  pid_t pid_ = -1;
  bool reaped_ = false;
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
