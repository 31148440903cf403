#include "learner/tabular/tabular_solve.h"

#include <algorithm>
#include <cmath>
#include <span>

#include "common/base/format.h"
#include "learner/tabular/bellman_model.h"
#include "learner/tabular/policy_evaluation.h"

namespace taxirl {
namespace {

// An algorithm's failure that the user's choices caused (gamma = 1 with values that
// diverge, a cap too low) is bad usage, not a broken program.
Status AsUsage(const Status& status) { return Status::InvalidArgument(status.message()); }

Schedule MakeSchedule(Schedule::Kind kind, double initial, std::optional<double> final) {
  return {kind, initial,
          final.value_or(kind == Schedule::Kind::kConstant ? initial : initial / 100), 1.0};
}

double MaxOfRow(const std::vector<double>& q, int s) {
  return *std::max_element(&q[s * kNumActions], &q[s * kNumActions] + kNumActions);
}

// Q* at the run's own gamma: the scorer's is fixed at construction, and gamma = 1 is
// outside its range.
Result<std::vector<double>> OptimalQ(const ExactScorer& scorer, const BellmanModel& bellman,
                                     double gamma) {
  if (gamma < 1.0) return scorer.optimal_q();
  ValueIterationOptions options;
  options.gamma = 1.0;
  options.tolerance = 1e-12;
  Result<ValueIterationResult> undiscounted = RunValueIteration(bellman, options);
  if (!undiscounted.ok()) return AsUsage(undiscounted.status());
  return ComputeQ(bellman, 1.0, undiscounted->values);
}

double OptimalActionShare(const ExactScorer& scorer, const std::vector<double>& optimal_q,
                          const std::vector<int>& policy) {
  int optimal = 0;
  for (int s : scorer.reachable_states()) {
    const double* row = &optimal_q[s * kNumActions];
    const double best = *std::max_element(row, row + kNumActions);
    optimal += TiesWithBest(row[policy[s]], best);
  }
  return static_cast<double>(optimal) / static_cast<double>(scorer.reachable_states().size());
}

// The picture of V_k on one situation's grid, with the greedy actions of V_k.
SweepPicture PictureOf(const BellmanModel& bellman, double gamma, const GridSituation& situation,
                       int sweep, std::span<const double> values) {
  const std::vector<int> greedy = ExtractPolicy(bellman, gamma, values);
  SweepPicture picture;
  picture.sweep = sweep;
  for (int row = 0; row < kGridSize; ++row) {
    for (int col = 0; col < kGridSize; ++col) {
      const int s = situation.StateAt(row, col);
      picture.values.push_back(values[s]);
      picture.actions.push_back(greedy[s]);
    }
  }
  return picture;
}

// The fields the three planning solvers' results share, copied into the report's result.
template <typename PlanningResult>
void CopyPlanningResult(const PlanningResult& planned, TabularSolveResult* result) {
  result->values = planned.values;
  result->policy = planned.policy;
  result->iterations = planned.iterations;
  result->bellman_residual = planned.bellman_residual;
  result->seconds = planned.seconds;
}

Status RunValueIterationInto(const TabularSolveOptions& options, const BellmanModel& bellman,
                             TabularSolveResult* result) {
  ValueIterationOptions vi;
  vi.gamma = options.gamma;
  vi.tolerance = options.tolerance;
  if (options.max_iterations > 0) {
    vi.max_iterations = options.max_iterations;
    vi.at_cap = ValueIterationOptions::AtCap::kReturnValues;
  }
  if (options.record_sweeps) {
    vi.after_sweep = [&](int sweep, std::span<const double> values) {
      result->sweep_pictures.push_back(
          PictureOf(bellman, options.gamma, *options.record_sweeps, sweep, values));
    };
  }
  Result<ValueIterationResult> r = RunValueIteration(bellman, vi);
  if (!r.ok()) return AsUsage(r.status());
  CopyPlanningResult(*r, result);
  result->converged = r->converged;
  return Status::Ok();
}

// Policy iteration and its modified form fail rather than stop at their cap: a result is
// converged.
Status RunPolicyIterationInto(const TabularSolveOptions& options, const BellmanModel& bellman,
                              TabularSolveResult* result) {
  PolicyIterationOptions pi;
  pi.gamma = options.gamma;
  pi.tolerance = options.tolerance;
  pi.evaluation = options.evaluation;
  if (options.max_iterations > 0) pi.max_iterations = options.max_iterations;
  Result<PolicyIterationResult> r = RunPolicyIteration(bellman, pi);
  if (!r.ok()) return AsUsage(r.status());
  CopyPlanningResult(*r, result);
  if (options.evaluation == PolicyEvaluationMethod::kIterative) {
    result->sweeps = r->evaluation_sweeps;
  }
  result->converged = true;
  return Status::Ok();
}

Status RunModifiedPolicyIterationInto(const TabularSolveOptions& options,
                                      const BellmanModel& bellman, TabularSolveResult* result) {
  ModifiedPolicyIterationOptions mpi;
  mpi.gamma = options.gamma;
  mpi.tolerance = options.tolerance;
  mpi.evaluation_sweeps = options.evaluation_sweeps;
  if (options.max_iterations > 0) mpi.max_iterations = options.max_iterations;
  Result<ModifiedPolicyIterationResult> r = RunModifiedPolicyIteration(bellman, mpi);
  if (!r.ok()) return AsUsage(r.status());
  CopyPlanningResult(*r, result);
  result->sweeps = r->sweeps;
  result->converged = true;
  return Status::Ok();
}

// The action probabilities of the policy the evaluators estimate.
Result<std::vector<double>> EvaluatedPolicy(const TabularSolveOptions& options,
                                            const BellmanModel& bellman,
                                            const std::vector<double>& optimal_q) {
  const int n = bellman.num_states;
  if (options.policy == "random") {
    return std::vector<double>(static_cast<size_t>(n) * kNumActions, 1.0 / kNumActions);
  }
  if (options.policy == "optimal") {
    std::vector<double> v(n);
    for (int s = 0; s < n; ++s) v[s] = MaxOfRow(optimal_q, s);
    return PolicyProbabilities(ExtractPolicy(bellman, options.gamma, v));
  }
  if (options.policy_actions.size() != static_cast<size_t>(n)) {
    return Status::InvalidArgument("policy: required optimal, random or one action per state (" +
                                   std::to_string(n) + ") read from " + options.policy + ", got " +
                                   std::to_string(options.policy_actions.size()));
  }
  return PolicyProbabilities(options.policy_actions);
}

Status RunEvaluatorInto(const TabularSolveOptions& options, const ExactScorer& scorer,
                        const BellmanModel& bellman, const std::vector<double>& optimal_q,
                        TabularSolveResult* result) {
  Result<std::vector<double>> probabilities = EvaluatedPolicy(options, bellman, optimal_q);
  if (!probabilities.ok()) return probabilities.status();
  if (options.gamma == 1.0) {
    if (Status s = CheckPolicyTerminates(scorer.model(), *probabilities); !s.ok()) return s;
  }
  Result<std::vector<double>> exact = EvaluatePolicyExactly(bellman, *probabilities, options.gamma);
  if (!exact.ok()) return AsUsage(exact.status());
  const std::vector<int> none;
  const std::span<const int> starts = options.starts == EvaluationStarts::kAllReachable
                                          ? std::span<const int>(scorer.reachable_states())
                                          : none;
  Result<SampledEvaluationResult> r = [&]() -> Result<SampledEvaluationResult> {
    if (options.algorithm == TabularAlgorithm::kDirectEvaluation) {
      DirectEvaluationOptions direct;
      direct.gamma = options.gamma;
      direct.episodes = options.episodes;
      direct.seed = options.seed;
      return RunDirectEvaluation(options.game, *probabilities, starts, direct);
    }
    TdEvaluationOptions td;
    td.gamma = options.gamma;
    if (options.max_steps) td.max_steps = *options.max_steps;
    if (options.alpha || options.alpha_schedule || options.alpha_final) {
      td.alpha = MakeSchedule(options.alpha_schedule.value_or(Schedule::Kind::kLinear),
                              options.alpha.value_or(td.alpha.initial), options.alpha_final);
    }
    td.seed = options.seed;
    return RunTdEvaluation(options.game, *probabilities, starts, td);
  }();
  if (!r.ok()) return r.status();
  const int n = bellman.num_states;
  result->values = r->values;
  result->policy.resize(n);
  for (int s = 0; s < n; ++s) {
    const double* row = &(*probabilities)[s * kNumActions];
    result->policy[s] = static_cast<int>(std::max_element(row, row + kNumActions) - row);
  }
  result->env_steps = r->env_steps;
  result->episodes = r->episodes;
  result->seconds = r->seconds;
  result->value_error = ErrorAgainst(*r, *exact);
  result->score = scorer.ScoreStochastic(*probabilities);
  return Status::Ok();
}

Status RunControlInto(const TabularSolveOptions& options, const ExactScorer& scorer,
                      TabularSolveResult* result) {
  TdControlOptions control;
  control.gamma = options.gamma;
  control.alpha = MakeSchedule(options.alpha_schedule.value_or(Schedule::Kind::kConstant),
                               options.alpha.value_or(control.alpha.initial), options.alpha_final);
  control.epsilon = MakeSchedule(options.epsilon_schedule, options.epsilon, options.epsilon_final);
  if (options.max_steps) control.max_steps = *options.max_steps;
  control.check_interval = options.check_interval;
  control.stop_when_solved = options.stop_when_solved;
  control.initial_q = options.initial_q;
  control.seed = options.seed;
  const auto run = options.algorithm == TabularAlgorithm::kQLearning ? RunQLearning
                   : options.algorithm == TabularAlgorithm::kSarsa   ? RunSarsa
                                                                     : RunExpectedSarsa;
  Result<TdControlResult> r = run(scorer, control);
  if (!r.ok()) return r.status();
  const int n = scorer.model().num_states;
  result->values.resize(n);
  for (int s = 0; s < n; ++s) result->values[s] = r->q[s * kNumActions + r->policy[s]];
  result->policy = r->policy;
  result->q = r->q;
  result->env_steps = r->env_steps;
  result->episodes = r->episodes;
  result->checks = r->checks;
  result->steps_to_solve = r->steps_to_solve;
  result->seconds_to_solve = r->seconds_to_solve;
  result->best_gap = r->best_gap;
  result->seconds = r->seconds;
  return Status::Ok();
}

}  // namespace

const std::vector<std::pair<std::string, TabularAlgorithm>>& TabularAlgorithmNames() {
  static const std::vector<std::pair<std::string, TabularAlgorithm>> names = {
      {"value-iteration", TabularAlgorithm::kValueIteration},
      {"policy-iteration", TabularAlgorithm::kPolicyIteration},
      {"modified-policy-iteration", TabularAlgorithm::kModifiedPolicyIteration},
      {"direct-evaluation", TabularAlgorithm::kDirectEvaluation},
      {"td", TabularAlgorithm::kTd},
      {"q-learning", TabularAlgorithm::kQLearning},
      {"sarsa", TabularAlgorithm::kSarsa},
      {"expected-sarsa", TabularAlgorithm::kExpectedSarsa},
  };
  return names;
}

std::string_view TabularAlgorithmName(TabularAlgorithm algorithm) {
  for (const auto& [name, value] : TabularAlgorithmNames()) {
    if (value == algorithm) return name;
  }
  return "?";
}

bool IsModelBased(TabularAlgorithm a) {
  return a == TabularAlgorithm::kValueIteration || a == TabularAlgorithm::kPolicyIteration ||
         a == TabularAlgorithm::kModifiedPolicyIteration;
}
bool IsEvaluator(TabularAlgorithm a) {
  return a == TabularAlgorithm::kDirectEvaluation || a == TabularAlgorithm::kTd;
}
bool LearnsQ(TabularAlgorithm a) { return !IsModelBased(a) && !IsEvaluator(a); }

Status GridSituation::Validate(const GameConfig& game, std::string_view prefix) const {
  const std::string p(prefix);
  if (passenger < 0 || passenger > kInTaxi || destination < 0 || destination >= kNumStands) {
    return Status::InvalidArgument(p + "passenger, " + p +
                                   "destination: required a stand (or the taxi for the "
                                   "passenger), got " +
                                   std::to_string(passenger) + " and " +
                                   std::to_string(destination));
  }
  const int max_delivered = game.game == Game::kClassic ? 0 : kThreePassengerDeliveries - 1;
  if (delivered < 0 || delivered > max_delivered) {
    return Status::InvalidArgument(p + "delivered: required a number in [0, " +
                                   std::to_string(max_delivered) + "] for this game, got " +
                                   std::to_string(delivered));
  }
  if (passenger == destination) {
    return Status::InvalidArgument(
        p + "passenger, " + p +
        "destination: required a passenger elsewhere than its destination (that situation "
        "never occurs), got both " +
        std::string(1, kStandLetters[destination]));
  }
  return Status::Ok();
}

Status TabularSolveOptions::Validate() const {
  if (Status status = game.Validate(); !status.ok()) return status;
  if (!(gamma > 0.0 && gamma <= 1.0)) {
    return Status::InvalidArgument("gamma: required a number in (0, 1], got " + ShortNumber(gamma));
  }
  if (!(tolerance >= 0.0)) {
    return Status::InvalidArgument("tolerance: required a number >= 0, got " +
                                   ShortNumber(tolerance));
  }
  if (max_iterations < 0) {
    return Status::InvalidArgument("max-iterations: required a number >= 0, got " +
                                   std::to_string(max_iterations));
  }
  if (record_sweeps) {
    if (algorithm != TabularAlgorithm::kValueIteration) {
      return Status::InvalidArgument("show-sweeps: required --algo value-iteration, got " +
                                     std::string(TabularAlgorithmName(algorithm)));
    }
    return record_sweeps->Validate(game, "show-");
  }
  return Status::Ok();
}

Result<TabularSolveResult> SolveTabular(const TabularSolveOptions& options) {
  if (Status status = options.Validate(); !status.ok()) return status;
  // Not timed: the model, the exact scorer and Q* at the run's gamma.
  const ExactScorer scorer(options.game, options.gamma < 1.0 ? options.gamma : 0.99);
  const BellmanModel bellman = BellmanModel::Build(scorer.model());
  Result<std::vector<double>> optimal_q = OptimalQ(scorer, bellman, options.gamma);
  if (!optimal_q.ok()) return optimal_q.status();

  TabularSolveResult result;
  Status status;
  switch (options.algorithm) {
    case TabularAlgorithm::kValueIteration:
      status = RunValueIterationInto(options, bellman, &result);
      break;
    case TabularAlgorithm::kPolicyIteration:
      status = RunPolicyIterationInto(options, bellman, &result);
      break;
    case TabularAlgorithm::kModifiedPolicyIteration:
      status = RunModifiedPolicyIterationInto(options, bellman, &result);
      break;
    case TabularAlgorithm::kDirectEvaluation:
    case TabularAlgorithm::kTd:
      status = RunEvaluatorInto(options, scorer, bellman, *optimal_q, &result);
      break;
    case TabularAlgorithm::kQLearning:
    case TabularAlgorithm::kSarsa:
    case TabularAlgorithm::kExpectedSarsa:
      status = RunControlInto(options, scorer, &result);
      break;
  }
  if (!status.ok()) return status;
  if (!IsEvaluator(options.algorithm)) result.score = scorer.ScoreDeterministic(result.policy);
  result.score.optimal_action_share = OptimalActionShare(scorer, *optimal_q, result.policy);
  if (result.q.empty()) result.q = ComputeQ(bellman, options.gamma, result.values);
  result.reachable_states = scorer.reachable_states().size();
  return result;
}

}  // namespace taxirl
