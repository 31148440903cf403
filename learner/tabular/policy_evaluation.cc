#include "learner/tabular/policy_evaluation.h"

#include <Eigen/Dense>
#include <Eigen/SparseCore>
#include <Eigen/SparseLU>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

namespace taxirl {
namespace {

// Solves (I - gamma P) V = r, where `add_row(s, emit)` calls emit(next_state, weight) for the
// policy's transitions out of s and returns r_pi(s).
template <typename AddRow>
Result<std::vector<double>> Solve(int n, double gamma, AddRow add_row) {
  std::vector<Eigen::Triplet<double>> triplets;
  triplets.reserve(static_cast<size_t>(n) * 4);
  Eigen::VectorXd rewards(n);
  for (int s = 0; s < n; ++s) {
    triplets.emplace_back(s, s, 1.0);
    rewards[s] = add_row(
        s, [&](int next, double weight) { triplets.emplace_back(s, next, -gamma * weight); });
  }
  Eigen::SparseMatrix<double> system(n, n);
  system.setFromTriplets(triplets.begin(), triplets.end());  // sums duplicates
  Eigen::SparseLU<Eigen::SparseMatrix<double>> lu;
  lu.compute(system);
  if (lu.info() != Eigen::Success) {
    return Status::FailedPrecondition(
        "policy evaluation: required a policy whose values are finite, got a singular system "
        "(with gamma = 1 the policy never ends the episode from some state; use gamma < 1)");
  }
  const Eigen::VectorXd solution = lu.solve(rewards);
  std::vector<double> values(solution.data(), solution.data() + n);
  for (double v : values) {
    if (!std::isfinite(v)) {
      return Status::FailedPrecondition(
          "policy evaluation: required finite values, got " + std::to_string(v) +
          " (with gamma = 1 the policy never ends the episode from some state; use gamma < 1)");
    }
  }
  return values;
}

}  // namespace

Result<std::vector<double>> EvaluatePolicyExactly(const BellmanModel& model,
                                                  std::span<const double> policy, double gamma) {
  return Solve(model.num_states, gamma, [&](int s, auto emit) {
    double reward = 0.0;
    for (int a = 0; a < kNumActions; ++a) {
      const int sa = s * kNumActions + a;
      const double p = policy[sa];
      if (p == 0.0) continue;
      reward += p * model.expected_reward[sa];
      for (int i = model.first[sa]; i < model.first[sa + 1]; ++i) {
        emit(model.next_state[i], p * model.probability[i]);
      }
    }
    return reward;
  });
}

namespace {

// The strongly connected components of the policy's graph (an edge s -> s' for every
// non-terminal outcome), by Tarjan's algorithm without recursion. Components come out in
// reverse topological order: every edge leaving a component goes to one listed before it.
// Fills `order` with the states component by component and `component_end` with where each
// component ends in `order`.
void PolicyComponents(const BellmanModel& model, std::span<const int> actions,
                      std::vector<int>* order, std::vector<int>* component_end) {
  const int n = model.num_states;
  std::vector<int> index(n, -1);
  std::vector<int> low(n, 0);
  std::vector<uint8_t> on_stack(n, 0);
  std::vector<int> stack;
  struct Frame {
    int state;
    int next_edge;
  };
  std::vector<Frame> frames;
  int counter = 0;
  order->clear();
  component_end->clear();
  for (int root = 0; root < n; ++root) {
    if (index[root] != -1) continue;
    frames.push_back({root, model.first[root * kNumActions + actions[root]]});
    index[root] = low[root] = counter++;
    stack.push_back(root);
    on_stack[root] = 1;
    while (!frames.empty()) {
      Frame& frame = frames.back();
      const int s = frame.state;
      const int end = model.first[s * kNumActions + actions[s] + 1];
      if (frame.next_edge < end) {
        const int next = model.next_state[frame.next_edge++];
        if (index[next] == -1) {
          index[next] = low[next] = counter++;
          stack.push_back(next);
          on_stack[next] = 1;
          frames.push_back({next, model.first[next * kNumActions + actions[next]]});
        } else if (on_stack[next]) {
          low[s] = std::min(low[s], index[next]);
        }
        continue;
      }
      frames.pop_back();
      if (!frames.empty()) low[frames.back().state] = std::min(low[frames.back().state], low[s]);
      if (low[s] == index[s]) {
        int member;
        do {
          member = stack.back();
          stack.pop_back();
          on_stack[member] = 0;
          order->push_back(member);
        } while (member != s);
        component_end->push_back(static_cast<int>(order->size()));
      }
    }
  }
}

// Components larger than this go to the sparse LU of the whole system instead of a dense
// solve of their own.
constexpr int kMaxDenseComponent = 128;

Result<std::vector<double>> SingularPolicy() {
  return Status::FailedPrecondition(
      "policy evaluation: required a policy whose values are finite, got a singular system "
      "(with gamma = 1 the policy never ends the episode from some state; use gamma < 1)");
}

}  // namespace

// Block back-substitution: (I - gamma P_pi) is block triangular in the component order, so
// each component is solved once the values it leads to are known. In Taxi World most
// components are single states, so this is a linear-time exact solve.
Result<std::vector<double>> EvaluateDeterministicPolicyExactly(const BellmanModel& model,
                                                               std::span<const int> actions,
                                                               double gamma) {
  const int n = model.num_states;
  std::vector<int> order;
  std::vector<int> component_end;
  PolicyComponents(model, actions, &order, &component_end);
  int largest = 0;
  for (size_t c = 0, begin = 0; c < component_end.size(); begin = component_end[c++]) {
    largest = std::max(largest, component_end[c] - static_cast<int>(begin));
  }
  if (largest > kMaxDenseComponent) {
    return Solve(n, gamma, [&](int s, auto emit) {
      const int sa = s * kNumActions + actions[s];
      for (int i = model.first[sa]; i < model.first[sa + 1]; ++i) {
        emit(model.next_state[i], model.probability[i]);
      }
      return model.expected_reward[sa];
    });
  }

  std::vector<double> values(n, 0.0);
  std::vector<int> local(n, -1);  // position inside the current component
  Eigen::MatrixXd block;
  Eigen::VectorXd rhs;
  int begin = 0;
  for (int end : component_end) {
    const int size = end - begin;
    if (size == 1) {
      const int s = order[begin];
      const int sa = s * kNumActions + actions[s];
      double self = 0.0;
      double known = 0.0;
      for (int i = model.first[sa]; i < model.first[sa + 1]; ++i) {
        if (model.next_state[i] == s) {
          self += model.probability[i];
        } else {
          known += model.probability[i] * values[model.next_state[i]];
        }
      }
      const double pivot = 1.0 - gamma * self;
      if (!(pivot > 1e-12)) return SingularPolicy();
      values[s] = (model.expected_reward[sa] + gamma * known) / pivot;
    } else {
      for (int k = 0; k < size; ++k) local[order[begin + k]] = k;
      block.setIdentity(size, size);
      rhs.resize(size);
      for (int k = 0; k < size; ++k) {
        const int s = order[begin + k];
        const int sa = s * kNumActions + actions[s];
        rhs[k] = model.expected_reward[sa];
        for (int i = model.first[sa]; i < model.first[sa + 1]; ++i) {
          const int next = model.next_state[i];
          if (local[next] >= 0) {
            block(k, local[next]) -= gamma * model.probability[i];
          } else {
            rhs[k] += gamma * model.probability[i] * values[next];
          }
        }
      }
      const Eigen::FullPivLU<Eigen::MatrixXd> lu(block);
      if (!lu.isInvertible()) return SingularPolicy();
      const Eigen::VectorXd solution = lu.solve(rhs);
      for (int k = 0; k < size; ++k) {
        values[order[begin + k]] = solution[k];
        local[order[begin + k]] = -1;
      }
    }
    begin = end;
  }
  return values;
}

int EvaluateDeterministicPolicyIteratively(const BellmanModel& model, std::span<const int> actions,
                                           double gamma, double tolerance, int max_sweeps,
                                           std::vector<double>* values, double* last_change) {
  const int n = model.num_states;
  std::vector<double> next(n);
  int sweeps = 0;
  double change = std::numeric_limits<double>::infinity();
  while (sweeps < max_sweeps) {
    change = 0.0;
    for (int s = 0; s < n; ++s) {
      next[s] = model.Backup(s, actions[s], gamma, values->data());
      change = std::max(change, std::abs(next[s] - (*values)[s]));
    }
    values->swap(next);
    ++sweeps;
    if (change < tolerance || change == 0.0) break;
  }
  *last_change = change;
  return sweeps;
}

}  // namespace taxirl
