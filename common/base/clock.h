// Clock: where a component reads the time, so that a test can drive it. A component that
// waits for time to pass (liveness, deadlines, rates, a drain) reads Now() from the Clock
// it was given instead of std::chrono::steady_clock, and a test gives it a clock it
// advances by hand (tests/testing/manual_clock.h): then a window of 30 ms is 30 ms of the
// test's own making, however loaded the machine.
//
// Its time points are steady_clock's, so the time-taking helpers (TokenBucket, LogLimiter,
// A2cStep) take them unchanged. Thread safety: Now() may be called from any thread.
#pragma once

#include <chrono>

namespace taxirl {

class Clock {
 public:
  using TimePoint = std::chrono::steady_clock::time_point;
  using Duration = std::chrono::steady_clock::duration;

  virtual ~Clock() = default;
  virtual TimePoint Now() const = 0;

  // std::chrono::steady_clock; lives as long as the process.
  static const Clock* Steady();
};

inline const Clock* Clock::Steady() {
  class SteadyClock final : public Clock {
   public:
    TimePoint Now() const override { return std::chrono::steady_clock::now(); }
  };
  static const SteadyClock clock;
  return &clock;
}

}  // namespace taxirl
