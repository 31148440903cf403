// CheckWindow: what the updates applied since the previous exact check add up to, for the
// next check's metrics line: the mean return of the episodes that ended, the mean policy
// loss, entropy and value loss the rules reported, the mean gradient norm before
// clipping, and each worker's env steps per second. Closing the window gives its means and
// starts the next one.
//
// Not thread-safe: the trainer's owner thread.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>

#include "common/net/actor_critic_net.h"
#include "learner/training/parameter_server.h"

namespace taxirl {

class CheckWindow {
 public:
  // Of one window; nullopt for what nothing was measured of.
  struct Means {
    std::optional<double> sampled_return, policy_loss, entropy, value_loss, gradient_norm;
    std::map<std::string, double> worker_steps_per_second;  // by worker id
  };

  // The first window starts at a resumed run's counters and seconds (before any check
  // of this part: updates_at_close() is then the resumed count, not -1).
  void StartAt(const TrainingCounters& counters, double seconds);

  // `update` was applied with this norm before clipping; `worker` made it (empty: the
  // mean of several workers').
  void Applied(const RolloutGradient& update, double gradient_norm, const std::string& worker);

  // Closes the window at the server's `counters` and the run's `seconds`.
  Means Close(const TrainingCounters& counters, double seconds);

  // The updates when the last window closed; -1 before the first (and not resumed).
  int64_t updates_at_close() const { return updates_at_close_; }

 private:
  int64_t updates_at_close_ = -1;
  int64_t episodes_at_close_ = 0;
  double returns_at_close_ = 0.0;
  double seconds_at_close_ = 0.0;
  double policy_loss_sum_ = 0.0, value_loss_sum_ = 0.0, entropy_sum_ = 0.0;
  int64_t policy_losses_ = 0, value_losses_ = 0;
  double gradient_norm_sum_ = 0.0;
  int64_t gradient_norms_ = 0;
  std::map<std::string, int64_t> worker_steps_;  // env steps in this window
};

}  // namespace taxirl
