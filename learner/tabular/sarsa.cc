// SARSA (Rummery and Niranjan 1994): on-policy TD control from Taxi World samples,
//   Q(s,a) <- (1 - alpha) Q(s,a) + alpha [r + gamma Q(s',a')],
// a' the epsilon-greedy action chosen in s' (and then taken). Q(s',a') is replaced by 0 when
// the episode terminated. After a truncation a' is still drawn in s' to bootstrap from, and
// the next episode starts afresh.
#include "learner/tabular/td_control.h"

namespace taxirl {

Result<TdControlResult> RunSarsa(const ExactScorer& scorer, const TdControlOptions& options) {
  if (Status status = options.Validate(); !status.ok()) return status;
  TdControlResult result;
  TaxiWorld world(scorer.model().config);
  Rng exploration(Rng::DeriveSeed(options.seed, 1));
  result.q.assign(static_cast<size_t>(scorer.model().num_states) * kNumActions, options.initial_q);
  ControlProgress progress(scorer, options, &result);
  const double gamma = options.gamma;
  const double budget = static_cast<double>(options.max_steps);

  int state = world.Reset(options.seed).state;
  int action =
      EpsilonGreedyAction(&result.q[state * kNumActions], options.epsilon.At(0.0), &exploration);
  int64_t step = 0;
  while (step < options.max_steps) {
    const double progress_fraction = static_cast<double>(step) / budget;
    const double alpha = options.alpha.At(progress_fraction);
    const double epsilon = options.epsilon.At(progress_fraction);
    const StepResult next = world.Step(action);
    ++step;

    double next_value = 0.0;  // V(terminal) = 0
    int next_action = 0;
    if (!next.terminated) {
      const double* next_row = &result.q[next.state * kNumActions];
      next_action = EpsilonGreedyAction(next_row, epsilon, &exploration);
      next_value = next_row[next_action];
    }
    double& q = result.q[state * kNumActions + action];
    q += alpha * (next.reward + gamma * next_value - q);

    state = next.state;
    action = next_action;
    if (next.terminated || next.truncated) {
      ++result.episodes;
      state = world.Reset().state;
      action = EpsilonGreedyAction(&result.q[state * kNumActions], epsilon, &exploration);
    }
    if (progress.AfterStep(step)) break;
  }
  progress.Finish(step);
  return result;
}

}  // namespace taxirl
