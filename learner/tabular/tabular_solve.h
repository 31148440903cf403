// SolveTabular: one tabular algorithm of SPEC 5 run in-process and judged exactly, what
// `taxi solve` runs.
//
// The model-based solvers (value iteration, policy iteration, modified policy iteration)
// work on the full model; the evaluators (direct evaluation, TD(0)) and the control
// learners (Q-learning, SARSA, expected SARSA) learn from the simulator only, and the model
// judges them: the evaluators against the exact V^pi, the control learners by the exact
// score of their greedy policy. `seconds` is the solver's own time: building the model and
// the exact scorer are not in it.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "common/base/status.h"
#include "common/game/taxi_world.h"
#include "learner/tabular/exact_score.h"
#include "learner/tabular/modified_policy_iteration.h"
#include "learner/tabular/policy_iteration.h"
#include "learner/tabular/sampled_evaluation.h"
#include "learner/tabular/schedule.h"
#include "learner/tabular/td_control.h"
#include "learner/tabular/value_iteration.h"

namespace taxirl {

enum class TabularAlgorithm {
  kValueIteration,
  kPolicyIteration,
  kModifiedPolicyIteration,
  kDirectEvaluation,
  kTd,
  kQLearning,
  kSarsa,
  kExpectedSarsa,
};

// Every algorithm by its SPEC 7 name ("value-iteration", ...), in the order of SPEC 7.
const std::vector<std::pair<std::string, TabularAlgorithm>>& TabularAlgorithmNames();
std::string_view TabularAlgorithmName(TabularAlgorithm algorithm);
bool IsModelBased(TabularAlgorithm algorithm);
bool IsEvaluator(TabularAlgorithm algorithm);
// Q-learning, SARSA and expected SARSA learn Q; the others compute V.
bool LearnsQ(TabularAlgorithm algorithm);

// One situation of the game drawn on the 5x5 grid: where the passenger is (a stand 0..3 or
// kInTaxi), where it is bound (0..3) and, in the three-passenger game, how many passengers
// were already delivered.
struct GridSituation {
  int passenger = 0;
  int destination = 1;
  int delivered = 0;

  // The state of the taxi at (row, col) in this situation.
  int StateAt(int row, int col) const {
    return EncodeState({row, col, passenger, destination, delivered});
  }
  // The passenger cannot wait at its own destination, and `delivered` must fit the game.
  // The message names the fields with `prefix` ("--show-" gives "--show-delivered: ...").
  Status Validate(const GameConfig& game, std::string_view prefix) const;
};

// Which states the sampled evaluators start their episodes in.
enum class EvaluationStarts {
  kAllReachable,  // exploring starts: every reachable state gets an estimate
  kGame,          // the game's own start distribution
};

struct TabularSolveOptions {
  TabularAlgorithm algorithm = TabularAlgorithm::kValueIteration;
  GameConfig game;
  // Discount, in (0, 1]; 1 only where the policy (or the optimal one) ends every episode.
  double gamma = 0.99;
  // Seeds the game and the learners' draws (not used by the model-based solvers).
  uint64_t seed = 1;

  // Model-based: stop when a sweep changes V by less than this; >= 0.
  double tolerance = ValueIterationOptions{}.tolerance;
  // Model-based: the iteration cap; 0 means the algorithm's own. An explicit cap on value
  // iteration returns V_k, not converged, where the others fail.
  int max_iterations = 0;
  PolicyEvaluationMethod evaluation = PolicyEvaluationMethod::kExact;
  int evaluation_sweeps = ModifiedPolicyIterationOptions{}.evaluation_sweeps;

  // Evaluators: "optimal", "random", or the name of a policy file (policy_csv.h) whose
  // actions, one per state, are in policy_actions.
  std::string policy = "optimal";
  std::vector<int> policy_actions;
  int64_t episodes = DirectEvaluationOptions{}.episodes;
  EvaluationStarts starts = EvaluationStarts::kAllReachable;

  // TD and control: the step budget and schedules; unset means the algorithm's default.
  std::optional<int64_t> max_steps;
  std::optional<double> alpha;
  std::optional<double> alpha_final;
  std::optional<Schedule::Kind> alpha_schedule;
  double epsilon = 0.1;
  std::optional<double> epsilon_final;
  Schedule::Kind epsilon_schedule = Schedule::Kind::kConstant;
  int64_t check_interval = TdControlOptions{}.check_interval;
  bool stop_when_solved = true;
  double initial_q = 0.0;

  // Value iteration: keep V_k and the greedy policy of this situation after every sweep.
  std::optional<GridSituation> record_sweeps;

  // Says which option is wrong and what it accepts ("gamma: required ..., got ...").
  Status Validate() const;
};

// Value iteration after sweep k, on the grid of one situation: cell row * 5 + col.
struct SweepPicture {
  int sweep = 0;
  std::vector<double> values;  // V_k, 25 cells
  std::vector<int> actions;    // greedy in V_k, 25 cells
};

// What every algorithm reports; fields that do not apply stay unset.
struct TabularSolveResult {
  std::vector<double> values;  // V, or max_a Q for the Q learners
  std::vector<int> policy;     // greedy (the evaluators: the policy's likeliest action)
  std::vector<double> q;       // num_states x kNumActions: learnt, or backed up from V
  std::optional<int64_t> iterations;
  std::optional<bool> converged;  // model-based
  std::optional<int64_t> sweeps;
  std::optional<double> bellman_residual;
  std::optional<int64_t> env_steps;
  std::optional<int64_t> episodes;
  std::optional<int64_t> checks;
  std::optional<int64_t> steps_to_solve;   // -1: not solved within the budget
  std::optional<double> seconds_to_solve;  // -1: not solved within the budget
  std::optional<double> best_gap;
  std::optional<EvaluationError> value_error;
  std::vector<SweepPicture> sweep_pictures;  // with record_sweeps
  double seconds = 0.0;
  PolicyScore score;
  size_t reachable_states = 0;
};

// Runs options.algorithm. InvalidArgument when the user's choices caused the failure (a bad
// option, a policy file, gamma = 1 with values that diverge); other codes otherwise.
Result<TabularSolveResult> SolveTabular(const TabularSolveOptions& options);

}  // namespace taxirl
