// taxi eval: scores a saved model exactly (SPEC 4): the greedy and the stochastic policy of
// the checkpoint's network, each with its invalid-action mask, on the game it was trained
// on. A sampled mean return can be shown beside the exact scores, never instead.
#include <cmath>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <vector>

#include "common/actor_critic_net.h"
#include "common/checkpoint.h"
#include "common/checkpoint_network.h"
#include "common/cli.h"
#include "common/random.h"
#include "common/taxi_world.h"
#include "deploy/cli/commands.h"
#include "learner/exact_score.h"
#include "learner/sampled_evaluation.h"

namespace taxirl::commands {
namespace {

enum class SampledPolicy { kGreedy, kStochastic };

// Mean undiscounted return over `episodes` episodes of a policy table, in the game's own
// rewards; every episode ends by termination or by the time limit.
double SampledMeanReturn(const GameConfig& game, const NetworkPolicies& policies,
                         SampledPolicy which, int episodes, uint64_t seed) {
  TaxiWorld world(game);
  Rng action_rng(Rng::DeriveSeed(seed, 1));
  double total = 0.0;
  for (int episode = 0; episode < episodes; ++episode) {
    int state = episode == 0 ? world.Reset(seed).state : world.Reset().state;
    while (true) {
      const int action =
          which == SampledPolicy::kGreedy
              ? policies.greedy[state]
              : SampleAction(&policies.probabilities[static_cast<size_t>(state) * kNumActions],
                             &action_rng);
      const StepResult step = world.Step(action);
      total += step.reward;
      state = step.state;
      if (step.terminated || step.truncated) break;
    }
  }
  return total / episodes;
}

std::string Percent(double share) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.1f%%", 100.0 * share);
  return buffer;
}

std::string Fixed(double value, int digits) {
  char buffer[48];
  std::snprintf(buffer, sizeof buffer, "%.*f", digits, value);
  return buffer;
}

}  // namespace

int Eval(int argc, const char* const* argv) {
  CLI::App app(
      "Score a saved model exactly (SPEC 4): the greedy and the stochastic policy of the "
      "checkpoint's network on the game it was trained on.",
      argv[0]);
  bool quiet = false;
  std::string checkpoint_path;
  bool json = false;
  int sample_episodes = 0;
  uint64_t sample_seed = 1;
  cli::AddStandardOptions(&app, &quiet);
  app.add_option("--checkpoint", checkpoint_path, "Checkpoint file written by taxi train")
      ->required();
  app.add_flag("--json", json, "Print one JSON object on stdout instead of the report");
  app.add_option("--sample-episodes", sample_episodes,
                 "Also show the mean return of this many sampled episodes of each policy "
                 "(0: none)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--sample-seed", sample_seed, "Seed of the sampled episodes")
      ->capture_default_str();
  if (auto exit_code = cli::Parse(&app, argc, argv)) return *exit_code;
  cli::PrintEffectiveOptions(app, quiet);

  Result<Checkpoint> checkpoint = LoadCheckpoint(checkpoint_path);
  if (!checkpoint.ok()) {
    std::cerr << argv[0] << ": error: " << checkpoint.status().message() << "\n";
    return cli::kExitFailure;
  }

  // One state per forward pass, as the agent acts: a batched product may round the last
  // bits differently, and the scores should not depend on a batch size.
  const std::unique_ptr<ActorCriticNet> net = NetworkFromCheckpoint(*checkpoint);
  const NetworkPolicies policies = ComputePolicies(net.get(), checkpoint->masking);
  const ExactScorer scorer(checkpoint->game, checkpoint->gamma);
  const PolicyScore greedy = scorer.ScoreDeterministic(policies.greedy);
  const PolicyScore stochastic = scorer.ScoreStochastic(policies.probabilities);
  double sampled_greedy = 0.0;
  double sampled_stochastic = 0.0;
  if (sample_episodes > 0) {
    sampled_greedy = SampledMeanReturn(checkpoint->game, policies, SampledPolicy::kGreedy,
                                       sample_episodes, sample_seed);
    sampled_stochastic = SampledMeanReturn(checkpoint->game, policies, SampledPolicy::kStochastic,
                                           sample_episodes, sample_seed);
  }

  if (json) {
    nlohmann::ordered_json report;
    report["algorithm"] = AlgorithmName(checkpoint->algorithm);
    report["game"] = GameName(checkpoint->game.game);
    report["game_config"] = checkpoint->game.Describe();
    report["gamma"] = checkpoint->gamma;
    report["seed"] = checkpoint->seed;
    report["score"] = greedy.score;
    report["optimal_score"] = greedy.optimal_score;
    report["gap"] = greedy.gap;
    report["optimal_action_share"] = greedy.optimal_action_share;
    report["solved"] = greedy.solved;
    report["stochastic_score"] = stochastic.score;
    report["stochastic_gap"] = stochastic.gap;
    report["stochastic_optimal_action_share"] = stochastic.optimal_action_share;
    report["masking"] = MaskingName(checkpoint->masking);
    report["network"] = checkpoint->shape.Describe();
    report["weight_version"] = checkpoint->weight_version;
    report["env_steps"] = checkpoint->counters.env_steps;
    report["updates"] = checkpoint->counters.updates;
    report["trained_seconds"] = checkpoint->counters.seconds;
    if (sample_episodes > 0) {
      report["sampled_episodes"] = sample_episodes;
      report["sampled_greedy_mean_return"] = sampled_greedy;
      report["sampled_stochastic_mean_return"] = sampled_stochastic;
    }
    report["checkpoint"] = checkpoint_path;
    std::cout << report.dump() << "\n";
  } else {
    const Checkpoint& c = *checkpoint;
    std::cout << "checkpoint " << checkpoint_path << "\n"
              << "  trained:    " << AlgorithmName(c.algorithm) << " on " << c.game.Describe()
              << "; gamma " << c.gamma << ", seed " << c.seed << "\n"
              << "  network:    " << c.shape.Describe() << ", masking " << MaskingName(c.masking)
              << "\n"
              << "  progress:   weight version " << c.weight_version << ", " << c.counters.env_steps
              << " env steps, " << c.counters.updates << " updates, "
              << Fixed(c.counters.seconds, 2) << " s\n"
              << "exact scores (optimal " << Fixed(greedy.optimal_score, 4) << ")\n"
              << "  greedy:     score " << Fixed(greedy.score, 4) << ", gap "
              << Fixed(greedy.gap, 4) << ", optimal actions "
              << Percent(greedy.optimal_action_share) << ", "
              << (greedy.solved ? "solved" : "not solved") << "\n"
              << "  stochastic: score " << Fixed(stochastic.score, 4) << ", gap "
              << Fixed(stochastic.gap, 4) << ", optimal actions "
              << Percent(stochastic.optimal_action_share) << "\n";
    if (sample_episodes > 0) {
      std::cout << "sampled mean return over " << sample_episodes << " episodes (seed "
                << sample_seed << "): greedy " << Fixed(sampled_greedy, 3) << ", stochastic "
                << Fixed(sampled_stochastic, 3) << "\n";
    }
  }
  std::cout.flush();
  return std::cout ? cli::kExitOk : cli::kExitFailure;
}

}  // namespace taxirl::commands
