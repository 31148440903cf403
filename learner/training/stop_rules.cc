#include "learner/training/stop_rules.h"

#include <cinttypes>
#include <cstdio>

#include "common/base/format.h"

namespace taxirl {

void StopRules::Started(Clock::TimePoint now) {
  if (!last_applied_) last_applied_ = now;
}

void StopRules::Applied(Clock::TimePoint now) {
  refused_in_a_row_ = 0;
  last_applied_ = now;
}

void StopRules::Refused(std::string_view reason) {
  ++refused_in_a_row_;
  last_refusal_.assign(reason);  // reuses its capacity: no allocation per refusal once warm
}

std::string StopRules::Check(const Progress& progress, Clock::TimePoint now,
                             std::string* detail) const {
  if (options_.stop_when_solved == StopWhenSolved::kYes && progress.solved) return "solved";
  if (options_.max_steps > 0 && progress.env_steps >= options_.max_steps) return "max-steps";
  if (options_.max_seconds > 0 && progress.seconds && *progress.seconds >= options_.max_seconds) {
    return "max-seconds";
  }
  if (CannotLearnHolds(now, detail)) return kCannotLearn;
  return "";
}

bool StopRules::CannotLearnHolds(Clock::TimePoint now, std::string* detail) const {
  if (refused_in_a_row_ < cannot_learn_.refusals) return false;
  const double idle =
      last_applied_ ? std::chrono::duration<double>(now - *last_applied_).count() : 0.0;
  if (cannot_learn_.seconds > 0 && idle < cannot_learn_.seconds) return false;
  char text[256];
  std::snprintf(text, sizeof text,
                "the last %" PRId64 " gradients were all refused, none applied for %.1f s",
                refused_in_a_row_, idle);
  *detail = std::string(text) + " (the last: " + last_refusal_ +
            "). Likely causes: a learning rate too high (--learning-rate, now " +
            ShortNumber(options_.learning_rate) +
            ") or rewards too large (--step-reward, --delivery-reward, --illegal-reward) make "
            "the network's outputs overflow; a network too large (--hidden) makes its gradients "
            "exceed what the learner takes";
  return true;
}

}  // namespace taxirl
