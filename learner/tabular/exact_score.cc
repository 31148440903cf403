// Exact scoring (SPEC 4).
//
// A policy's score is computed on its chain: the reachable states (whose successors are
// reachable too, so no other value is ever read), renumbered 0..R-1, each with the policy's
// expected reward and its non-terminal transitions. Two ways to run the finite-horizon DP
//   V_0 = 0,  V_{t+1}(s) = r_pi(s) + sum_s' P_pi(s, s') V_t(s'),  score = E_start V_H,
// give the same numbers:
//   - when every state of the chain has one successor (a deterministic policy on a dry
//     classic game), V_H is a sum of rewards along a path, found by binary lifting in
//     O(R log H) instead of O(R H);
//   - otherwise the plain DP, stopped early once V_{t+1} = V_t (then all later V are equal).
//     For speed it sweeps a padded layout: the self-loop (walls, illegal pickups and
//     dropoffs) as one coefficient, up to kEllWidth other successors in fixed columns that
//     vectorise as gathers (as many columns as pay off), and the rest (respawns, mixtures
//     of many actions) listed apart.
#include "learner/tabular/exact_score.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>

#include "learner/tabular/value_iteration.h"

namespace taxirl {

// Reused across calls, one per thread: const methods may run concurrently.
struct ExactScorer::Workspace {
  // The policy's chain over reachable positions.
  std::vector<double> reward;
  std::vector<int32_t> first;
  std::vector<int32_t> next;
  std::vector<double> probability;
  // The DP layout: self-loop probability, kEllWidth padded columns (column k of position i
  // at k * R + i), and the remaining transitions as (position, probability, next).
  std::vector<int> others;  // successors other than itself, per position
  std::vector<double> self;
  std::vector<double> column_probability;
  std::vector<int32_t> column_next;
  std::vector<int32_t> extra_position;
  std::vector<double> extra_probability;
  std::vector<int32_t> extra_next;
  // DP values at two consecutive times.
  std::vector<double> current;
  std::vector<double> upcoming;
  // Binary lifting: after 2^k steps from position i, the position reached (R = ended) and
  // the rewards collected; level k at offset k * (R + 1).
  std::vector<int32_t> jump;
  std::vector<double> jump_reward;

  void Clear() {
    reward.clear();
    first.clear();
    next.clear();
    probability.clear();
  }

