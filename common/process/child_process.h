// Child processes, the one fork and exec of the programs: find a program, start it, reap it
// without blocking or wait for it, wait for a group with a deadline, and end the stragglers
// (SIGTERM, then SIGKILL), always reaped. The launcher of `taxi train` starts the services
// with it, `taxi plot` its drawing tools.
//
// A child dies with the process that started it (PR_SET_PDEATHSIG), however that process
// ends. Not thread-safe: one thread owns the children.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include "common/base/status.h"

namespace taxirl {

struct ChildProcess {
  std::string name;           // how messages name it: "taxi-worker 3"
  pid_t pid = -1;             // -1: not started
  std::optional<int> status;  // the wait status once reaped
};

// The executable `name`: in `program_dir` when it is not empty, else beside the running
// program or in its build tree's `build_folder` (../learner/taxi-learner); "" when none is
// there.
std::string FindProgram(const std::string& program_dir, const std::string& name,
                        const std::string& build_folder);

// What a child is, which says how it starts.
enum class ChildKind {
  // One of our services (taxi-learner, taxi-worker): it writes to this process's stdout and
  // stderr, and starts with SIGINT and SIGTERM blocked until its own stop-signal handlers are
  // installed (common/process/stop_signal.h), so that an early stop is not lost.
  kService,
  // A tool (gnuplot, chromium) whose chatter is not the user's business: its stdout and
  // stderr go to /dev/null, and its failure shows in its exit status.
  kTool,
};

// Starts `program` (looked up on PATH when it has no '/') with `args` (argv[1]...); the
// child's pid. A program that cannot be executed exits 127 after a message on stderr.
Result<pid_t> Spawn(const std::string& program, const std::vector<std::string>& args,
                    ChildKind kind = ChildKind::kService);

// Reaps `child` if it has exited (never blocks); true when it has.
bool Reap(ChildProcess* child);

// Blocks until `child` has exited, and reaps it.
void Wait(ChildProcess* child);

// Reaps until every child in `children` has exited (true) or `deadline` passes (false).
bool WaitAll(const std::vector<ChildProcess*>& children,
             std::chrono::steady_clock::time_point deadline);

// Ends every child still running: SIGTERM, after `grace` SIGKILL; returns once all are
// reaped.
void Terminate(const std::vector<ChildProcess*>& children, std::chrono::seconds grace);

// True when `child` has been reaped and exited with status 0.
bool ExitedCleanly(const ChildProcess& child);

// "exit 3", "signal Killed": a wait status for a message.
std::string DescribeWaitStatus(int status);

}  // namespace taxirl
