// Model-free control from Taxi World samples (SPEC 5): Q-learning (Watkins 1989), SARSA
// (Rummery and Niranjan 1994) and expected SARSA (van Seijen et al. 2009). One loop runs
// them; they differ only in the target of the update
//   Q(s,a) <- (1 - alpha) Q(s,a) + alpha [r + gamma * next],
// next = max_a' Q(s',a') (Q-learning), Q(s',a') for the epsilon-greedy action a' drawn in s'
// and then taken (SARSA, on-policy), or
//   sum_a' pi(a'|s') Q(s',a'),  pi(a'|s') = epsilon / |A| + (1 - epsilon) [a' = argmax Q(s',.)]
// (expected SARSA); next = 0 when the episode terminated, and a truncated episode bootstraps
// from its last state (truncation is not termination; SARSA still draws a' there).
// The behaviour policy is epsilon-greedy. Every `check_interval` steps the greedy policy
// (argmax Q, lowest index on ties) is scored exactly; the run records when it was first
// solved (gap < kSolvedGap) and the best gap it reached.
#pragma once

#include <cstdint>
#include <vector>

#include "common/base/status.h"
#include "common/game/action_choice.h"
#include "common/game/taxi_world.h"
#include "learner/tabular/exact_score.h"
#include "learner/tabular/schedule.h"

namespace taxirl {

struct TdControlOptions {
  // Discount, in (0, 1]. Episodes are truncated at the time limit, so 1 is allowed.
  double gamma = 0.99;
  // Step size, in (0, 1]; its progress is env steps / max_steps.
  Schedule alpha = {Schedule::Kind::kConstant, 0.1, 0.1, 1.0};
  // Exploration rate of the epsilon-greedy behaviour policy, in [0, 1].
  Schedule epsilon = {Schedule::Kind::kConstant, 0.1, 0.1, 1.0};
  // Budget of environment steps; >= 1.
  int64_t max_steps = 2'000'000;
  // Score the greedy policy exactly every this many steps; >= 1.
  int64_t check_interval = 5'000;
  // Stop at the first check that finds the greedy policy solved.
  bool stop_when_solved = true;
  // Every Q(s, a) starts here (0 is optimistic when rewards are mostly negative).
  double initial_q = 0.0;
  // Seeds the game and the exploration; the run is reproducible from it.
  uint64_t seed = 1;

  Status Validate() const;
};

struct TdControlResult {
  std::vector<double> q;         // num_states x kNumActions, row-major
  std::vector<int> policy;       // greedy in q
  int64_t env_steps = 0;         // steps taken in total
  int64_t episodes = 0;          // episodes finished (terminated or truncated)
  int64_t checks = 0;            // exact scorings done
  bool solved = false;           // a check found the greedy policy solved
  int64_t steps_to_solve = -1;   // env steps at the first solved check, -1 if none
  double seconds_to_solve = -1;  // solver time at that check, -1 if none
  double best_gap = 0.0;         // smallest gap over all checks
  PolicyScore final_score;       // the greedy policy at the end of the run
  double seconds = 0.0;          // the whole run, exact checks included
};

// Each needs `scorer` built for the same game (scorer.model().config).
Result<TdControlResult> RunQLearning(const ExactScorer& scorer, const TdControlOptions& options);
Result<TdControlResult> RunSarsa(const ExactScorer& scorer, const TdControlOptions& options);
Result<TdControlResult> RunExpectedSarsa(const ExactScorer& scorer,
                                         const TdControlOptions& options);

// Epsilon-greedy: uniform over all actions with probability epsilon, else greedy.
inline int EpsilonGreedyAction(const double* q_row, double epsilon, Rng* rng) {
  if (epsilon > 0.0 && rng->UniformDouble() < epsilon) {
    return static_cast<int>(rng->UniformInt(kNumActions));
  }
  return GreedyAction(q_row);
}

// The bookkeeping every control learner shares: the exact checks, the solved step and the
// final report. Not thread-safe.
class ControlProgress {
 public:
  ControlProgress(const ExactScorer& scorer, const TdControlOptions& options,
                  TdControlResult* result);
  // Call after every step; scores the greedy policy when a check is due. Returns true
  // when the run should stop (solved, with stop_when_solved).
  bool AfterStep(int64_t env_steps) {
    return env_steps % options_.check_interval == 0 && Check(env_steps);
  }
  // Fills the end-of-run fields of the result.
  void Finish(int64_t env_steps);

 private:
  bool Check(int64_t env_steps);
  double Elapsed() const;

  const ExactScorer& scorer_;
  const TdControlOptions& options_;
  TdControlResult* result_;
  int64_t start_ns_;
  std::vector<int> policy_;
};

}  // namespace taxirl