  // True when every one of the `num_positions` positions has at most one successor, with
  // probability 1: the chain is a set of paths.
  bool HasSingleSuccessors(int num_positions) const;
  // Binary lifting on such a chain: the jumps of 2^k steps for every k up to `horizon`.
  void BuildJumps(int num_positions, int horizon);
  // The rewards collected in `horizon` steps from `position`, by the jumps.
  double PathReward(int32_t position, int num_positions, int horizon) const;
  // The padded columns that make a sweep cheapest, and the layout of the chain into them.
  int CheapestWidth(int num_positions);
  void LayOut(int num_positions, int width);
  // The plain DP over that layout, into `current`, stopped early when V_{t+1} = V_t.
  void SweepHorizon(int num_positions, int width, int horizon);
};

namespace {

// Q* is computed far below the tie tolerance so that ties (several shortest routes) are
// recognised: the VI error is at most kQTolerance * gamma / (1 - gamma), relative.
constexpr double kQTolerance = 1e-12;
// Successors other than itself that a position keeps in the padded columns: the four moves.
constexpr int kEllWidth = 4;

bool IsOptimalAction(const double* q_row, int action) {
  return TiesWithBest(q_row[action], *std::max_element(q_row, q_row + kNumActions));
}

}  // namespace

ExactScorer::ExactScorer(const GameConfig& config, double gamma)
    : model_(TabularModel::Build(config)), gamma_(gamma) {
  if (!(gamma > 0.0 && gamma < 1.0)) {
    std::fprintf(stderr, "ExactScorer: required gamma in (0, 1), got %g\n", gamma);
    std::abort();
  }
  bellman_ = BellmanModel::Build(model_);
  reachable_states_ = ReachableStates(model_);
  position_of_.assign(model_.num_states, -1);
  for (size_t i = 0; i < reachable_states_.size(); ++i) {
    const int s = reachable_states_[i];
    position_of_[s] = static_cast<int32_t>(i);
    if (model_.start_probability[s] > 0.0) {
      start_positions_.push_back(static_cast<int32_t>(i));
      start_weights_.push_back(model_.start_probability[s]);
    }
  }
  const double largest = *std::max_element(start_weights_.begin(), start_weights_.end());
  for (double& w : start_weights_) {
    w /= largest;
    start_weight_sum_ += w;
  }

  // Q* by value iteration, to a tolerance relative to the size of the values. Rounding may
  // keep the change a few ulps above the target: then stop at the cap.
  std::vector<double> values(model_.num_states, 0.0);
  std::vector<double> scratch;
  double change = std::numeric_limits<double>::infinity();
  constexpr int kMaxSweeps = 1'000'000;
  for (int sweeps = 0; sweeps < kMaxSweeps;) {
    double scale = 1.0;
    bool finite = true;
    for (double v : values) {
      scale = std::max(scale, std::abs(v));
      finite = finite && std::isfinite(v);
    }
    // Rewards near the largest double (--step-reward 1e308) overflow the values, which then
    // never converge: without this stop, 1,000,000 sweeps, seconds in which the learner
    // answers nobody. The scores are not finite either way, and say so.
    if (!finite) break;
    if (change < kQTolerance * scale) break;
    sweeps += SweepUntilConverged(bellman_, gamma_, kQTolerance * scale, 1000, &values, &scratch,
                                  &change);
  }
  optimal_q_ = ComputeQ(bellman_, gamma_, values);

  // The optimal score: the finite-horizon DP with a max over actions.
  std::vector<double> current(model_.num_states, 0.0);
  std::vector<double> upcoming(model_.num_states, 0.0);
  for (int t = 0; t < model_.config.time_limit; ++t) {
    for (int s : reachable_states_) {
      double best = -std::numeric_limits<double>::infinity();
      for (int a = 0; a < kNumActions; ++a) {
        best = std::max(best, bellman_.Backup(s, a, 1.0, current.data()));
      }
      upcoming[s] = best;
    }
    current.swap(upcoming);
    if (current == upcoming) break;
  }
  for (size_t i = 0; i < start_positions_.size(); ++i) {
    optimal_score_ += start_weights_[i] * current[reachable_states_[start_positions_[i]]];
  }
  optimal_score_ /= start_weight_sum_;
}

bool ExactScorer::Workspace::HasSingleSuccessors(int num_positions) const {
  for (int i = 0; i < num_positions; ++i) {
    const int count = first[i + 1] - first[i];
    if (!(count == 0 || (count == 1 && probability[first[i]] == 1.0))) return false;
  }
  return true;
}

void ExactScorer::Workspace::BuildJumps(int num_positions, int horizon) {
  const int ended = num_positions;  // absorbing, reward 0
  const int stride = num_positions + 1;
  const int levels = std::bit_width(static_cast<unsigned>(horizon));
  jump.resize(static_cast<size_t>(levels) * stride);
  jump_reward.resize(static_cast<size_t>(levels) * stride);
  for (int i = 0; i < num_positions; ++i) {
    jump[i] = first[i + 1] > first[i] ? next[first[i]] : ended;
    jump_reward[i] = reward[i];
  }
  jump[ended] = ended;
  jump_reward[ended] = 0.0;
  for (int k = 1; k < levels; ++k) {
    const int32_t* previous_jump = &jump[(k - 1) * stride];
    const double* previous_reward = &jump_reward[(k - 1) * stride];
    int32_t* level_jump = &jump[k * stride];
    double* level_reward = &jump_reward[k * stride];
    for (int i = 0; i < stride; ++i) {
      const int32_t middle = previous_jump[i];
      level_jump[i] = previous_jump[middle];
      level_reward[i] = previous_reward[i] + previous_reward[middle];
    }
  }
}

double ExactScorer::Workspace::PathReward(int32_t position, int num_positions, int horizon) const {
  const int stride = num_positions + 1;
  const int levels = std::bit_width(static_cast<unsigned>(horizon));
  double total = 0.0;
  for (int k = 0; k < levels; ++k) {
    if (((horizon >> k) & 1) == 0) continue;
    total += jump_reward[k * stride + position];
    position = jump[k * stride + position];
  }
  return total;
}

// Every column costs a gather per position, every listed transition about two (it is
// scattered, not vectorised).
int ExactScorer::Workspace::CheapestWidth(int num_positions) {
  const int R = num_positions;
  others.assign(R, 0);
  for (int i = 0; i < R; ++i) {
    for (int j = first[i]; j < first[i + 1]; ++j) others[i] += next[j] != i;
  }
  int width = 0;
  double best_cost = std::numeric_limits<double>::infinity();
  for (int candidate = 0; candidate <= kEllWidth; ++candidate) {
    double listed = 0.0;
    for (int i = 0; i < R; ++i) listed += std::max(0, others[i] - candidate);
    const double cost = static_cast<double>(candidate) * R + 2.0 * listed;
    if (cost < best_cost) {
      best_cost = cost;
      width = candidate;
    }
  }
  return width;
}

void ExactScorer::Workspace::LayOut(int num_positions, int width) {
  const int R = num_positions;
  self.assign(R, 0.0);
  column_probability.assign(static_cast<size_t>(width) * R, 0.0);
  column_next.resize(static_cast<size_t>(width) * R);
  extra_position.clear();
  extra_probability.clear();
  extra_next.clear();
  for (int i = 0; i < R; ++i) {
    int column = 0;
    for (int k = 0; k < width; ++k) column_next[k * R + i] = i;  // padding reads V(i)
    for (int j = first[i]; j < first[i + 1]; ++j) {
      if (next[j] == i) {
        self[i] += probability[j];
      } else if (column < width) {
        column_probability[column * R + i] = probability[j];
        column_next[column * R + i] = next[j];
        ++column;
      } else {
        extra_position.push_back(i);
        extra_probability.push_back(probability[j]);
        extra_next.push_back(next[j]);
      }
    }
  }
}

void ExactScorer::Workspace::SweepHorizon(int num_positions, int width, int horizon) {
  const int R = num_positions;
  current.assign(R, 0.0);
  upcoming.assign(R, 0.0);
  // Raw pointers, hoisted: the sweep is the scorer's hot loop.
  const double* reward_of = reward.data();
  const double* self_of = self.data();
  const double* column_probability_of = column_probability.data();
  const int32_t* column_next_of = column_next.data();
  const int extras = static_cast<int>(extra_position.size());
  const int32_t* extra_position_of = extra_position.data();
  const double* extra_probability_of = extra_probability.data();
  const int32_t* extra_next_of = extra_next.data();
  for (int t = 0; t < horizon; ++t) {
    const double* v = current.data();
    double* v_next = upcoming.data();
    for (int i = 0; i < R; ++i) v_next[i] = reward_of[i] + self_of[i] * v[i];
    for (int k = 0; k < width; ++k) {
      GatherMultiplyAdd(column_probability_of + k * R, column_next_of + k * R, v, R, v_next);
    }
    for (int e = 0; e < extras; ++e) {
      v_next[extra_position_of[e]] += extra_probability_of[e] * v[extra_next_of[e]];
    }
    bool changed = false;
    for (int i = 0; i < R; ++i) changed |= v_next[i] != v[i];
    current.swap(upcoming);
    if (!changed) break;
  }
}

double ExactScorer::ScorePolicyChain(Workspace* w) const {
  const int num_positions = static_cast<int>(reachable_states_.size());
  const int horizon = model_.config.time_limit;
  double score = 0.0;
  if (w->HasSingleSuccessors(num_positions)) {
    w->BuildJumps(num_positions, horizon);
    for (size_t j = 0; j < start_positions_.size(); ++j) {
      score += start_weights_[j] * w->PathReward(start_positions_[j], num_positions, horizon);
    }
    return score / start_weight_sum_;
  }
  const int width = w->CheapestWidth(num_positions);
  w->LayOut(num_positions, width);
  w->SweepHorizon(num_positions, width, horizon);
  for (size_t j = 0; j < start_positions_.size(); ++j) {
    score += start_weights_[j] * w->current[start_positions_[j]];
  }
  return score / start_weight_sum_;
}

PolicyScore ExactScorer::Finish(double score, int optimal_actions) const {
  PolicyScore result;
  result.score = score;
  result.optimal_score = optimal_score_;
  result.gap = optimal_score_ - score;
  result.optimal_action_share =
      static_cast<double>(optimal_actions) / static_cast<double>(reachable_states_.size());
  result.solved = result.gap < kSolvedGap;
  return result;
}

PolicyScore ExactScorer::ScoreDeterministic(std::span<const int> actions) const {
  thread_local Workspace w;
  w.Clear();
  int optimal_actions = 0;
  for (int s : reachable_states_) {
    const int sa = s * kNumActions + actions[s];
    w.first.push_back(static_cast<int32_t>(w.next.size()));
    w.reward.push_back(bellman_.expected_reward[sa]);
    for (int i = bellman_.first[sa]; i < bellman_.first[sa + 1]; ++i) {
      w.next.push_back(position_of_[bellman_.next_state[i]]);
      w.probability.push_back(bellman_.probability[i]);
    }
    optimal_actions += IsOptimalAction(&optimal_q_[s * kNumActions], actions[s]);
  }
  w.first.push_back(static_cast<int32_t>(w.next.size()));
  return Finish(ScorePolicyChain(&w), optimal_actions);
}

PolicyScore ExactScorer::ScoreStochastic(std::span<const double> probabilities) const {
  thread_local Workspace w;
  w.Clear();
  int optimal_actions = 0;
  for (int s : reachable_states_) {
    const double* row = &probabilities[s * kNumActions];
    w.first.push_back(static_cast<int32_t>(w.next.size()));
    double reward = 0.0;
    for (int a = 0; a < kNumActions; ++a) {
      if (row[a] == 0.0) continue;
      const int sa = s * kNumActions + a;
      reward += row[a] * bellman_.expected_reward[sa];
      for (int i = bellman_.first[sa]; i < bellman_.first[sa + 1]; ++i) {
        w.next.push_back(position_of_[bellman_.next_state[i]]);
        w.probability.push_back(row[a] * bellman_.probability[i]);
      }
    }
    w.reward.push_back(reward);
    const int likely = static_cast<int>(std::max_element(row, row + kNumActions) - row);
    optimal_actions += IsOptimalAction(&optimal_q_[s * kNumActions], likely);
  }
  w.first.push_back(static_cast<int32_t>(w.next.size()));
  return Finish(ScorePolicyChain(&w), optimal_actions);
}

}  // namespace taxirl
