// The stop signals of the programs that must finish their work when stopped (taxi-learner,
// taxi-worker, taxi train and its launcher): SIGINT and SIGTERM set a flag instead of
// killing the process.
#pragma once

#include <atomic>

namespace taxirl {

// Makes SIGINT and SIGTERM set the returned flag instead of killing the process, without
// SA_RESTART, so that a wait on a socket returns at once. A launcher starts the services
// with both signals blocked (BlockStopSignalsForExec), so that a stop sent before this
// call waits for the handler; it is unblocked (and delivered) here. Call once, first thing
// in main().
std::atomic<bool>* InstallStopSignalHandlers();

// In a forked child, before exec: SIGINT and SIGTERM back to their default action and
// blocked, so that a stop stays pending until the new program's InstallStopSignalHandlers.
// Async-signal-safe.
void BlockStopSignalsForExec();

}  // namespace taxirl
