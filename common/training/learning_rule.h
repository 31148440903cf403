// LearningRule: what makes a run's pushes, one worker's or one in-process actor's (SPEC 5).
//
// A rule owns its environments, its random streams and a copy of the network. From the
// weights in weights_buffer() it makes one push: rollouts_summed_per_push() rollouts of the
// run's options, their gradients summed (worker/rules/rollout_sum.h) with their counters. The
// worker service sends the push over the wire; the in-process trainer (learner/training/trainer.h)
// applies it in the same process. Either way the parameter server applies one push as one
// update, so the two modes run one algorithm. worker/rules/learning_rules.h makes the rules; the
// learner and the worker share code only through this interface. Not thread-safe: one
// caller.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "common/base/status.h"
#include "common/net/actor_critic_net.h"
#include "common/training/actor_state.h"

namespace taxirl {

class LearningRule : public ActorState {
 public:
  // The rule's own weight vector: copy (or decode) the weights to act with straight into
  // it, and ComputePush() copies nothing.
  virtual Eigen::VectorXf* weights_buffer() = 0;
  // One push from *weights_buffer(): the summed gradient of its rollouts, their env steps,
  // episodes and returns, and their mean losses (overwrites *out).
  virtual void ComputePush(RolloutGradient* out) = 0;
};

}  // namespace taxirl
