// The launcher's child processes: find a program, start it, reap it without blocking,
// wait for a group with a deadline, and end the stragglers (SIGTERM, then SIGKILL),
// always reaped.
//
// A child dies with the process that started it (PR_SET_PDEATHSIG), however that process
// ends, and starts with SIGINT and SIGTERM blocked until its own stop-signal handlers are
// installed (common/process/stop_signal.h). Not thread-safe: one thread owns the children.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include "common/base/status.h"

namespace taxirl::launcher {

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

// Starts `program` with `args` (argv[1]...); the child's pid. A program that cannot be
// executed exits 127 after a message on stderr.
Result<pid_t> Spawn(const std::string& program, const std::vector<std::string>& args);

// Reaps `child` if it has exited (never blocks); true when it has.
bool Reap(ChildProcess* child);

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

}  // namespace taxirl::launcher
