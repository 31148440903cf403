#include "learner/tabular/modified_policy_iteration.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include "learner/tabular/option_checks.h"
#include "learner/tabular/policy_evaluation.h"

namespace taxirl {

Status ModifiedPolicyIterationOptions::Validate() const {
  if (Status s = CheckGamma(gamma); !s.ok()) return s;
  if (Status s = CheckTolerance(tolerance); !s.ok()) return s;
  if (Status s = CheckAtLeast("evaluation sweeps", evaluation_sweeps, 0); !s.ok()) return s;
  if (Status s = CheckAtLeast("max iterations", max_iterations, 1); !s.ok()) return s;
  return Status::Ok();
}

Result<ModifiedPolicyIterationResult> RunModifiedPolicyIteration(
    const BellmanModel& model, const ModifiedPolicyIterationOptions& options) {
  if (Status status = options.Validate(); !status.ok()) return status;
  const auto start = std::chrono::steady_clock::now();
  const int n = model.num_states;
  const double gamma = options.gamma;
  ModifiedPolicyIterationResult result;
  result.values.assign(n, 0.0);
  result.policy.assign(n, 0);
  std::vector<double> improved(n);
  while (true) {
    if (result.iterations == options.max_iterations) {
      return Status::FailedPrecondition(
          "modified policy iteration: required convergence within " +
          std::to_string(options.max_iterations) + " iterations, got a residual of " +
          std::to_string(result.bellman_residual) +
          (gamma == 1.0 ? " (with gamma = 1 the values diverge unless the optimal policy ends "
                          "every episode; use gamma < 1)"
                        : ""));
    }
    ++result.iterations;
    // Improvement: pi greedy in V, and V <- T V = T_pi V in the same backup.
    double residual = 0.0;
    for (int s = 0; s < n; ++s) {
      double q[kNumActions];
      for (int a = 0; a < kNumActions; ++a) q[a] = model.Backup(s, a, gamma, result.values.data());
      result.policy[s] = GreedyAction(q);
      improved[s] = *std::max_element(q, q + kNumActions);
      residual = std::max(residual, std::abs(improved[s] - result.values[s]));
    }
    ++result.sweeps;
    result.bellman_residual = residual;
    if (residual < options.tolerance || residual == 0.0) break;  // keep the V that was tested
    result.values.swap(improved);
    // Partial evaluation of pi.
    if (options.evaluation_sweeps > 0) {
      double change = 0.0;
      result.sweeps += EvaluateDeterministicPolicyIteratively(
          model, result.policy, gamma, 0.0, options.evaluation_sweeps, &result.values, &change);
    }
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace taxirl
