// Experience: what a worker that only acts hands the learner, for the rules that learn from
// experience (SPEC 8: IMPALA). An ExperienceSource acts with the weights it holds in its
// environments and fills an ExperienceBatch: one segment of `steps` consecutive steps per
// environment, each step's state, action, reward, how it ended and the behaviour policy's
// log-probability of its action. The learner (learner/experience/) computes the update from
// it with the weights it holds then, correcting for the lag between the two.
// worker/rules/experience_actor.h implements the source; the learner and the worker share
// only this header.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "common/training/actor_state.h"

namespace taxirl {

// How one step of a segment ended. A truncated step (the time limit) is not terminal: its
// value bootstraps from the state it stopped in.
enum class SegmentStepEnd : uint8_t { kContinues, kTerminal, kTruncated };

struct ExperienceBatch {
  int num_envs = 0;  // segments, one per environment
  int steps = 0;     // steps per segment
  // Per step, environment e's step t at index e * steps + t:
  std::vector<int> states;     // the state acted in
  std::vector<int> actions;    // the action taken
  std::vector<float> rewards;  // the game's reward (unscaled)
  std::vector<SegmentStepEnd> ends;
  std::vector<float> behaviour_log_probs;  // log mu(action | state), <= 0
  // The state the step led to: the next step's state while the episode continues (after a
  // segment's last step, the state its environment is in now), the state it stopped in at
  // a truncation; unused after a terminal step.
  std::vector<int> next_states;
  // What the segments' episodes did, for the run's counters.
  int64_t episodes_finished = 0;
  double episode_return_sum = 0.0;  // over episodes finished, in the game's rewards

  int64_t env_steps() const { return static_cast<int64_t>(num_envs) * steps; }
};

class ExperienceSource : public ActorState {
 public:
  // The weights to act with: copy (or decode) them straight into it.
  virtual Eigen::VectorXf* weights_buffer() = 0;
  // Acts `steps` steps in each environment with the stochastic (masked) policy of
  // *weights_buffer() and overwrites *out with the segments.
  virtual void Collect(ExperienceBatch* out) = 0;
};

}  // namespace taxirl
