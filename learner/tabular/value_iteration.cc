#include "learner/tabular/value_iteration.h"

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>

#include "learner/tabular/option_checks.h"

namespace taxirl {

Status ValueIterationOptions::Validate() const {
  if (Status s = CheckGamma(gamma); !s.ok()) return s;
  if (Status s = CheckTolerance(tolerance); !s.ok()) return s;
  if (Status s = CheckAtLeast("max iterations", max_iterations, 1); !s.ok()) return s;
  if (!GatherKernelAvailable(gather)) {
    return Status::InvalidArgument("gather: required a kernel this build has, got " +
                                   std::string(GatherKernelName(gather)) +
                                   " (an AVX-512 kernel needs -DTAXIRL_NATIVE=ON on such a CPU)");
  }
  return Status::Ok();
}

int SweepUntilConverged(const BellmanModel& model, double gamma, double tolerance,
                        int max_iterations, std::vector<double>* values,
                        std::vector<double>* scratch, double* last_change, GatherKernel gather) {
  const int n = model.num_states;
  const int pairs = n * kNumActions;
  const int extras = static_cast<int>(model.extra_pair.size());
  const double* reward = model.reward_by_action.data();
  const double* lead_probability = model.lead_probability.data();
  const int32_t* lead_next = model.lead_next.data();
  const int32_t* extra_pair = model.extra_pair.data();
  const double* extra_probability = model.extra_probability.data();
  const int32_t* extra_next = model.extra_next.data();
  scratch->resize(n);
  // E[V(s')] per (a, s): the leading terms (a gather), then the extra outcomes added in.
  std::vector<double> expected_next(pairs);
  double* e = expected_next.data();
  int sweeps = 0;
  double change = std::numeric_limits<double>::infinity();
  while (sweeps < max_iterations) {
    const double* v = values->data();
    double* v_next = scratch->data();
    GatherMultiply(lead_probability, lead_next, v, pairs, e, gather);
    for (int k = 0; k < extras; ++k) e[extra_pair[k]] += extra_probability[k] * v[extra_next[k]];
    // The max over actions, across states in vector lanes.
    using Eigen::ArrayXd;
    const Eigen::Map<const ArrayXd> r(reward, pairs);
    const Eigen::Map<const ArrayXd> expected(e, pairs);
    Eigen::Map<ArrayXd> best(v_next, n);
    best = r.head(n) + gamma * expected.head(n);
    for (int a = 1; a < kNumActions; ++a) {
      best = best.max(r.segment(a * n, n) + gamma * expected.segment(a * n, n));
    }
    change = (best - Eigen::Map<const ArrayXd>(v, n)).abs().maxCoeff();
    values->swap(*scratch);
    ++sweeps;
    if (change < tolerance || change == 0.0) break;
  }
  *last_change = change;
  return sweeps;
}

namespace {

// ExtractPolicy and BellmanResidual of `values` in one backup over the sweep layout: the
// same sums in the same order, so the same numbers, at the cost of one fast sweep.
void ExtractAndMeasure(const BellmanModel& model, double gamma, const std::vector<double>& values,
                       std::vector<int>* policy, double* residual) {
  const int n = model.num_states;
  std::vector<double> expected_next(static_cast<size_t>(n) * kNumActions);
  for (size_t column = 0; column < expected_next.size(); ++column) {
    expected_next[column] = model.lead_probability[column] * values[model.lead_next[column]];
  }
  for (size_t k = 0; k < model.extra_pair.size(); ++k) {
    expected_next[model.extra_pair[k]] += model.extra_probability[k] * values[model.extra_next[k]];
  }
  policy->resize(n);
  *residual = 0.0;
  double q[kNumActions];
  for (int s = 0; s < n; ++s) {
    for (int a = 0; a < kNumActions; ++a) {
      q[a] = model.reward_by_action[a * n + s] + gamma * expected_next[a * n + s];
    }
    (*policy)[s] = GreedyAction(q);
    const double best = *std::max_element(q, q + kNumActions);
    *residual = std::max(*residual, std::abs(best - values[s]));
  }
}

}  // namespace

Result<ValueIterationResult> RunValueIteration(const BellmanModel& model,
                                               const ValueIterationOptions& options) {
  if (Status status = options.Validate(); !status.ok()) return status;
  const auto start = std::chrono::steady_clock::now();
  ValueIterationResult result;
  result.values.assign(model.num_states, 0.0);
  std::vector<double> scratch;
  double change = 0.0;
  if (options.after_sweep) {
    while (result.iterations < options.max_iterations) {
      result.iterations += SweepUntilConverged(model, options.gamma, options.tolerance, 1,
                                               &result.values, &scratch, &change, options.gather);
      options.after_sweep(result.iterations, result.values);
      if (change < options.tolerance || change == 0.0) break;
    }
  } else {
    result.iterations =
        SweepUntilConverged(model, options.gamma, options.tolerance, options.max_iterations,
                            &result.values, &scratch, &change, options.gather);
  }
  result.converged = change < options.tolerance || change == 0.0;
  const bool may_stop_at_cap =
      options.at_cap == ValueIterationOptions::AtCap::kReturnValues && options.gamma < 1.0;
  if (!result.converged && !may_stop_at_cap) {
    return Status::FailedPrecondition(
        "value iteration: required convergence to tolerance " + std::to_string(options.tolerance) +
        " within " + std::to_string(options.max_iterations) + " sweeps, got a last change of " +
        std::to_string(change) +
        (options.gamma == 1.0 ? " (with gamma = 1 the values diverge unless the optimal policy "
                                "ends every episode; use gamma < 1)"
                              : ""));
  }
  ExtractAndMeasure(model, options.gamma, result.values, &result.policy, &result.bellman_residual);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace taxirl
