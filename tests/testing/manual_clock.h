// ManualClock: a Clock (common/base/clock.h) that moves only when the test says so, so
// that a deadline, a liveness window or a rate is crossed at the line of the test that
// crosses it, never by the machine's load. Test support only.
//
// It starts at an arbitrary point well after the clock's epoch (a default-constructed
// time point is never "now"). With a tick, every reading also moves it on by the tick: a
// loop that waits for time to pass (a drain) then ends after a known number of readings.
//
// Thread safety: Now(), Advance() and set_tick() may be called from any thread.
#pragma once

#include <atomic>
#include <chrono>

#include "common/base/clock.h"

namespace taxirl::testutil {

class ManualClock final : public Clock {
 public:
  TimePoint Now() const override {
    const int64_t tick = tick_ns_.load();
    return TimePoint(std::chrono::nanoseconds(now_ns_.fetch_add(tick) + tick));
  }

  void Advance(std::chrono::nanoseconds by) { now_ns_ += by.count(); }
  // Every later reading moves the clock on by `tick` (0: it moves only by Advance).
  void set_tick(std::chrono::nanoseconds tick) { tick_ns_ = tick.count(); }

 private:
  static constexpr int64_t kStart = std::chrono::nanoseconds(std::chrono::hours(1)).count();
  mutable std::atomic<int64_t> now_ns_{kStart};
  std::atomic<int64_t> tick_ns_{0};
};

}  // namespace taxirl::testutil
