#include "learner/tabular/bellman_model.h"

#include <immintrin.h>

#include <algorithm>
#include <cmath>
#include <string>

namespace taxirl {

BellmanModel BellmanModel::Build(const TabularModel& model) {
  BellmanModel bellman;
  bellman.num_states = model.num_states;
  const int pairs = model.num_states * kNumActions;
  bellman.expected_reward.assign(pairs, 0.0);
  bellman.termination_probability.assign(pairs, 0.0);
  bellman.first.reserve(pairs + 1);
  bellman.next_state.reserve(model.num_outcomes());
  bellman.probability.reserve(model.num_outcomes());
  for (int sa = 0; sa < pairs; ++sa) {
    bellman.first.push_back(static_cast<int32_t>(bellman.next_state.size()));
    for (int i = model.first_outcome[sa]; i < model.first_outcome[sa + 1]; ++i) {
      bellman.expected_reward[sa] += model.probability[i] * model.reward[i];
      if (model.terminal[i]) {
        bellman.termination_probability[sa] += model.probability[i];
      } else {
        bellman.next_state.push_back(model.next_state[i]);
        bellman.probability.push_back(model.probability[i]);
      }
    }
  }
  bellman.first.push_back(static_cast<int32_t>(bellman.next_state.size()));

  bellman.reward_by_action.assign(pairs, 0.0);
  bellman.lead_probability.assign(pairs, 0.0);
  bellman.lead_next.assign(pairs, 0);
  for (int s = 0; s < model.num_states; ++s) {
    for (int a = 0; a < kNumActions; ++a) {
      const int sa = s * kNumActions + a;
      const int column = a * model.num_states + s;
      bellman.reward_by_action[column] = bellman.expected_reward[sa];
      for (int i = bellman.first[sa]; i < bellman.first[sa + 1]; ++i) {
        if (i == bellman.first[sa]) {
          bellman.lead_probability[column] = bellman.probability[i];
          bellman.lead_next[column] = bellman.next_state[i];
        } else {
          bellman.extra_pair.push_back(column);
          bellman.extra_probability.push_back(bellman.probability[i]);
          bellman.extra_next.push_back(bellman.next_state[i]);
        }
      }
    }
  }
  return bellman;
}

std::string_view GatherKernelName(GatherKernel kernel) {
  return kernel == GatherKernel::kAvx512 ? "avx512" : "scalar";
}

bool GatherKernelAvailable(GatherKernel kernel) {
#if defined(__AVX512F__)
  constexpr bool kBuiltWithAvx512 = true;
#else
  constexpr bool kBuiltWithAvx512 = false;
#endif
  return kernel == GatherKernel::kScalar || kBuiltWithAvx512;
}

GatherKernel PreferredGatherKernel() {
  static const GatherKernel preferred =
      GatherKernelAvailable(GatherKernel::kAvx512) && __builtin_cpu_is("intel")
          ? GatherKernel::kAvx512
          : GatherKernel::kScalar;
  return preferred;
}

void GatherMultiply(const double* probability, const int32_t* index, const double* values,
                    int count, double* out, [[maybe_unused]] GatherKernel kernel) {
  int i = 0;
#if defined(__AVX512F__)
  for (; kernel == GatherKernel::kAvx512 && i + 8 <= count; i += 8) {
    const __m256i at = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(index + i));
    const __m512d gathered = _mm512_i32gather_pd(at, values, sizeof(double));
    _mm512_storeu_pd(out + i, _mm512_mul_pd(_mm512_loadu_pd(probability + i), gathered));
  }
#endif
  for (; i < count; ++i) out[i] = probability[i] * values[index[i]];
}

void GatherMultiplyAdd(const double* probability, const int32_t* index, const double* values,
                       int count, double* out, [[maybe_unused]] GatherKernel kernel) {
  int i = 0;
#if defined(__AVX512F__)
  for (; kernel == GatherKernel::kAvx512 && i + 8 <= count; i += 8) {
    const __m256i at = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(index + i));
    const __m512d gathered = _mm512_i32gather_pd(at, values, sizeof(double));
    const __m512d product = _mm512_mul_pd(_mm512_loadu_pd(probability + i), gathered);
    _mm512_storeu_pd(out + i, _mm512_add_pd(_mm512_loadu_pd(out + i), product));
  }
#endif
  for (; i < count; ++i) out[i] += probability[i] * values[index[i]];
}

