// LogLimiter: the one rate limit of repeated log lines, at most `burst` per period. Unlimited,
// a flood of registrations writes tens of thousands of lines in seconds, and so does a worker
// whose every gradient is refused (a line per push), a client retrying a refused handshake or
// a progress line redrawn every 250 ms into a log file. A real fleet's few lines all show; in
// a flood the first `burst` of each period are logged, and the next one logged says how many
// were left out since (or a count the caller keeps), so nothing is hidden, only counted. With
// a burst of 1 it logs the first line, then at most one a period, `period` after the last.
//
// Time comes from the caller. Thread safety: not thread-safe; one owner.
#pragma once

#include <chrono>
#include <cstdint>

namespace taxirl {

class LogLimiter {
 public:
  using Clock = std::chrono::steady_clock;

  explicit LogLimiter(Clock::duration period = std::chrono::seconds(1), int burst = 10)
      : period_(period), burst_(burst) {}

  // Whether a line may be logged at `now`. When it may, *suppressed (unless null) is the
  // number of lines left out since the last one logged (and that count starts again);
  // otherwise the line is counted as left out.
  bool Allow(Clock::time_point now, int64_t* suppressed = nullptr) {
    if (!started_ || now - period_start_ >= period_) {
      started_ = true;
      period_start_ = now;
      logged_in_period_ = 0;
    }
    if (logged_in_period_ >= burst_) {
      ++suppressed_;
      return false;
    }
    ++logged_in_period_;
    if (suppressed != nullptr) *suppressed = suppressed_;
    suppressed_ = 0;
    return true;
  }

 private:
  Clock::duration period_;
  int burst_;
  // A flag, not std::optional: GCC 12 takes an optional time_point read after the check for
  // "maybe uninitialized" in the portable build (-Werror).
  bool started_ = false;
  Clock::time_point period_start_{};
  int logged_in_period_ = 0;
  int64_t suppressed_ = 0;
};

}  // namespace taxirl
