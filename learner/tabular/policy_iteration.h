// Policy iteration on the full model (SPEC 5): evaluate the current policy (exactly, by a
// sparse linear solve, or iteratively to the tolerance), improve it by greedy extraction,
// and stop when the policy is stable.
#pragma once

#include <vector>

#include "common/base/status.h"
#include "learner/tabular/bellman_model.h"

namespace taxirl {

enum class PolicyEvaluationMethod {
  kExact,      // sparse LU of (I - gamma P_pi) V = r_pi
  kIterative,  // sweeps V <- T_pi V until the change is below the tolerance
};

struct PolicyIterationOptions {
  // Discount, in (0, 1]. With 1, every policy met must end every episode; the run starts
  // from a policy that does and fails if an improvement step leaves that class.
  double gamma = 0.99;
  PolicyEvaluationMethod evaluation = PolicyEvaluationMethod::kExact;
  // Iterative evaluation stops when the largest change of a sweep is below this; >= 0.
  double tolerance = 1e-10;
  // Improvement steps allowed before the run fails; >= 1.
  int max_iterations = 1000;
  // Sweeps allowed per iterative evaluation; >= 1.
  int max_evaluation_sweeps = 1'000'000;

  Status Validate() const;
};

struct PolicyIterationResult {
  std::vector<double> values;       // V of the final policy
  std::vector<int> policy;          // stable: greedy in its own values (ties -> lowest index)
  int iterations = 0;               // evaluations done (the last one confirms stability)
  long long evaluation_sweeps = 0;  // iterative evaluation only
  double bellman_residual = 0.0;    // max_s |(T V)(s) - V(s)|
  double seconds = 0.0;             // excluding the model building
};

Result<PolicyIterationResult> RunPolicyIteration(const BellmanModel& model,
                                                 const PolicyIterationOptions& options);

// A policy that ends every episode wherever that is possible: from each state, the lowest
// action with a chance of getting closer (in steps) to a terminal outcome. The start of
// policy iteration with gamma = 1.
std::vector<int> TerminatingPolicy(const BellmanModel& model);

}  // namespace taxirl
