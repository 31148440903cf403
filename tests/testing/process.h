// The processes a test starts (a learner, its workers, a launcher, a tool, a game on a
// terminal): the one fork, exec and reap of the tests. RunProgram (program.h) runs one to
// completion on top of it.
//
// Contract of BackgroundProcess:
// - argv[0] is the program's path (not searched in PATH). The environment is `env`, by
//   default the test's without TAXIRL_* variables (CleanEnvironment).
// - Its standard streams are ChildStdio::Files (stdin /dev/null; stdout and stderr to the
//   files given, which the test reads at any time: Stdout(), Stderr()) or
//   ChildStdio::Terminal (all three on a pseudo-terminal's secondary side, which the child,
//   leading a session of its own, takes as its controlling terminal, so that Ctrl-C typed
//   into the primary side raises SIGINT in it).
// - ProcessGroup::kOwn: the child leads a process group of its own, and is killed with its
//   group (a program that starts programs of its own).
// - A program that cannot be executed is not started(): the test is told why (exec_error()).
// - The child dies with the test (PR_SET_PDEATHSIG), and the destructor kills (SIGKILL) and
//   reaps it if it is still running: no process outlives its test, also on failure.
// Not thread-safe: one thread owns a process.
//
// TestProcesses: the processes of one test and a folder of its own for their output.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace taxirl::testutil {

// The test's environment without TAXIRL_* variables (so option sources stay under the
// test's control), plus `extra` ("NAME=value"), which replaces a variable of the same name.
std::vector<std::string> CleanEnvironment(const std::vector<std::string>& extra = {});

// Polls `condition` every few milliseconds until it holds (true) or `timeout` passes.
bool WaitFor(const std::function<bool()>& condition, std::chrono::steady_clock::duration timeout);

// Where a child's standard streams go.
class ChildStdio {
 public:
  // stdin from /dev/null; stdout and stderr to these files, created or truncated.
  static ChildStdio Files(const std::filesystem::path& out, const std::filesystem::path& err);
  // stdin, stdout and stderr on the pseudo-terminal whose secondary side is `secondary`.
  static ChildStdio Terminal(const std::string& secondary);

 private:
  friend class BackgroundProcess;
  std::filesystem::path out_, err_;
  std::string terminal_;  // empty: files
};

enum class ProcessGroup {
  kTest,  // the child stays in the test's process group
  kOwn,   // the child leads a group of its own, killed as a whole
};

class BackgroundProcess {
 public:
  // Files `out` and `err`, the clean environment, the test's process group.
  BackgroundProcess(const std::vector<std::string>& argv, const std::filesystem::path& out,
                    const std::filesystem::path& err);
  BackgroundProcess(const std::vector<std::string>& argv, const ChildStdio& stdio,
                    const std::vector<std::string>& env = CleanEnvironment(),
                    ProcessGroup group = ProcessGroup::kTest);
  ~BackgroundProcess();
  BackgroundProcess(const BackgroundProcess&) = delete;
  BackgroundProcess& operator=(const BackgroundProcess&) = delete;

  // True when the program was executed; else exec_error() says why.
  bool started() const { return pid_ > 0; }
  const std::string& exec_error() const { return exec_error_; }
  pid_t pid() const { return pid_; }

  // Reaps the child if it has exited (never blocks); true when it has.
  bool Exited();
  // The wait status, once it exits within `timeout`.
  std::optional<int> Wait(std::chrono::steady_clock::duration timeout);
  // True when it exited by itself with status 0 within `timeout`.
  bool ExitsCleanly(std::chrono::steady_clock::duration timeout);
  // Sends `signal_number` to the child while it runs.
  void Signal(int signal_number);

  // What it wrote so far to the files of ChildStdio::Files ("" on a terminal).
  std::string Stdout() const;
  std::string Stderr() const;

 private:
  pid_t pid_ = -1;
  ProcessGroup group_;
  std::optional<int> status_;
  std::filesystem::path out_, err_;
  std::string exec_error_;
};

// A folder of a test's own ("taxirl-<name>-XXXXXX" in the temporary directory) and the
// processes the test starts, each writing its stdout and stderr to files of the folder named
// after its program and start order ("taxi-learner-0.out", "taxi-learner-0.err"). The
// destructor kills and reaps every process still running, then removes the folder with all
// in it. A folder that cannot be made is a test failure, and folder() is empty then.
class TestProcesses {
 public:
  explicit TestProcesses(const std::string& name);
  ~TestProcesses();
  TestProcesses(const TestProcesses&) = delete;
  TestProcesses& operator=(const TestProcesses&) = delete;

  const std::filesystem::path& folder() const { return folder_; }
  // Starts `argv` (BackgroundProcess, files in folder()); the process lives as long as this.
  BackgroundProcess* Start(const std::vector<std::string>& argv);

 private:
  std::filesystem::path folder_;
  std::vector<std::unique_ptr<BackgroundProcess>> processes_;
};

}  // namespace taxirl::testutil