std::vector<int> ExtractPolicy(const BellmanModel& model, double gamma,
                               std::span<const double> values) {
  std::vector<int> policy(model.num_states, 0);
  double q[kNumActions];
  for (int s = 0; s < model.num_states; ++s) {
    for (int a = 0; a < kNumActions; ++a) q[a] = model.Backup(s, a, gamma, values.data());
    policy[s] = GreedyAction(q);
  }
  return policy;
}

std::vector<double> ComputeQ(const BellmanModel& model, double gamma,
                             std::span<const double> values) {
  std::vector<double> q(static_cast<size_t>(model.num_states) * kNumActions);
  for (int s = 0; s < model.num_states; ++s) {
    for (int a = 0; a < kNumActions; ++a) {
      q[s * kNumActions + a] = model.Backup(s, a, gamma, values.data());
    }
  }
  return q;
}

double BellmanResidual(const BellmanModel& model, double gamma, std::span<const double> values) {
  double residual = 0.0;
  for (int s = 0; s < model.num_states; ++s) {
    double best = model.Backup(s, 0, gamma, values.data());
    for (int a = 1; a < kNumActions; ++a) {
      best = std::max(best, model.Backup(s, a, gamma, values.data()));
    }
    residual = std::max(residual, std::abs(best - values[s]));
  }
  return residual;
}

namespace {

// Breadth-first search over non-terminal outcomes of the actions `allowed` permits.
template <typename Allowed>
std::vector<uint8_t> ReachableFromStart(const TabularModel& model, Allowed allowed) {
  std::vector<uint8_t> seen(model.num_states, 0);
  std::vector<int> frontier;
  for (int s = 0; s < model.num_states; ++s) {
    if (model.start_probability[s] > 0.0) {
      seen[s] = 1;
      frontier.push_back(s);
    }
  }
  while (!frontier.empty()) {
    const int s = frontier.back();
    frontier.pop_back();
    for (int a = 0; a < kNumActions; ++a) {
      if (!allowed(s, a)) continue;
      for (int i = model.begin(s, a); i < model.end(s, a); ++i) {
        const int next = model.next_state[i];
        if (model.terminal[i] || model.probability[i] <= 0.0 || seen[next]) continue;
        seen[next] = 1;
        frontier.push_back(next);
      }
    }
  }
  return seen;
}

}  // namespace

std::vector<int> ReachableStates(const TabularModel& model) {
  const std::vector<uint8_t> seen = ReachableFromStart(model, [](int, int) { return true; });
  std::vector<int> states;
  for (int s = 0; s < model.num_states; ++s) {
    if (seen[s]) states.push_back(s);
  }
  return states;
}

Status CheckPolicyTerminates(const TabularModel& model, std::span<const double> probabilities) {
  const auto allowed = [&](int s, int a) { return probabilities[s * kNumActions + a] > 0.0; };
  const std::vector<uint8_t> visited = ReachableFromStart(model, allowed);
  // Backward search from the states with a terminal outcome, over the policy's edges.
  std::vector<uint8_t> terminates(model.num_states, 0);
  bool changed = true;
  while (changed) {
    changed = false;
    for (int s = 0; s < model.num_states; ++s) {
      if (terminates[s]) continue;
      for (int a = 0; a < kNumActions && !terminates[s]; ++a) {
        if (!allowed(s, a)) continue;
        for (int i = model.begin(s, a); i < model.end(s, a); ++i) {
          if (model.probability[i] > 0.0 &&
              (model.terminal[i] || terminates[model.next_state[i]])) {
            terminates[s] = 1;
            changed = true;
            break;
          }
        }
      }
    }
  }
  for (int s = 0; s < model.num_states; ++s) {
    if (visited[s] && !terminates[s]) {
      const TaxiState t = DecodeState(s);
      return Status::InvalidArgument(
          "gamma = 1: required a policy that ends every episode, got one that never ends from "
          "state " +
          std::to_string(s) + " (row " + std::to_string(t.row) + ", col " + std::to_string(t.col) +
          ", passenger " + std::to_string(t.passenger) + ", destination " +
          std::to_string(t.destination) + "); use gamma < 1");
    }
  }
  return Status::Ok();
}

std::vector<double> PolicyProbabilities(std::span<const int> actions) {
  std::vector<double> probabilities(actions.size() * kNumActions, 0.0);
  for (size_t s = 0; s < actions.size(); ++s) probabilities[s * kNumActions + actions[s]] = 1.0;
  return probabilities;
}

}  // namespace taxirl
