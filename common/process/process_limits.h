// Process resource limits a long-running service adjusts at start.
//
// Every idle TCP connection a peer opens costs the learner a file descriptor; with the
// usual soft limit of 1024, about a thousand of them made every checkpoint write fail
// ("Too many open files"). RaiseOpenFileLimit lifts the soft limit towards the hard one,
// which an unprivileged process may do, so that connections run out long after a
// checkpoint's two descriptors (the temporary file and its folder) would.
#pragma once

#include <cstdint>

#include "common/base/status.h"

namespace taxirl {

// Raises the soft RLIMIT_NOFILE to min(`wanted`, the hard limit) when it is lower; never
// lowers it. Returns the soft limit in force afterwards.
Result<uint64_t> RaiseOpenFileLimit(uint64_t wanted);

// What the learner asks for: plenty for thousands of workers, far below typical hard limits.
inline constexpr uint64_t kWantedOpenFiles = 65536;

// Descriptors the learner keeps out of its connections' reach: a checkpoint write (the
// temporary file and its folder), the metrics and log files, the dashboard's listener and
// its threads' connections, and ZeroMQ's own (a mailbox per socket and thread). The
// learner caps its connections at the soft limit less this (ZmqServerOptions).
inline constexpr uint64_t kReservedFileDescriptors = 64;

}  // namespace taxirl
