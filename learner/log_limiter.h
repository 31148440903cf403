// LogLimiter: log lines about peers at most one per period (issue 11 row 8: a flood of
// registrations wrote 40,000 lines in 10 s). The first line of a burst is logged; the
// next one logged says how many were left out since, so nothing is hidden, only counted.
//
// Time comes from the caller. Thread safety: not thread-safe; one owner.
#pragma once

#include <chrono>
#include <cstdint>
#include <optional>

namespace taxirl {

class LogLimiter {
 public:
  using Clock = std::chrono::steady_clock;

  explicit LogLimiter(Clock::duration period = std::chrono::seconds(1)) : period_(period) {}

  // Whether a line may be logged at `now`. When it may, *suppressed is the number of lines
  // left out since the last one logged (and the count starts again); otherwise the line is
  // counted as left out.
  bool Allow(Clock::time_point now, int64_t* suppressed) {
    if (logged_ && now - *logged_ < period_) {
      ++suppressed_;
      return false;
    }
    logged_ = now;
    *suppressed = suppressed_;
    suppressed_ = 0;
    return true;
  }

 private:
  Clock::duration period_;
  std::optional<Clock::time_point> logged_;
  int64_t suppressed_ = 0;
};

}  // namespace taxirl
