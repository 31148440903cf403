// Value iteration on the full model (SPEC 5):
//   V_{k+1}(s) = max_a sum_s' T(s,a,s') [R(s,a,s') + gamma V_k(s')]
// from V_0 = 0 until max_s |V_{k+1}(s) - V_k(s)| < tolerance; the policy is then extracted
// greedily (ties -> lowest action index).
#pragma once

#include <functional>
#include <span>
#include <vector>

#include "common/base/status.h"
#include "learner/tabular/bellman_model.h"

namespace taxirl {

struct ValueIterationOptions {
  // Discount, in (0, 1]. With 1 the values are finite only if the optimal policy ends
  // every episode (a negative step reward makes it so); otherwise the run fails.
  double gamma = 0.99;
  // Stop when the largest change of a sweep is below this; >= 0. 1e-10 prints V* to many
  // digits. 0 means "until the values stop changing".
  double tolerance = 1e-10;
  // The sweep cap; >= 1. What reaching it means is `at_cap`.
  int max_iterations = 100'000;
  // kFail: reaching the cap fails the run (the values may diverge). kReturnValues: the run
  // returns V_k of the last sweep with converged = false (the note's truncated iteration);
  // with gamma = 1 it still fails, as V_k may grow without bound.
  enum class AtCap { kFail, kReturnValues };
  AtCap at_cap = AtCap::kFail;
  // Called after every sweep k = 1, 2, ... with V_k (for pictures of the iteration). It
  // makes the sweeps go one at a time: the same values, a little slower.
  std::function<void(int sweep, std::span<const double> values)> after_sweep;
  // How the sweeps gather V(s'); the same values either way, up to rounding.
  GatherKernel gather = PreferredGatherKernel();

  Status Validate() const;
};

struct ValueIterationResult {
  std::vector<double> values;     // V, num_states entries
  std::vector<int> policy;        // greedy in V
  int iterations = 0;             // sweeps done
  bool converged = true;          // false: stopped at the cap (AtCap::kReturnValues)
  double bellman_residual = 0.0;  // max_s |(T V)(s) - V(s)| of the returned V
  double seconds = 0.0;           // the sweeps and the extraction, not the model building
};

// Fails when the sweeps do not converge within max_iterations (gamma = 1 with a game whose
// values diverge, or a cap too low), unless at_cap says to return V_k.
Result<ValueIterationResult> RunValueIteration(const BellmanModel& model,
                                               const ValueIterationOptions& options);

// Sweeps V <- T V in place of `values` (Jacobi: reads `values`, writes `scratch`, swaps) until
// the change is below `tolerance` or `max_iterations` sweeps were done. Returns the sweeps done
// and sets *last_change. The loop the solvers and the exact scorer share.
int SweepUntilConverged(const BellmanModel& model, double gamma, double tolerance,
                        int max_iterations, std::vector<double>* values,
                        std::vector<double>* scratch, double* last_change,
                        GatherKernel gather = PreferredGatherKernel());

}  // namespace taxirl
