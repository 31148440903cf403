// Lowering a process's scheduling priority. `taxi train --workers N` runs the workers a
// few steps below the learner: where processes share a processor, a push that arrives
// then wakes the learner at once instead of waiting for the worker's time slice, and the
// workers stop waiting on it (bench/RESULTS.md, "Workers that yield to the learner").
#pragma once

#include "common/base/status.h"

namespace taxirl {

// Adds `steps` (0-19) to the calling thread's niceness, and so to every thread it starts
// afterwards. Call it before any thread is started (ZeroMQ's I/O thread included) so that
// the whole process follows. 0 changes nothing.
Status LowerPriority(int steps);

}  // namespace taxirl
