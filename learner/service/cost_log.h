// CostLog: what serving the run cost, logged once at its end: the pushes, the seconds since
// the first worker registered, the CPU time of the whole process in that time (every
// thread: ZeroMQ's I/O threads and the check thread too, from getrusage), the CPU per
// push, the exact checks' share of the run and the workers left out of a2c steps.
//
// Time comes from the caller. Not thread-safe: one owner.
#pragma once

#include <optional>

#include "common/base/clock.h"
#include "learner/training/training_stats.h"

namespace taxirl {

class CostLog {
 public:
  // The run's cost starts counting at `now` (the first registration); later calls do
  // nothing.
  void Start(Clock::TimePoint now);
  // Logs the cost of the run so far (`stats` at `now`).
  void Log(const TrainingStats& stats, Clock::TimePoint now) const;

 private:
  std::optional<Clock::TimePoint> started_;
  double cpu_seconds_at_start_ = 0.0;
};

}  // namespace taxirl
