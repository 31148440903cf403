// BellmanModel: the full model in the form every model-based solver sweeps over.
//
// For each (state, action) it keeps the expected immediate reward and the outcomes that do
// not terminate, so that
//   Q(s, a) = expected_reward[s*6 + a] + gamma * sum_{i in [first[s*6+a], first[s*6+a+1])}
//             probability[i] * V(next_state[i])
// is the Bellman backup of SPEC 5 with V(terminal) = 0: terminal outcomes contribute only
// their reward. Built once from a TabularModel; immutable; safe to share between threads.
#pragma once

#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "common/game/action_choice.h"
#include "common/game/tabular_model.h"

namespace taxirl {

struct BellmanModel {
  int num_states = 0;
  std::vector<double> expected_reward;  // num_states * kNumActions
  std::vector<int32_t> first;           // num_states * kNumActions + 1 entries
  std::vector<int32_t> next_state;      // non-terminal outcomes only
  std::vector<double> probability;
  // Per (s, a): the probability that the action terminates the episode.
  std::vector<double> termination_probability;

  // The same transitions laid out for fast sweeps, action-major (index a * num_states + s) so
  // that the max over actions runs across states in vector lanes: every (s, a) has one
  // leading term lead_probability * V(lead_next) (probability 0 when it has no non-terminal
  // outcome), which is a gather; the rarer further outcomes (rain, respawns) are listed apart
  // as (action-major pair, probability, next).
  std::vector<double> reward_by_action;
  std::vector<double> lead_probability;
  std::vector<int32_t> lead_next;
  std::vector<int32_t> extra_pair;
  std::vector<double> extra_probability;
  std::vector<int32_t> extra_next;

  static BellmanModel Build(const TabularModel& model);

  // expected_reward + gamma * E[V(s')] for one (state, action).
  double Backup(int state, int action, double gamma, const double* values) const {
    const int sa = state * kNumActions + action;
    double expected_next = 0.0;
    for (int i = first[sa]; i < first[sa + 1]; ++i) {
      expected_next += probability[i] * values[next_state[i]];
    }
    return expected_reward[sa] + gamma * expected_next;
  }
};

// How the sweeps' gathers run: AVX-512 gather instructions, or scalar loads (which the
// compiler unrolls). Gathers win on the Intel Xeon the solvers were tuned on and are about 1.5x
// slower on AMD EPYC (bench/RESULTS.md, "Value iteration's gather kernel"), so the CPU picks at
// run time.
enum class GatherKernel { kScalar, kAvx512 };
std::string_view GatherKernelName(GatherKernel kernel);  // "scalar", "avx512"
// Whether this build and this CPU can run `kernel` (kAvx512 needs an AVX-512 build).
bool GatherKernelAvailable(GatherKernel kernel);
// The faster kernel here: kAvx512 on an Intel CPU when available, kScalar otherwise. Fixed
// for the process, so one machine always computes the same bits.
GatherKernel PreferredGatherKernel();

// out[i] = probability[i] * values[index[i]] for i < count: a gather.
void GatherMultiply(const double* probability, const int32_t* index, const double* values,
                    int count, double* out, GatherKernel kernel = PreferredGatherKernel());
// out[i] += probability[i] * values[index[i]] for i < count.
void GatherMultiplyAdd(const double* probability, const int32_t* index, const double* values,
                       int count, double* out, GatherKernel kernel = PreferredGatherKernel());

// The greedy policy of `values` (SPEC 5 policy extraction): argmax_a of the backup, ties
// broken by the lowest action index. `values` has num_states entries.
std::vector<int> ExtractPolicy(const BellmanModel& model, double gamma,
                               std::span<const double> values);

// Q(s, a) for every pair, row-major num_states x kNumActions.
std::vector<double> ComputeQ(const BellmanModel& model, double gamma,
                             std::span<const double> values);

// max_s |(T V)(s) - V(s)|, T the Bellman optimality operator.
double BellmanResidual(const BellmanModel& model, double gamma, std::span<const double> values);

// The states that can be occupied at a decision time, from the start distribution, under
// some policy: the start states and every non-terminal successor of a reachable state.
// In increasing order.
std::vector<int> ReachableStates(const TabularModel& model);

// Whether the policy `probabilities` (row-major num_states x kNumActions) ends every
// episode with probability 1 when nothing truncates it: from every state it reaches from
// the start distribution, some terminal outcome is reachable. On failure the message names
// a state that never terminates. Needed for gamma = 1, where values are finite only then.
Status CheckPolicyTerminates(const TabularModel& model, std::span<const double> probabilities);

// A deterministic policy as probabilities (one 1 per row).
std::vector<double> PolicyProbabilities(std::span<const int> actions);

}  // namespace taxirl
