// LearningRule: a policy-gradient rule as the in-process trainer drives it (SPEC 5).
//
// The trainer (learner/trainer.h) copies the global weights into weights_buffer(), asks for
// one gradient and applies it; the worker's rules (worker/learning_rules.h makes one from
// the options) implement it. Between the two, only this interface: the learner and the
// worker share code only through common/. Not thread-safe: one caller.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "common/actor_critic_net.h"
#include "common/checkpoint.h"
#include "common/status.h"

namespace taxirl {

class LearningRule {
 public:
  virtual ~LearningRule() = default;

  // The rule's own weight vector: copy the global weights straight into it, and
  // ComputeGradient() copies nothing.
  virtual Eigen::VectorXf* weights_buffer() = 0;
  // One rollout from *weights_buffer() and the gradient it gives (overwrites *out).
  virtual void ComputeGradient(RolloutGradient* out) = 0;

  // Everything random or mid-episode about the rule, for a checkpoint: restoring it makes
  // the next gradients those an uninterrupted run would compute.
  virtual std::vector<NamedRngState> SaveState() = 0;
  virtual Status RestoreState(const std::vector<NamedRngState>& state) = 0;
};

}  // namespace taxirl
