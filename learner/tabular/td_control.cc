#include "learner/tabular/td_control.h"

#include <chrono>
#include <limits>
#include <string>

#include "learner/tabular/option_checks.h"

namespace taxirl {
namespace {

int64_t NowNanoseconds() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// Which value of s' the update bootstraps from (td_control.h).
enum class Target {
  kMax,       // Q-learning
  kSampled,   // SARSA: the action drawn in s' is the next one taken
  kExpected,  // expected SARSA
};

// `next_row` is Q(s',.) of a state that did not terminate the episode. With kSampled,
// *next_action receives the epsilon-greedy action drawn in s'.
double NextValue(Target target, const double* next_row, double epsilon, Rng* exploration,
                 int* next_action) {
  switch (target) {
    case Target::kMax:
      return next_row[GreedyAction(next_row)];
    case Target::kSampled:
      *next_action = EpsilonGreedyAction(next_row, epsilon, exploration);
      return next_row[*next_action];
    case Target::kExpected: {
      double sum = 0.0;
      for (int a = 0; a < kNumActions; ++a) sum += next_row[a];
      return epsilon * sum / kNumActions + (1.0 - epsilon) * next_row[GreedyAction(next_row)];
    }
  }
  return 0.0;
}

// The one control loop. Off-policy targets draw each step's action in s at the start of the
// step; SARSA takes the action its target drew (and draws afresh when an episode starts).
Result<TdControlResult> RunTdControl(const ExactScorer& scorer, const TdControlOptions& options,
                                     Target target) {
  if (Status status = options.Validate(); !status.ok()) return status;
  TdControlResult result;
  TaxiWorld world(scorer.model().config);
  Rng exploration(Rng::DeriveSeed(options.seed, 1));
  result.q.assign(static_cast<size_t>(scorer.model().num_states) * kNumActions, options.initial_q);
  ControlProgress progress(scorer, options, &result);
  const double gamma = options.gamma;
  const double budget = static_cast<double>(options.max_steps);
  const bool takes_target_action = target == Target::kSampled;

  int state = world.Reset(options.seed).state;
  int action = takes_target_action ? EpsilonGreedyAction(&result.q[state * kNumActions],
                                                         options.epsilon.At(0.0), &exploration)
                                   : 0;
  int64_t step = 0;
  while (step < options.max_steps) {
    const double progress_fraction = static_cast<double>(step) / budget;
    const double alpha = options.alpha.At(progress_fraction);
    const double epsilon = options.epsilon.At(progress_fraction);
    double* q_row = &result.q[state * kNumActions];
    if (!takes_target_action) action = EpsilonGreedyAction(q_row, epsilon, &exploration);
    const StepResult next = world.Step(action);
    ++step;

    int next_action = 0;
    const double next_value =  // V(terminal) = 0
        next.terminated ? 0.0
                        : NextValue(target, &result.q[next.state * kNumActions], epsilon,
                                    &exploration, &next_action);
    q_row[action] += alpha * (next.reward + gamma * next_value - q_row[action]);

    state = next.state;
    action = next_action;
    if (next.terminated || next.truncated) {
      ++result.episodes;
      state = world.Reset().state;
      if (takes_target_action) {
        action = EpsilonGreedyAction(&result.q[state * kNumActions], epsilon, &exploration);
      }
    }
    if (progress.AfterStep(step)) break;
  }
  progress.Finish(step);
  return result;
}

}  // namespace

Result<TdControlResult> RunQLearning(const ExactScorer& scorer, const TdControlOptions& options) {
  return RunTdControl(scorer, options, Target::kMax);
}

Result<TdControlResult> RunSarsa(const ExactScorer& scorer, const TdControlOptions& options) {
  return RunTdControl(scorer, options, Target::kSampled);
}

Result<TdControlResult> RunExpectedSarsa(const ExactScorer& scorer,
                                         const TdControlOptions& options) {
  return RunTdControl(scorer, options, Target::kExpected);
}

Status TdControlOptions::Validate() const {
  if (Status s = CheckGamma(gamma); !s.ok()) return s;
  if (Status s = CheckStepSize("alpha", alpha); !s.ok()) return s;
  if (Status s = epsilon.Validate("epsilon", 0.0, 1.0); !s.ok()) return s;
  if (Status s = CheckAtLeast("max steps", max_steps, 1); !s.ok()) return s;
  if (Status s = CheckAtLeast("check interval", check_interval, 1); !s.ok()) return s;
  return Status::Ok();
}

ControlProgress::ControlProgress(const ExactScorer& scorer, const TdControlOptions& options,
                                 TdControlResult* result)
    : scorer_(scorer),
      options_(options),
      result_(result),
      start_ns_(NowNanoseconds()),
      policy_(scorer.model().num_states, 0) {
  result_->best_gap = std::numeric_limits<double>::infinity();
}

double ControlProgress::Elapsed() const { return (NowNanoseconds() - start_ns_) * 1e-9; }

bool ControlProgress::Check(int64_t env_steps) {
  for (size_t s = 0; s < policy_.size(); ++s)
    policy_[s] = GreedyAction(&result_->q[s * kNumActions]);
  const PolicyScore score = scorer_.ScoreDeterministic(policy_);
  ++result_->checks;
  result_->best_gap = std::min(result_->best_gap, score.gap);
  if (score.solved && !result_->solved) {
    result_->solved = true;
    result_->steps_to_solve = env_steps;
    result_->seconds_to_solve = Elapsed();
  }
  return result_->solved && options_.stop_when_solved;
}

void ControlProgress::Finish(int64_t env_steps) {
  result_->env_steps = env_steps;
  for (size_t s = 0; s < policy_.size(); ++s)
    policy_[s] = GreedyAction(&result_->q[s * kNumActions]);
  result_->policy = policy_;
  result_->final_score = scorer_.ScoreDeterministic(policy_);
  result_->best_gap = std::min(result_->best_gap, result_->final_score.gap);
  if (result_->final_score.solved && !result_->solved) {
    result_->solved = true;
    result_->steps_to_solve = env_steps;
    result_->seconds_to_solve = Elapsed();
  }
  result_->seconds = Elapsed();
}

}  // namespace taxirl
