// TokenBucket: at most `rate` events per second on average, `burst` at once. The learner
// takes one token per registration of a new worker id (unchecked, 20,000 fake registrations
// slow a real worker 6.3x), so a flood is refused cheaply while a real
// fleet starting together (up to `burst`) gets in at once.
//
// Time comes from the caller, so tests drive it. Thread safety: not thread-safe; one
// owner.
#pragma once

#include <algorithm>
#include <chrono>
#include <optional>

namespace taxirl {

class TokenBucket {
 public:
  using Clock = std::chrono::steady_clock;

  // rate > 0 tokens per second, burst >= 1; starts full.
  TokenBucket(double rate, double burst) : rate_(rate), burst_(burst), tokens_(burst) {}

  // Takes one token if there is one at `now`; false (and nothing taken) when empty.
  bool TryTake(Clock::time_point now) {
    if (refilled_) {
      const double seconds = std::chrono::duration<double>(now - *refilled_).count();
      tokens_ = std::min(burst_, tokens_ + std::max(0.0, seconds) * rate_);
    }
    refilled_ = now;
    if (tokens_ < 1.0) return false;
    tokens_ -= 1.0;
    return true;
  }

 private:
  double rate_;
  double burst_;
  double tokens_;
  std::optional<Clock::time_point> refilled_;
};

}  // namespace taxirl
