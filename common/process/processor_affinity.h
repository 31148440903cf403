// Pinning a process to one processor. On the 2-core VMs this project is measured on, a
// wake-up of a thread on the other processor costs several times one on the same processor
// (bench/platform_bench.cc), and a ZeroMQ round trip is several wake-ups on each side, so
// `taxi train --workers N` places each process on a processor of its own where it can.
#pragma once

#include "common/base/status.h"

namespace taxirl {

// The processors this process may run on (its affinity mask), at least 1.
int AllowedProcessorCount();

// Pins the calling thread, and every thread it starts afterwards, to the index-th of the
// allowed processors (0-based). Call it before any thread is started (ZeroMQ's I/O
// thread included) so that the whole process follows.
Status PinToProcessor(int index);

}  // namespace taxirl
