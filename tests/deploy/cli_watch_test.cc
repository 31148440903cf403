// `taxi watch` on a tabular policy from `taxi solve --out`, in another rain, with the
// agent's view of each state, and its keys on a real pseudo-terminal (pause, one step,
// quit).
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <regex>
#include <string>
#include <vector>

#include "tests/testing/process.h"
#include "tests/testing/program.h"
#include "tests/testing/terminal.h"

namespace {

using ::taxirl::testutil::BackgroundProcess;
using ::taxirl::testutil::ChildStdio;
using ::taxirl::testutil::CleanEnvironment;
using ::taxirl::testutil::kTaxiBinary;
using ::taxirl::testutil::ProgramResult;
using ::taxirl::testutil::PseudoTerminal;
using ::taxirl::testutil::RunProgram;
using ::testing::HasSubstr;
using Clock = std::chrono::steady_clock;

int CountOf(const std::string& text, const std::string& what) {
  int count = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++count;
  return count;
}

class CliWatchTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (std::filesystem::temp_directory_path() / "taxi-watch-XXXXXX").string();
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    folder_ = pattern;
    policy_ = (folder_ / "v.csv").string();
    const ProgramResult solve =
        RunProgram({kTaxiBinary, "solve", "--quiet", "--algo", "value-iteration", "--game",
                    "classic", "--out", policy_});
    ASSERT_EQ(solve.exit_code, 0) << solve.err;
  }
  void TearDown() override { std::filesystem::remove_all(folder_); }

  std::filesystem::path folder_;
  std::string policy_;
};

TEST_F(CliWatchTest, DrivesATabularPolicyFromSolveAndShowsItsValueAndActions) {
  const ProgramResult r = RunProgram({kTaxiBinary, "watch", "--quiet", "--policy", policy_,
                                      "--delay-ms", "0", "--episodes", "3", "--seed", "4"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("tabular policy " + policy_ + " on classic, dry roads"));
  // The optimal policy delivers every passenger.
  EXPECT_EQ(CountOf(r.out, "steps, delivered\n"), 3) << r.out;
  // Below each frame: V(s) from the file and the policy's (deterministic) probabilities.
  EXPECT_THAT(r.out, ::testing::ContainsRegex("V\\(s\\) -?[0-9]+\\.[0-9][0-9]; the policy here:"));
  EXPECT_THAT(r.out, HasSubstr("1.000  <- most likely"));
  EXPECT_EQ(CountOf(r.out, "the policy here:"), CountOf(r.out, "episode 1 of 3\n") +
                                                    CountOf(r.out, "episode 2 of 3\n") +
                                                    CountOf(r.out, "episode 3 of 3\n"));
}

TEST_F(CliWatchTest, RainyDrivesTheSamePolicyInTheRain) {
  const ProgramResult r = RunProgram({kTaxiBinary, "watch", "--quiet", "--policy", policy_,
                                      "--rainy", "0.8", "--delay-ms", "0", "--episodes", "2"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("rainy p=0.8"));
  EXPECT_THAT(r.out, HasSubstr("mean return over 2 episodes"));
}

TEST_F(CliWatchTest, NeedsExactlyOneAgentAndAPolicyFileOfAGame) {
  ProgramResult r = RunProgram({kTaxiBinary, "watch", "--quiet"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--checkpoint, --policy: required one of them"));
  const std::string short_file = (folder_ / "short.csv").string();
  std::ofstream(short_file) << "state,action\n0,1\n1,2\n";
  r = RunProgram({kTaxiBinary, "watch", "--quiet", "--policy", short_file});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err,
              HasSubstr("required one row per state of a game (500: classic, 1500: three), got 2"));
  r = RunProgram({kTaxiBinary, "watch", "--quiet", "--policy", policy_, "--rainy", "1.5"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_THAT(r.err, HasSubstr("--rainy"));
}

// The program on a pseudo-terminal: what it wrote so far, keys typed into it, and its end.
class OnTerminal {
 public:
  explicit OnTerminal(const std::vector<std::string>& argv) : terminal_(winsize{40, 120, 0, 0}) {
    if (terminal_.opened()) {
      process_ = std::make_unique<BackgroundProcess>(
          argv, ChildStdio::Terminal(terminal_.secondary()), CleanEnvironment({"TERM=xterm"}));
    }
  }
  bool started() const { return process_ != nullptr && process_->started(); }
  void Type(char key) { ASSERT_TRUE(terminal_.Type(std::string(1, key))); }
  // Reads until `text` has appeared `count` times in the output, or the deadline.
  bool WaitFor(const std::string& text, int count, std::chrono::seconds timeout) {
    const auto deadline = Clock::now() + timeout;
    while (CountOf(output_, text) < count) {
      if (Clock::now() >= deadline) return false;
      if (!ReadSome(50)) return CountOf(output_, text) >= count;  // the terminal closed
    }
    return true;
  }
  // The exit status once it exits within `timeout`, with everything it wrote read.
  std::optional<int> Exit(std::chrono::seconds timeout) {
    const auto deadline = Clock::now() + timeout;
    while (!status_ && Clock::now() < deadline) {
      ReadSome(50);
      status_ = process_->Wait(std::chrono::seconds(0));
    }
    while (status_ && ReadSome(50)) {
    }
    return status_;
  }
  const std::string& output() const { return output_; }

 private:
  // Waits up to `ms` for output and appends it; false once the terminal is closed (EOF or
  // EIO after the program exited) or nothing came in time after it exited.
  bool ReadSome(int ms) {
    const int read = terminal_.Read(ms, &output_);
    return read == 0 ? !status_ : read > 0;
  }

  PseudoTerminal terminal_;
  std::unique_ptr<BackgroundProcess> process_;  // killed and reaped before the terminal closes
  std::string output_;
  std::optional<int> status_;
};

TEST_F(CliWatchTest, OnATerminalSpacePausesNStepsAndQQuits) {
  // A minute between frames: only the keys move it on within the test's time.
  OnTerminal watch({kTaxiBinary, "watch", "--quiet", "--policy", policy_, "--delay-ms", "60000"});
  ASSERT_TRUE(watch.started());
  const std::string keys_line = "keys: space pause/go on, n one step (paused), q quit";
  ASSERT_TRUE(watch.WaitFor(keys_line, 1, std::chrono::seconds(60))) << watch.output();
  watch.Type(' ');
  ASSERT_TRUE(watch.WaitFor("paused: n one step", 1, std::chrono::seconds(30))) << watch.output();
  watch.Type('n');
  ASSERT_TRUE(watch.WaitFor(keys_line, 2, std::chrono::seconds(30))) << watch.output();
  watch.Type('n');
  ASSERT_TRUE(watch.WaitFor(keys_line, 3, std::chrono::seconds(30))) << watch.output();
  watch.Type('q');
  const std::optional<int> status = watch.Exit(std::chrono::seconds(30));
  ASSERT_TRUE(status.has_value()) << watch.output();
  EXPECT_TRUE(WIFEXITED(*status) && WEXITSTATUS(*status) == 0) << watch.output();
  // Two steps were taken, then the episode was stopped; the terminal was given back.
  EXPECT_THAT(watch.output(), HasSubstr("episode 1: return -2 in 2 steps, stopped"));
  EXPECT_THAT(watch.output(), HasSubstr("\x1b[?1049l"));
  // On a terminal the view of the state stands beside the map.
  EXPECT_THAT(watch.output(), ::testing::ContainsRegex("---[^\n]*    V\\(s\\) "));
}

}  // namespace
