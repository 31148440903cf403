#include "learner/tabular/policy_iteration.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>

#include "learner/tabular/option_checks.h"
#include "learner/tabular/policy_evaluation.h"

namespace taxirl {

Status PolicyIterationOptions::Validate() const {
  if (Status s = CheckGamma(gamma); !s.ok()) return s;
  if (Status s = CheckTolerance(tolerance); !s.ok()) return s;
  if (Status s = CheckAtLeast("max iterations", max_iterations, 1); !s.ok()) return s;
  if (Status s = CheckAtLeast("max evaluation sweeps", max_evaluation_sweeps, 1); !s.ok()) {
    return s;
  }
  return Status::Ok();
}

std::vector<int> TerminatingPolicy(const BellmanModel& model) {
  const int n = model.num_states;
  constexpr int kUnreached = std::numeric_limits<int>::max();
  std::vector<int> distance(n, kUnreached);
  std::vector<int> policy(n, 0);
  // Bellman-Ford style layers: distance d+1 = some action reaches distance <= d.
  for (int s = 0; s < n; ++s) {
    for (int a = 0; a < kNumActions; ++a) {
      if (model.termination_probability[s * kNumActions + a] > 0.0) {
        distance[s] = 0;
        policy[s] = a;
        break;
      }
    }
  }
  for (int d = 0;; ++d) {
    bool grew = false;
    for (int s = 0; s < n; ++s) {
      if (distance[s] != kUnreached) continue;
      for (int a = 0; a < kNumActions && distance[s] == kUnreached; ++a) {
        const int sa = s * kNumActions + a;
        for (int i = model.first[sa]; i < model.first[sa + 1]; ++i) {
          if (model.probability[i] > 0.0 && distance[model.next_state[i]] <= d) {
            distance[s] = d + 1;
            policy[s] = a;
            grew = true;
            break;
          }
        }
      }
    }
    if (!grew) break;
  }
  return policy;
}

Result<PolicyIterationResult> RunPolicyIteration(const BellmanModel& model,
                                                 const PolicyIterationOptions& options) {
  if (Status status = options.Validate(); !status.ok()) return status;
  const auto start = std::chrono::steady_clock::now();
  const int n = model.num_states;
  const double gamma = options.gamma;
  PolicyIterationResult result;
  // Start greedy in V = 0 (the best immediate reward), or, undiscounted, from a policy whose
  // values are finite.
  result.policy = gamma < 1.0 ? ExtractPolicy(model, gamma, std::vector<double>(n, 0.0))
                              : TerminatingPolicy(model);
  result.values.assign(n, 0.0);
  while (true) {
    if (result.iterations == options.max_iterations) {
      return Status::FailedPrecondition("policy iteration: required a stable policy within " +
                                        std::to_string(options.max_iterations) +
                                        " improvement steps, got none");
    }
    ++result.iterations;
    // Evaluation.
    if (options.evaluation == PolicyEvaluationMethod::kExact) {
      Result<std::vector<double>> values =
          EvaluateDeterministicPolicyExactly(model, result.policy, gamma);
      if (!values.ok()) return values.status();
      result.values = std::move(values).value();
    } else {
      double change = 0.0;
      result.evaluation_sweeps += EvaluateDeterministicPolicyIteratively(
          model, result.policy, gamma, options.tolerance, options.max_evaluation_sweeps,
          &result.values, &change);
      if (!(change < options.tolerance || change == 0.0)) {
        return Status::FailedPrecondition(
            "policy iteration: required the evaluation to converge within " +
            std::to_string(options.max_evaluation_sweeps) + " sweeps, got a last change of " +
            std::to_string(change) +
            (gamma == 1.0 ? " (with gamma = 1 the policy must end every episode)" : ""));
      }
    }
    // Improvement: switch only to a strictly better action, so that ties cannot cycle.
    bool stable = true;
    for (int s = 0; s < n; ++s) {
      double q[kNumActions];
      for (int a = 0; a < kNumActions; ++a) q[a] = model.Backup(s, a, gamma, result.values.data());
      const int greedy = GreedyAction(q);
      if (!TiesWithBest(q[result.policy[s]], q[greedy])) {
        result.policy[s] = greedy;
        stable = false;
      }
    }
    if (stable) break;
  }
  // Report the canonical extraction (lowest index among the tied best actions).
  result.policy = ExtractPolicy(model, gamma, result.values);
  result.bellman_residual = BellmanResidual(model, gamma, result.values);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace taxirl
