// Modified policy iteration (Puterman and Shin 1978): policy iteration whose evaluation is
// cut to a few sweeps of V <- T_pi V. Each iteration makes the policy greedy in V (one
// Bellman optimality backup, whose largest change is the residual), stops if that residual
// is below the tolerance, and otherwise applies T_pi `evaluation_sweeps` more times.
// evaluation_sweeps = 0 is value iteration; a large value is policy iteration.
#pragma once

#include <vector>

#include "common/base/status.h"
#include "learner/tabular/bellman_model.h"

namespace taxirl {

struct ModifiedPolicyIterationOptions {
  // Discount, in (0, 1]; with 1 the values must stay finite (see value iteration).
  double gamma = 0.99;
  // Stop when max_s |(T V)(s) - V(s)| is below this; >= 0.
  double tolerance = 1e-10;
  // Partial-evaluation sweeps after each improvement; >= 0.
  int evaluation_sweeps = 20;
  // Improvement steps allowed before the run fails; >= 1.
  int max_iterations = 100'000;

  Status Validate() const;
};

struct ModifiedPolicyIterationResult {
  std::vector<double> values;
  std::vector<int> policy;        // greedy in `values`, ties -> lowest action index
  int iterations = 0;             // improvement steps
  long long sweeps = 0;           // all backups over the states, improvement ones included
  double bellman_residual = 0.0;  // max_s |(T V)(s) - V(s)| of the returned V
  double seconds = 0.0;
};

Result<ModifiedPolicyIterationResult> RunModifiedPolicyIteration(
    const BellmanModel& model, const ModifiedPolicyIterationOptions& options);

}  // namespace taxirl
