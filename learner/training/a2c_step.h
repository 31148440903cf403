// A2cStep: the gradients of one synchronous a2c step (SPEC 6) while they come in.
//
// The learner gives it at most one gradient per live worker; the step is due when every
// live worker has given one, or when the deadline has passed since the first one came (a
// worker that has not pushed by then is left out of this step, so a silent or slow peer
// never freezes the updates). The step applies the mean of the gradients it holds: a
// worker forgotten mid-step takes its gradient out of the step, and the mean divides by
// the gradients that remain. The rollout counters of every gradient received stay counted.
//
// Not thread-safe: the learner's one thread owns it.
#pragma once

#include <Eigen/Core>
#include <chrono>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "common/net/actor_critic_net.h"

namespace taxirl {

class A2cStep {
 public:
  using Clock = std::chrono::steady_clock;

  explicit A2cStep(std::chrono::milliseconds deadline) : deadline_(deadline) {}

  // Whether `worker_id` has a gradient in this step.
  bool Has(const std::string& worker_id) const { return gradients_.count(worker_id) > 0; }
  bool empty() const { return gradients_.empty(); }
  int size() const { return static_cast<int>(gradients_.size()); }

  // Adds the gradient of `worker_id`, computed from `version` (the caller checked that
  // it is within the staleness bound and that the worker has none here yet).
  void Add(const std::string& worker_id, const RolloutGradient& update, int64_t version,
           Clock::time_point now);

  // Takes `worker_id`'s gradient out of the step (it was forgotten); its counters stay.
  void Forget(const std::string& worker_id);

  // True once the deadline has passed since the first gradient of this step.
  bool DeadlinePassed(Clock::time_point now) const;

  // The step: *mean gets the mean of the gradients held and of their losses, and every
  // counter received since the last Take; returns the oldest version among the gradients, and
  // *workers the ids that contributed (ascending). Then the step is empty. Requires !empty().
  int64_t Take(RolloutGradient* mean, std::vector<std::string>* workers);

 private:
  struct Entry {
    Eigen::VectorXf gradient;
    int64_t version = 0;
    double policy_loss = 0.0, value_loss = 0.0, entropy = 0.0;
  };

  std::chrono::milliseconds deadline_;
  std::map<std::string, Entry> gradients_;  // by worker id
  RolloutGradient counters_;                // env steps, episodes and returns; no gradient
  Clock::time_point first_{};
};

}  // namespace taxirl
