// Expected SARSA (van Seijen et al. 2009): TD control from Taxi World samples whose target
// averages over the epsilon-greedy policy instead of sampling a',
//   Q(s,a) <- (1 - alpha) Q(s,a) + alpha [r + gamma sum_a' pi(a'|s') Q(s',a')],
//   pi(a'|s') = epsilon / |A| + (1 - epsilon) [a' = argmax Q(s',.)],
// with the expectation replaced by 0 when the episode terminated; a truncated episode
// bootstraps from its last state.
#include "learner/tabular/td_control.h"

namespace taxirl {

Result<TdControlResult> RunExpectedSarsa(const ExactScorer& scorer,
                                         const TdControlOptions& options) {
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
      double sum = 0.0;
      for (int a = 0; a < kNumActions; ++a) sum += next_row[a];
      next_value = epsilon * sum / kNumActions + (1.0 - epsilon) * next_row[GreedyAction(next_row)];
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
