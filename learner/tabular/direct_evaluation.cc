// Direct evaluation: V(s) = the average of the discounted returns observed after each visit
// of s, over whole episodes of a fixed policy. A truncated episode's returns are completed
// with the current estimate of its last state, since the episode did not really end there.
#include <chrono>

#include "learner/tabular/sampled_evaluation.h"

namespace taxirl {

Result<SampledEvaluationResult> RunDirectEvaluation(const GameConfig& game,
                                                    std::span<const double> policy,
                                                    std::span<const int> start_states,
                                                    const DirectEvaluationOptions& options) {
  if (Status status = options.Validate(); !status.ok()) return status;
  const auto start = std::chrono::steady_clock::now();
  SampledEvaluationResult result;
  const int n = game.num_states();
  result.values.assign(n, 0.0);
  result.visits.assign(n, 0);
  std::vector<double> return_sum(n, 0.0);
  TaxiWorld world(game);
  world.Reset(options.seed);
  Rng draws(Rng::DeriveSeed(options.seed, 1));
  std::vector<int> states;
  std::vector<double> rewards;

  for (int64_t episode = 0; episode < options.episodes; ++episode) {
    // One episode of the policy.
    int state = BeginEvaluationEpisode(start_states, &world, &draws);
    states.clear();
    rewards.clear();
    StepResult step;
    do {
      states.push_back(state);
      step = world.Step(SampleAction(&policy[state * kNumActions], &draws));
      rewards.push_back(step.reward);
      state = step.state;
    } while (!step.terminated && !step.truncated);
    result.env_steps += static_cast<int64_t>(states.size());

    // Returns, from the end back; after a truncation the future is the estimate of s_T.
    double future = step.terminated ? 0.0 : result.values[state];
    for (size_t t = states.size(); t-- > 0;) {
      future = rewards[t] + options.gamma * future;
      const int s = states[t];
      return_sum[s] += future;
      ++result.visits[s];
    }
    for (int s : states) result.values[s] = return_sum[s] / static_cast<double>(result.visits[s]);
  }
  result.episodes = options.episodes;
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace taxirl
