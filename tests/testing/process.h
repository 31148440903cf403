// A program a test runs in the background while it talks to it (a learner, its workers, a
// launcher): the counterpart of RunProgram (program.h) for processes that outlive a call.
//
// Contract of BackgroundProcess:
// - argv[0] is the program's path; stdin is /dev/null; stdout and stderr go to the files
//   given, which the test reads at any time (Stdout(), Stderr()).
// - The environment is the test's without TAXIRL_* variables (CleanEnvironment).
// - The child dies with the test (PR_SET_PDEATHSIG), and the destructor kills (SIGKILL) and
//   reaps it if it is still running: no process outlives its test, also on failure.
#ifndef TAXIRL_TESTS_TESTING_PROCESS_H_
#define TAXIRL_TESTS_TESTING_PROCESS_H_

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "tests/testing/program.h"

namespace taxirl::testutil {

// Polls `condition` every few milliseconds until it holds (true) or `timeout` passes.
inline bool WaitFor(const std::function<bool()>& condition,
                    std::chrono::steady_clock::duration timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!condition()) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

inline std::string ReadWholeFile(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

class BackgroundProcess {
 public:
  BackgroundProcess(const std::vector<std::string>& argv, const std::filesystem::path& out,
                    const std::filesystem::path& err)
      : out_(out), err_(err) {
    std::vector<std::string> env_storage = CleanEnvironment();
    std::vector<char*> env;
    for (std::string& e : env_storage) env.push_back(e.data());
    env.push_back(nullptr);
    std::vector<std::string> argv_storage = argv;
    std::vector<char*> args;
    for (std::string& a : argv_storage) args.push_back(a.data());
    args.push_back(nullptr);
    const pid_t parent = getpid();
    pid_ = fork();
    if (pid_ == 0) {
      prctl(PR_SET_PDEATHSIG, SIGKILL);
      if (getppid() != parent) _exit(127);
      const int in_fd = open("/dev/null", O_RDONLY);
      const int out_fd = open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      const int err_fd = open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      dup2(in_fd, STDIN_FILENO);
      dup2(out_fd, STDOUT_FILENO);
      dup2(err_fd, STDERR_FILENO);
      execve(args[0], args.data(), env.data());
      _exit(127);
    }
  }
  ~BackgroundProcess() {
    if (pid_ > 0 && !Exited()) {
      kill(pid_, SIGKILL);
      Wait(std::chrono::seconds(30));
    }
  }
  BackgroundProcess(const BackgroundProcess&) = delete;
  BackgroundProcess& operator=(const BackgroundProcess&) = delete;

  bool started() const { return pid_ > 0; }
  pid_t pid() const { return pid_; }
  bool Exited() {
    if (status_) return true;
    int status = 0;
    if (pid_ > 0 && waitpid(pid_, &status, WNOHANG) == pid_) status_ = status;
    return status_.has_value();
  }
  // The wait status, once it exits within `timeout`.
  std::optional<int> Wait(std::chrono::steady_clock::duration timeout) {
    WaitFor([this] { return Exited(); }, timeout);
    return status_;
  }
  // True when it exited by itself with status 0 within `timeout`.
  bool ExitsCleanly(std::chrono::steady_clock::duration timeout) {
    const std::optional<int> status = Wait(timeout);
    return status && WIFEXITED(*status) && WEXITSTATUS(*status) == 0;
  }
  void Signal(int signal_number) {
    if (pid_ > 0 && !Exited()) kill(pid_, signal_number);
  }
  std::string Stdout() const { return ReadWholeFile(out_); }
  std::string Stderr() const { return ReadWholeFile(err_); }

 private:
  pid_t pid_ = -1;
  std::optional<int> status_;
  std::filesystem::path out_, err_;
};

}  // namespace taxirl::testutil

#endif  // TAXIRL_TESTS_TESTING_PROCESS_H_
