#include "deploy/cli/scored_policy.h"

#include <functional>
#include <memory>
#include <utility>

#include "common/base/random.h"
#include "common/files/checkpoint_network.h"
#include "common/net/actor_critic_net.h"
#include "learner/tabular/policy_csv.h"
#include "learner/tabular/sampled_evaluation.h"

namespace taxirl::commands {
namespace {

// Mean undiscounted return over `episodes` episodes, in the game's own rewards; every
// episode ends by termination or by the time limit.
double SampledMeanReturn(const GameConfig& game, const std::function<int(int, Rng*)>& policy,
                         int episodes, uint64_t seed) {
  TaxiWorld world(game);
  Rng action_rng(Rng::DeriveSeed(seed, 1));
  double total = 0.0;
  for (int episode = 0; episode < episodes; ++episode) {
    int state = episode == 0 ? world.Reset(seed).state : world.Reset().state;
    while (true) {
      const StepResult step = world.Step(policy(state, &action_rng));
      total += step.reward;
      state = step.state;
      if (step.terminated || step.truncated) break;
    }
  }
  return total / episodes;
}

}  // namespace

Result<ScoredPolicy> LoadCheckpointPolicy(const std::string& path) {
  Result<Checkpoint> checkpoint = LoadCheckpoint(path);
  if (!checkpoint.ok()) return checkpoint.status();
  // One state per forward pass, as the agent acts: a batched product may round the last
  // bits differently, and the scores should not depend on a batch size.
  const std::unique_ptr<ActorCriticNet> net = NetworkFromCheckpoint(*checkpoint);
  NetworkPolicies policies = ComputePolicies(net.get(), checkpoint->masking);
  ScoredPolicy scored{.source = "checkpoint " + path,
                      .trained_on = checkpoint->game,
                      .game = checkpoint->game,
                      .gamma = checkpoint->gamma,
                      .greedy = std::move(policies.greedy),
                      .probabilities = std::move(policies.probabilities),
                      .checkpoint = std::move(*checkpoint)};
  return scored;
}

Result<ScoredPolicy> LoadPolicyFile(const std::string& path, double gamma) {
  Result<GamePolicyTable> policy = ReadGamePolicyTable(path);
  if (!policy.ok()) return policy.status();
  ScoredPolicy scored;
  scored.source = "tabular policy " + path;
  scored.gamma = gamma;
  scored.game.game = policy->game;
  scored.greedy = std::move(policy->table.actions);
  return scored;
}

PolicyScores ScorePolicy(const ScoredPolicy& scored, int sample_episodes, uint64_t sample_seed) {
  const ExactScorer scorer(scored.game, scored.gamma);
  PolicyScores scores;
  scores.greedy = scorer.ScoreDeterministic(scored.greedy);
  const bool stochastic = !scored.probabilities.empty();
  if (stochastic) scores.stochastic = scorer.ScoreStochastic(scored.probabilities);
  if (sample_episodes == 0) return scores;
  scores.sampled_greedy = SampledMeanReturn(
      scored.game, [&](int state, Rng*) { return scored.greedy[state]; }, sample_episodes,
      sample_seed);
  if (stochastic) {
    scores.sampled_stochastic = SampledMeanReturn(
        scored.game,
        [&](int state, Rng* rng) {
          return SampleAction(&scored.probabilities[static_cast<size_t>(state) * kNumActions], rng);
        },
        sample_episodes, sample_seed);
  }
  return scores;
}

}  // namespace taxirl::commands
