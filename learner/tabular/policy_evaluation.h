// Evaluating a fixed policy on the full model: V^pi, the solution of
//   V(s) = sum_a pi(a|s) [r(s,a) + gamma sum_s' T(s,a,s') V(s')],   V(terminal) = 0,
// either iteratively (sweeps until the change is below a tolerance) or exactly, by a sparse
// LU solve of (I - gamma P_pi) V = r_pi. Used by policy iteration and as the reference the
// model-free evaluators are compared with. A policy is row-major num_states x kNumActions
// probabilities.
#pragma once

#include <span>
#include <vector>

#include "common/base/status.h"
#include "learner/tabular/bellman_model.h"

namespace taxirl {

// Exact V^pi. Fails when the system is singular: gamma = 1 and a state from which the policy
// never ends the episode.
Result<std::vector<double>> EvaluatePolicyExactly(const BellmanModel& model,
                                                  std::span<const double> policy, double gamma);

// The same for a deterministic policy (one action per state).
Result<std::vector<double>> EvaluateDeterministicPolicyExactly(const BellmanModel& model,
                                                               std::span<const int> actions,
                                                               double gamma);

// Sweeps V <- T_pi V for a deterministic policy (Jacobi), starting from *values, until the
// largest change is below `tolerance` or `max_sweeps` were done. Returns the sweeps done and
// sets *last_change.
int EvaluateDeterministicPolicyIteratively(const BellmanModel& model, std::span<const int> actions,
                                           double gamma, double tolerance, int max_sweeps,
                                           std::vector<double>* values, double* last_change);

}  // namespace taxirl
