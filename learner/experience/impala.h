// ImpalaLearner: the learning half of IMPALA (SPEC 8; Espeholt et al. 2018, arXiv
// 1802.01561). From a batch of experience (common/training/experience.h) acted with some
// behaviour policy mu, and the weights the learner holds now (pi, V), the gradient of
//   sum_t  -rho_t A_t log pi(a_t|x_t)  -  beta H(pi(.|x_t))  +  c_v (v_t - V(x_t))^2 / 2,
// the sum taken over each segment's steps and averaged over the segments (as A2C averages
// its environments), with v_t the V-trace targets and rho_t A_t the V-trace policy-gradient
// advantages (learner/experience/advantages.h), both held constant. Rewards enter scaled by
// reward_scale; masking as the run says. One batched forward pass over the batch's steps
// (the first layer a gather), one over the states the segments' ends bootstrap from, one
// backward pass over the steps.
// Not thread-safe: one caller.
#pragma once

#include <span>
#include <vector>

#include "common/net/actor_critic_net.h"
#include "common/training/experience.h"
#include "common/training/train_options.h"
#include "learner/experience/advantages.h"
#include "learner/experience/batch_values.h"

namespace taxirl {

class ImpalaLearner {
 public:
  // `options` must be valid: its network, loss terms, masking, V-trace clips and the batch
  // size (actor_envs segments of unroll steps).
  explicit ImpalaLearner(const TrainOptions& options);

  // The gradient of the loss above at `weights` (descend along it) into *out, with the
  // batch's counters and mean losses. `batch` must have the options' size and valid states
  // and actions (the caller checks what came over the wire).
  void ComputeGradient(std::span<const float> weights, const ExperienceBatch& batch,
                       RolloutGradient* out);

 private:
  TrainOptions options_;
  ActorCriticNet net_;  // columns: the batch's steps, then the bootstrap states
  BatchValues values_;
  // Per step, in batch order: log pi - log mu, and the V-trace results.
  std::vector<float> log_rhos_, targets_, advantages_;
};

}  // namespace taxirl
