// Q-learning (Watkins 1989) with epsilon-greedy exploration, from Taxi World samples only:
//   Q(s,a) <- (1 - alpha) Q(s,a) + alpha [r + gamma max_a' Q(s',a')],
// with max_a' Q(s',a') replaced by 0 when the episode terminated; after a truncation s' is
// an ordinary state, so the update bootstraps from it.
#include "learner/tabular/td_control.h"

namespace taxirl {

Result<TdControlResult> RunQLearning(const ExactScorer& scorer, const TdControlOptions& options) {
  if (Status status = options.Validate(); !status.ok()) return status;
  TdControlResult result;
  TaxiWorld world(scorer.model().config);
  Rng exploration(Rng::DeriveSeed(options.seed, 1));
  result.q.assign(static_cast<size_t>(scorer.model().num_states) * kNumActions, options.initial_q);
  ControlProgress progress(scorer, options, &result);
  const double gamma = options.gamma;
  const double budget = static_cast<double>(options.max_steps);

  int state = world.Reset(options.seed).state;
  int64_t step = 0;
  while (step < options.max_steps) {
    const double progress_fraction = static_cast<double>(step) / budget;
    const double alpha = options.alpha.At(progress_fraction);
    const double epsilon = options.epsilon.At(progress_fraction);
    double* q_row = &result.q[state * kNumActions];
    const int action = EpsilonGreedyAction(q_row, epsilon, &exploration);
    const StepResult next = world.Step(action);
    ++step;

    double next_value = 0.0;  // V(terminal) = 0
    if (!next.terminated) {
      const double* next_row = &result.q[next.state * kNumActions];
      next_value = next_row[GreedyAction(next_row)];
    }
    q_row[action] += alpha * (next.reward + gamma * next_value - q_row[action]);

    state = next.state;
    if (next.terminated || next.truncated) {
      ++result.episodes;
      state = world.Reset().state;
    }
    if (progress.AfterStep(step)) break;
  }
  progress.Finish(step);
  return result;
}

}  // namespace taxirl
