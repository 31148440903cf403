// taxi eval: scores a policy exactly (the expected return from the model, not a sample):
// the greedy and the stochastic policy of a checkpoint's network, each with its
// invalid-action mask, or a tabular policy from `taxi solve --out`. It is scored on the game
// it was trained on, or in another rain with --rainy. A sampled mean return can be shown
// beside the exact scores, never instead.
#include <cmath>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "common/base/format.h"
#include "common/base/json_text.h"
#include "common/cli/cli.h"
#include "common/files/checkpoint.h"
#include "common/game/taxi_world.h"
#include "deploy/cli/commands.h"
#include "deploy/cli/policy_source.h"
#include "deploy/cli/scored_policy.h"
#include "learner/tabular/exact_score.h"

namespace taxirl::commands {
namespace {

// Everything the command line sets.
struct EvalFlags {
  PolicySource source;
  double gamma = 0.99;  // a policy file's; a checkpoint has its own
  bool json = false;
  int sample_episodes = 0;
  uint64_t sample_seed = 1;
};

void AddEvalOptions(CLI::App* app, EvalFlags* flags) {
  AddPolicySourceOptions(app, &flags->source, "Score");
  app->add_option("--gamma", flags->gamma,
                  "With --policy: the discount of Q* for the optimal-action share (a checkpoint "
                  "uses its own)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  app->add_flag("--json", flags->json, "Print one JSON object on stdout instead of the report");
  app->add_option("--sample-episodes", flags->sample_episodes,
                  "Also show the mean return of this many sampled episodes of each policy "
                  "(0: none)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app->add_option("--sample-seed", flags->sample_seed, "Seed of the sampled episodes")
      ->capture_default_str();
}

std::string Fixed(double value, int digits) {
  char buffer[48];
  std::snprintf(buffer, sizeof buffer, "%.*f", digits, value);
  return buffer;
}

// "score 7.9300, gap 0.0000, optimal actions 100.0%, solved", or "..., not solved (needs
// gap < 0.01)".
std::string ScoreLine(const PolicyScore& score, bool with_verdict) {
  std::string line = "score " + Fixed(score.score, 4) + ", gap " + Fixed(score.gap, 4) +
                     ", optimal actions " + Fixed(100.0 * score.optimal_action_share, 1) + "%";
  if (!with_verdict) return line;
  return line +
         (score.solved ? ", solved" : ", not solved (needs gap < " + ShortNumber(kSolvedGap) + ")");
}

// Where the policy was scored, and whether that is where it was trained.
std::string ScoredOn(const ScoredPolicy& scored) {
  if (!scored.trained_on) {
    return scored.game.Describe() + " (the policy file's game, dry unless --rainy)";
  }
  if (scored.trained_on->Describe() == scored.game.Describe()) {
    return scored.game.Describe() + " (as trained)";
  }
  return scored.game.Describe() + " (--rainy; trained on " + scored.trained_on->Describe() + ")";
}

nlohmann::ordered_json Maybe(const std::optional<double>& value) {
  return value ? nlohmann::ordered_json(*value) : nlohmann::ordered_json(nullptr);
}

void WriteJson(const EvalFlags& flags, const ScoredPolicy& scored, const PolicyScores& scores) {
  const Checkpoint* c = scored.checkpoint ? &*scored.checkpoint : nullptr;
  nlohmann::ordered_json report;
  report["algorithm"] = c ? nlohmann::ordered_json(AlgorithmName(c->algorithm)) : "tabular";
  report["game"] = GameName(scored.game.game);
  report["game_config"] = scored.game.Describe();
  report["trained_game_config"] = scored.trained_on
                                      ? nlohmann::ordered_json(scored.trained_on->Describe())
                                      : nlohmann::ordered_json(nullptr);
  report["rainy"] = scored.game.rainy()
                        ? nlohmann::ordered_json(scored.game.move_success_probability)
                        : nlohmann::ordered_json(nullptr);
  report["gamma"] = scored.gamma;
  if (c) report["seed"] = c->seed;
  report["score"] = scores.greedy.score;
  report["optimal_score"] = scores.greedy.optimal_score;
  report["gap"] = scores.greedy.gap;
  report["optimal_action_share"] = scores.greedy.optimal_action_share;
  report["solved"] = scores.greedy.solved;
  if (scores.stochastic) {
    report["stochastic_score"] = scores.stochastic->score;
    report["stochastic_gap"] = scores.stochastic->gap;
    report["stochastic_optimal_action_share"] = scores.stochastic->optimal_action_share;
  }
  if (c) {
    report["masking"] = MaskingName(c->masking);
    report["network"] = c->shape.Describe();
    report["weight_version"] = c->weight_version;
    report["env_steps"] = c->counters.env_steps;
    report["updates"] = c->counters.updates;
    report["trained_seconds"] = c->counters.seconds;
  }
  if (flags.sample_episodes > 0) {
    report["sampled_episodes"] = flags.sample_episodes;
    report["sampled_greedy_mean_return"] = Maybe(scores.sampled_greedy);
    if (scores.stochastic)
      report["sampled_stochastic_mean_return"] = Maybe(scores.sampled_stochastic);
  }
  if (c) {
    report["checkpoint"] = flags.source.checkpoint;
  } else {
    report["policy"] = flags.source.policy;
  }
  std::cout << JsonText(report) << "\n";
}

void WriteText(const EvalFlags& flags, const ScoredPolicy& scored, const PolicyScores& scores) {
  std::cout << scored.source << "\n";
  if (const Checkpoint* c = scored.checkpoint ? &*scored.checkpoint : nullptr) {
    std::cout << "  trained:    " << AlgorithmName(c->algorithm) << " on " << c->game.Describe()
              << "; gamma " << ShortNumber(c->gamma) << ", seed " << c->seed << "\n"
              << "  network:    " << c->shape.Describe() << ", masking " << MaskingName(c->masking)
              << "\n"
              << "  progress:   weight version " << c->weight_version << ", "
              << c->counters.env_steps << " env steps, " << c->counters.updates << " updates, "
              << Fixed(c->counters.seconds, 2) << " s\n";
  }
  std::cout << "  scored on:  " << ScoredOn(scored) << "\n"
            << "exact scores (optimal " << Fixed(scores.greedy.optimal_score, 4) << ")\n"
            << "  greedy:     " << ScoreLine(scores.greedy, true) << "\n";
  if (scores.stochastic) {
    std::cout << "  stochastic: " << ScoreLine(*scores.stochastic, false) << "\n";
  }
  if (scores.sampled_greedy) {
    std::cout << "sampled mean return over " << flags.sample_episodes << " episodes (seed "
              << flags.sample_seed << "): greedy " << Fixed(*scores.sampled_greedy, 3);
    if (scores.sampled_stochastic)
      std::cout << ", stochastic " << Fixed(*scores.sampled_stochastic, 3);
    std::cout << "\n";
  }
}

// A diverged network (its outputs overflow: NaN probabilities) or rewards near the largest
// double (an infinite optimum) make the scores NaN or infinite, which must not pass for a
// result. The scores are still printed; this says why they mean nothing. Empty when every
// score is finite.
std::string NonFiniteScores(const PolicyScores& scores) {
  auto finite = [](const PolicyScore& score) {
    return std::isfinite(score.score) && std::isfinite(score.gap);
  };
  if (finite(scores.greedy) && (!scores.stochastic || finite(*scores.stochastic))) return "";
  std::string what =
      "the exact scores are not finite numbers (greedy score " + ShortNumber(scores.greedy.score);
  if (scores.stochastic) what += ", stochastic score " + ShortNumber(scores.stochastic->score);
  return what + ", optimal " + ShortNumber(scores.greedy.optimal_score) +
         "): the network's weights diverged (its outputs overflow) or the game's rewards are "
         "too large for its returns to be summed";
}

}  // namespace

int Eval(int argc, const char* const* argv) {
  CLI::App app(
      "Score a policy exactly, from the model: the greedy and the stochastic policy of a "
      "checkpoint's network, or a tabular policy of taxi solve, on the game it was trained on "
      "or in another rain.",
      argv[0]);
  bool quiet = false;
  EvalFlags flags;
  cli::AddStandardOptions(&app, &quiet);
  AddEvalOptions(&app, &flags);
  if (auto exit_code = cli::Parse(&app, argc, argv)) return *exit_code;
  if (const std::string error = PolicySourceError(flags.source); !error.empty()) {
    std::cerr << argv[0] << ": error: " << error << "\n";
    return cli::kExitUsage;
  }
  if (!flags.source.policy.empty() && !(flags.gamma > 0.0)) {
    std::cerr << argv[0] << ": error: --gamma: required a number in (0, 1], got "
              << ShortNumber(flags.gamma) << "\n";
    return cli::kExitUsage;
  }
  cli::PrintEffectiveOptions(app, quiet);

  Result<ScoredPolicy> scored = flags.source.checkpoint.empty()
                                    ? LoadPolicyFile(flags.source.policy, flags.gamma)
                                    : LoadCheckpointPolicy(flags.source.checkpoint);
  if (!scored.ok()) {
    std::cerr << argv[0] << ": error: " << scored.status().message() << "\n";
    return flags.source.policy.empty() ? cli::kExitFailure : cli::kExitUsage;
  }
  flags.source.ApplyRain(&scored->game);
  const PolicyScores scores = ScorePolicy(*scored, flags.sample_episodes, flags.sample_seed);
  if (flags.json) {
    WriteJson(flags, *scored, scores);
  } else {
    WriteText(flags, *scored, scores);
  }
  std::cout.flush();
  if (const std::string error = NonFiniteScores(scores); !error.empty()) {
    std::cerr << argv[0] << ": error: " << error << "\n";
    return cli::kExitFailure;
  }
  return std::cout ? cli::kExitOk : cli::kExitFailure;
}

}  // namespace taxirl::commands
