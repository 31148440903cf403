// A2cRound: the learner's side of a synchronous a2c step (SPEC 6): the gradients of the
// step (learner/training/a2c_step.h), the answers their workers wait for, and the workers
// excused from the steps. A step is due when every live worker that is not excused has
// given a gradient, or when its deadline has passed since the first one came; a live
// worker left out by the deadline is excused, and not waited for again until it pushes (a
// peer that registers and only heartbeats costs the run one deadline, not one each step).
// A worker forgotten, or registering again, takes its gradient and its answer out of the
// step.
//
// Not thread-safe: the learner's serving thread owns it.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "common/base/clock.h"
#include "common/net/actor_critic_net.h"
#include "learner/service/push_answer.h"
#include "learner/service/worker_registry.h"
#include "learner/training/a2c_step.h"

namespace taxirl {

class A2cRound {
 public:
  explicit A2cRound(std::chrono::milliseconds deadline) : step_(deadline) {}

  // Whether `worker_id` has a gradient in this step.
  bool Has(const std::string& worker_id) const { return step_.Has(worker_id); }

  // Adds the gradient of `answer.worker_id` (which has none here yet, computed from
  // `version` within the staleness bound), and the answer it waits for; the worker is
  // waited for again.
  void Add(const RolloutGradient& update, int64_t version, PushAnswer answer, Clock::TimePoint now);

  // Takes `worker_id`'s gradient and answer out of the step.
  void Forget(const std::string& worker_id);
  // Drops every answer still waiting (the run stopped: the workers are told to stop).
  void DropAnswers() { answers_.clear(); }

  // A step taken out of the round: the oldest version of its gradients (what the mean is
  // applied as), and how many live workers it left out.
  struct Step {
    int64_t oldest_version = 0;
    int left_out = 0;
  };
  // The step, when it is due with the workers of `live`: *mean gets the mean of its
  // gradients, *answers (appended to) the answers of its workers, whose verdicts the caller
  // sets once it is applied; nothing when the step waits on.
  std::optional<Step> TakeIfDue(const WorkerRegistry& live, Clock::TimePoint now,
                                RolloutGradient* mean, std::vector<PushAnswer>* answers);

 private:
  A2cStep step_;
  std::map<std::string, PushAnswer> answers_;  // by worker id: the pushes in step_
  std::set<std::string> excused_;
  std::vector<std::string> contributors_;  // reused
};

}  // namespace taxirl
