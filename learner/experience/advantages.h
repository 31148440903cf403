// Targets and advantages over trajectory segments, for the learners that learn from
// experience (SPEC 8): V-trace for IMPALA (Espeholt et al. 2018) and GAE(lambda) for PPO
// (Schulman et al. 2016). Pure functions of the segment's numbers: no network, no I/O.
//
// A segment is n consecutive steps of one environment. Step t knows its reward r_t, the
// critic's V(x_t), how it ended, and next_value_t, the value it bootstraps from:
//   - StepEnd::kContinues: V(x_{t+1}), the next step's state (for the last step of the
//     segment, V of the segment's bootstrap state);
//   - StepEnd::kTruncated: V of the state the episode stopped in (the time limit is not a
//     terminal state), and the next step, if any, starts another episode;
//   - StepEnd::kTerminal: ignored (0: nothing follows a terminal state).
// A trace (V-trace's c-products, GAE's lambda-products) never crosses an episode's end.
#pragma once

#include <span>

#include "common/training/experience.h"

namespace taxirl {

struct SegmentSteps {
  std::span<const float> rewards;      // r_t, already scaled (TrainOptions::reward_scale)
  std::span<const float> values;       // V(x_t)
  std::span<const float> next_values;  // as above
  std::span<const SegmentStepEnd> ends;
};

struct VTraceOptions {
  float gamma = 0.99f;
  float rho_bar = 1.0f;  // clips the importance weight of the TD error (rho_t)
  float c_bar = 1.0f;    // clips the importance weight of the trace (c_t)
};

// V-trace. With rho_t = min(rho_bar, exp(log_rhos_t)), c_t = min(c_bar, exp(log_rhos_t)),
// log_rhos_t = log pi(a_t|x_t) - log mu(a_t|x_t), and
//   delta_t = rho_t (r_t + gamma next_value_t - V(x_t))   (0 for next_value_t past a terminal),
// computes backwards
//   v_t = V(x_t) + delta_t + gamma c_t (v_{t+1} - V(x_{t+1}))   while step t continues,
//   v_t = V(x_t) + delta_t                                       at an episode's end,
// with v = V at the segment's end, and the policy-gradient advantages
//   pg_t = rho_t (r_t + gamma v_{t+1} - V(x_t)),  v_{t+1} := next_value_t at an episode's end
// and at the segment's last step. All spans have the segment's length.
void VTrace(const SegmentSteps& steps, std::span<const float> log_rhos,
            const VTraceOptions& options, std::span<float> targets, std::span<float> pg_advantages);

// GAE(lambda): with delta_t = r_t + gamma next_value_t - V(x_t) (next_value_t = 0 past a
// terminal), A_t = delta_t + gamma lambda A_{t+1} while step t continues within the
// segment, A_t = delta_t at an episode's end and at the segment's last step. The value
// targets are A_t + V(x_t).
void Gae(const SegmentSteps& steps, float gamma, float lambda, std::span<float> advantages,
         std::span<float> value_targets);

// PPO's clipped surrogate for one step (Schulman et al. 2017), to be maximised:
//   min(r A, clip(r, 1 - epsilon, 1 + epsilon) A),  r = exp(log_prob - old_log_prob).
// *gradient gets its derivative with respect to log_prob: r A where the unclipped term is
// the minimum, 0 where the clipped one is (it does not depend on log_prob).
double ClippedSurrogate(double log_prob, double old_log_prob, double advantage, double epsilon,
                        double* gradient);

}  // namespace taxirl
