#include "tests/testing/process.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/ioctl.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <thread>

#include "tests/testing/files.h"

extern char** environ;

namespace taxirl::testutil {
namespace {

// Pointers into `storage` for execve, ending with a null.
std::vector<char*> NullTerminated(std::vector<std::string>& storage) {
  std::vector<char*> pointers;
  for (std::string& s : storage) pointers.push_back(s.data());
  pointers.push_back(nullptr);
  return pointers;
}

// The child's part between fork and exec: only async-signal-safe calls. Reports errno on
// `report` (closed by a successful exec) and exits when a step fails.
[[noreturn]] void StartChild(char* const* argv, char* const* envp, const char* terminal,
                             const char* out, const char* err, ProcessGroup group, pid_t parent,
                             int report) {
  prctl(PR_SET_PDEATHSIG, SIGKILL);  // dies with the test, whatever happens to it
  if (getppid() != parent) _exit(127);
  int in_fd, out_fd, err_fd;
  if (terminal[0] != '\0') {
    setsid();
    in_fd = out_fd = err_fd = open(terminal, O_RDWR);
    if (in_fd >= 0) ioctl(in_fd, TIOCSCTTY, 0);
  } else {
    if (group == ProcessGroup::kOwn) setpgid(0, 0);
    in_fd = open("/dev/null", O_RDONLY);
    out_fd = open(out, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    err_fd = open(err, O_WRONLY | O_CREAT | O_TRUNC, 0644);
  }
  if (in_fd >= 0 && out_fd >= 0 && err_fd >= 0 && dup2(in_fd, STDIN_FILENO) >= 0 &&
      dup2(out_fd, STDOUT_FILENO) >= 0 && dup2(err_fd, STDERR_FILENO) >= 0) {
    for (const int fd : {in_fd, out_fd, err_fd}) {
      if (fd > STDERR_FILENO) close(fd);  // the program gets the three streams, no more
    }
    execve(argv[0], argv, envp);
  }
  const int error = errno;
  (void)!write(report, &error, sizeof(error));
  _exit(127);
}

}  // namespace

std::vector<std::string> CleanEnvironment(const std::vector<std::string>& extra) {
  const auto name_of = [](const std::string& entry) { return entry.substr(0, entry.find('=')); };
  std::vector<std::string> env;
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string entry = *e;
    if (entry.rfind("TAXIRL_", 0) == 0) continue;
    bool replaced = false;
    for (const std::string& wanted : extra)
      replaced = replaced || name_of(wanted) == name_of(entry);
    if (!replaced) env.push_back(entry);
  }
  env.insert(env.end(), extra.begin(), extra.end());
  return env;
}

bool WaitFor(const std::function<bool()>& condition, std::chrono::steady_clock::duration timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!condition()) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

ChildStdio ChildStdio::Files(const std::filesystem::path& out, const std::filesystem::path& err) {
  ChildStdio stdio;
  stdio.out_ = out;
  stdio.err_ = err;
  return stdio;
}

ChildStdio ChildStdio::Terminal(const std::string& secondary) {
  ChildStdio stdio;
  stdio.terminal_ = secondary;
  return stdio;
}

BackgroundProcess::BackgroundProcess(const std::vector<std::string>& argv,
                                     const std::filesystem::path& out,
                                     const std::filesystem::path& err)
    : BackgroundProcess(argv, ChildStdio::Files(out, err)) {}

BackgroundProcess::BackgroundProcess(const std::vector<std::string>& argv, const ChildStdio& stdio,
                                     const std::vector<std::string>& env, ProcessGroup group)
    : group_(group), out_(stdio.out_), err_(stdio.err_) {
  if (argv.empty()) {
    exec_error_ = "no program given";
    return;
  }
  std::vector<std::string> argv_storage = argv, env_storage = env;
  const std::vector<char*> args = NullTerminated(argv_storage);
  const std::vector<char*> envp = NullTerminated(env_storage);
  const std::string out_path = out_.string(), err_path = err_.string();
  int report[2];
  if (pipe2(report, O_CLOEXEC) != 0) {
    exec_error_ = std::string("pipe: ") + std::strerror(errno);
    return;
  }
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid == 0) {
    StartChild(args.data(), envp.data(), stdio.terminal_.c_str(), out_path.c_str(),
               err_path.c_str(), group, parent, report[1]);
  }
  close(report[1]);
  if (pid < 0) {
    exec_error_ = std::string("fork: ") + std::strerror(errno);
    close(report[0]);
    return;
  }
  if (group == ProcessGroup::kOwn && stdio.terminal_.empty()) setpgid(pid, pid);
  int error = 0;
  ssize_t got;
  while ((got = read(report[0], &error, sizeof(error))) < 0 && errno == EINTR) {
  }
  close(report[0]);
  if (got > 0) {  // the exec failed: the child has exited or is about to
    exec_error_ = "cannot run " + argv[0] + ": " + std::strerror(error);
    while (waitpid(pid, nullptr, 0) < 0 && errno == EINTR) {
    }
    return;
  }
  pid_ = pid;
}

BackgroundProcess::~BackgroundProcess() {
  if (pid_ > 0 && !Exited()) {
    if (group_ == ProcessGroup::kOwn) kill(-pid_, SIGKILL);
    kill(pid_, SIGKILL);
    Wait(std::chrono::seconds(30));
  }
}

bool BackgroundProcess::Exited() {
  if (status_) return true;
  int status = 0;
  if (pid_ > 0 && waitpid(pid_, &status, WNOHANG) == pid_) status_ = status;
  return status_.has_value();
}

std::optional<int> BackgroundProcess::Wait(std::chrono::steady_clock::duration timeout) {
  WaitFor([this] { return Exited(); }, timeout);
  return status_;
}

bool BackgroundProcess::ExitsCleanly(std::chrono::steady_clock::duration timeout) {
  const std::optional<int> status = Wait(timeout);
  return status && WIFEXITED(*status) && WEXITSTATUS(*status) == 0;
}

void BackgroundProcess::Signal(int signal_number) {
  if (pid_ > 0 && !Exited()) kill(pid_, signal_number);
}

std::string BackgroundProcess::Stdout() const { return out_.empty() ? "" : ReadFile(out_); }

std::string BackgroundProcess::Stderr() const { return err_.empty() ? "" : ReadFile(err_); }

TestProcesses::TestProcesses(const std::string& name) {
  std::string pattern =
      (std::filesystem::temp_directory_path() / ("taxirl-" + name + "-XXXXXX")).string();
  if (mkdtemp(pattern.data()) == nullptr) {
    ADD_FAILURE() << "cannot make a folder " << pattern << ": " << std::strerror(errno);
    return;
  }
  folder_ = pattern;
}

TestProcesses::~TestProcesses() {
  processes_.clear();  // kills and reaps whatever is left, before its files go
  std::error_code ignored;
  if (!folder_.empty()) std::filesystem::remove_all(folder_, ignored);
}

BackgroundProcess* TestProcesses::Start(const std::vector<std::string>& argv) {
  const std::string name =
      (argv.empty() ? std::string("none") : std::filesystem::path(argv[0]).filename().string()) +
      "-" + std::to_string(processes_.size());
  processes_.push_back(std::make_unique<BackgroundProcess>(argv, folder_ / (name + ".out"),
                                                           folder_ / (name + ".err")));
  return processes_.back().get();
}

}  // namespace taxirl::testutil
