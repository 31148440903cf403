// ExactScorer: how good a policy is, computed exactly from the model (SPEC 4).
//
// score(pi) is the expected undiscounted return of one episode from the start
// distribution under the time limit, by finite-horizon dynamic programming over the model.
// The optimal score is the best any policy reaches (the same DP with a max); Q* (for the
// optimal-action share) comes from value iteration with the given gamma. Both are computed
// once, at construction. "Solved" means gap < kSolvedGap for the policy scored.
// Immutable after construction; const methods are safe to call from several threads.
#pragma once

#include <span>
#include <vector>

#include "common/game/tabular_model.h"
#include "learner/tabular/bellman_model.h"

namespace taxirl {

inline constexpr double kSolvedGap = 0.01;

struct PolicyScore {
  double score = 0.0;
  double optimal_score = 0.0;
  double gap = 0.0;                   // optimal_score - score
  double optimal_action_share = 0.0;  // over the states reachable from the start
  bool solved = false;                // gap < kSolvedGap
};

class ExactScorer {
 public:
  // `config` must be valid; gamma in (0, 1).
  explicit ExactScorer(const GameConfig& config, double gamma = 0.99);

  const TabularModel& model() const { return model_; }
  double optimal_score() const { return optimal_score_; }
  double gamma() const { return gamma_; }
  // Q*(s, a), row-major num_states x kNumActions.
  const std::vector<double>& optimal_q() const { return optimal_q_; }
  // States reachable from the start distribution under some policy.
  const std::vector<int>& reachable_states() const { return reachable_states_; }

  // A deterministic policy: one action per state (num_states entries).
  PolicyScore ScoreDeterministic(std::span<const int> actions) const;
  // A stochastic policy: action probabilities, row-major num_states x kNumActions. The
  // optimal-action share uses its most likely action (lowest index on ties).
  PolicyScore ScoreStochastic(std::span<const double> probabilities) const;

 private:
  struct Workspace;  // per-thread buffers, defined in exact_score.cc

  // The score of the policy whose transitions over the reachable states are in `workspace`.
  double ScorePolicyChain(Workspace* workspace) const;
  PolicyScore Finish(double score, int optimal_actions) const;

  TabularModel model_;
  double gamma_;
  double optimal_score_ = 0.0;
  std::vector<double> optimal_q_;
  std::vector<int> reachable_states_;
  BellmanModel bellman_;
  std::vector<int32_t> position_of_;  // state -> index in reachable_states_, -1 if unreachable
  std::vector<int32_t> start_positions_;
  // Start probabilities relative to the largest (all 1 for the uniform start), and their
  // sum: the expectation is sum(w v) / sum(w), so that 2379 / 300 prints as 7.93.
  std::vector<double> start_weights_;
  double start_weight_sum_ = 0.0;
};

}  // namespace taxirl
