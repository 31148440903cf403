#include "common/process/child_process.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <thread>

#include "common/process/stop_signal.h"

namespace taxirl {
namespace {

using Clock = std::chrono::steady_clock;

// How often WaitAll looks again: short against the graces, cheap for the CPU.
constexpr std::chrono::milliseconds kReapPeriod{10};
// After SIGKILL nothing can delay an exit for long; this only bounds a kernel stuck in I/O.
constexpr std::chrono::hours kKilledWait{1};

void SignalAll(const std::vector<ChildProcess*>& children, int signal_number) {
  for (ChildProcess* child : children) {
    if (!Reap(child)) kill(child->pid, signal_number);
  }
}

}  // namespace

std::string FindProgram(const std::string& program_dir, const std::string& name,
                        const std::string& build_folder) {
  std::vector<std::filesystem::path> candidates;
  if (!program_dir.empty()) {
    candidates.push_back(std::filesystem::path(program_dir) / name);
  } else {
    std::error_code error;
    const auto self = std::filesystem::read_symlink("/proc/self/exe", error);
    if (!error) {
      candidates.push_back(self.parent_path() / name);
      candidates.push_back(self.parent_path().parent_path() / build_folder / name);
    }
  }
  for (const auto& candidate : candidates) {
    if (access(candidate.c_str(), X_OK) == 0) return candidate.string();
  }
  return "";
}

Result<pid_t> Spawn(const std::string& program, const std::vector<std::string>& args,
                    ChildKind kind) {
  std::vector<char*> argv;
  argv.push_back(const_cast<char*>(program.c_str()));
  for (const std::string& arg : args) argv.push_back(const_cast<char*>(arg.c_str()));
  argv.push_back(nullptr);
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) return Status::IoError("fork: " + std::string(std::strerror(errno)));
  if (pid == 0) {
    // The child dies with its parent, however the parent ends.
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != parent) _exit(127);
    if (kind == ChildKind::kService) {
      // An early Ctrl-C must not kill the program before it can tell its workers.
      BlockStopSignalsForExec();
    } else {
      const int null = open("/dev/null", O_WRONLY);
      dup2(null, STDOUT_FILENO);
      dup2(null, STDERR_FILENO);
    }
    execvp(program.c_str(), argv.data());
    std::fprintf(stderr, "taxi: cannot run %s: %s\n", program.c_str(), std::strerror(errno));
    _exit(127);
  }
  return pid;
}

bool Reap(ChildProcess* child) {
  if (child->status) return true;
  int status = 0;
  const pid_t done = waitpid(child->pid, &status, WNOHANG);
  if (done == child->pid) child->status = status;
  return child->status.has_value();
}

void Wait(ChildProcess* child) {
  if (child->status) return;
  int status = 0;
  pid_t done;
  while ((done = waitpid(child->pid, &status, 0)) < 0 && errno == EINTR) {
  }
  if (done == child->pid) child->status = status;
}

bool WaitAll(const std::vector<ChildProcess*>& children, Clock::time_point deadline) {
  while (true) {
    bool all = true;
    for (ChildProcess* child : children) all = Reap(child) && all;
    if (all) return true;
    if (Clock::now() >= deadline) return false;
    std::this_thread::sleep_for(kReapPeriod);
  }
}

void Terminate(const std::vector<ChildProcess*>& children, std::chrono::seconds grace) {
  SignalAll(children, SIGTERM);
  if (WaitAll(children, Clock::now() + grace)) return;
  SignalAll(children, SIGKILL);
  WaitAll(children, Clock::now() + kKilledWait);
}

bool ExitedCleanly(const ChildProcess& child) {
  return child.status && WIFEXITED(*child.status) && WEXITSTATUS(*child.status) == 0;
}

std::string DescribeWaitStatus(int status) {
  if (WIFEXITED(status)) return "exit " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return std::string("signal ") + strsignal(WTERMSIG(status));
  return "status " + std::to_string(status);
}

}  // namespace taxirl
