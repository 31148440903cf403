// TD(0) policy evaluation (Sutton 1988) from Taxi World samples of a fixed policy:
//   V(s) <- (1 - alpha) V(s) + alpha [r + gamma V(s')],
// with V(s') = 0 when the episode terminated; after a truncation s' is an ordinary state and
// the update bootstraps from it.
#include <chrono>

#include "learner/tabular/sampled_evaluation.h"

namespace taxirl {

Result<SampledEvaluationResult> RunTdEvaluation(const GameConfig& game,
                                                std::span<const double> policy,
                                                std::span<const int> start_states,
                                                const TdEvaluationOptions& options) {
  if (Status status = options.Validate(); !status.ok()) return status;
  const auto start = std::chrono::steady_clock::now();
  SampledEvaluationResult result;
  const int n = game.num_states();
  result.values.assign(n, 0.0);
  result.visits.assign(n, 0);
  TaxiWorld world(game);
  world.Reset(options.seed);
  Rng draws(Rng::DeriveSeed(options.seed, 1));
  const double budget = static_cast<double>(options.max_steps);

  int state = BeginEvaluationEpisode(start_states, &world, &draws);
  for (int64_t step = 0; step < options.max_steps; ++step) {
    const double alpha = options.alpha.At(static_cast<double>(step) / budget);
    const StepResult next = world.Step(SampleAction(&policy[state * kNumActions], &draws));
    const double next_value = next.terminated ? 0.0 : result.values[next.state];
    result.values[state] +=
        alpha * (next.reward + options.gamma * next_value - result.values[state]);
    ++result.visits[state];
    state = next.state;
    if (next.terminated || next.truncated) {
      ++result.episodes;
      state = BeginEvaluationEpisode(start_states, &world, &draws);
    }
  }
  result.env_steps = options.max_steps;
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace taxirl
