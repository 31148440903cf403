// What `taxi eval` scores: the greedy (and stochastic) policy of a checkpoint's network, or
// a tabular policy from `taxi solve --out`, with the game it is scored on; and its exact
// scores (learner/tabular/exact_score.h), with sampled mean returns beside them when asked.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "common/base/status.h"
#include "common/files/checkpoint.h"
#include "common/game/taxi_world.h"
#include "learner/tabular/exact_score.h"

namespace taxirl::commands {

struct ScoredPolicy {
  std::string source;                    // "checkpoint F" or "tabular policy F"
  std::optional<GameConfig> trained_on;  // unknown for a policy file
  GameConfig game;                       // scored on: trained_on, unless changed
  double gamma = 0.99;                   // of Q*, for the optimal-action share
  std::vector<int> greedy;               // one action per state
  std::vector<double> probabilities;     // row-major states x actions; empty: deterministic
  std::optional<Checkpoint> checkpoint;  // what the file holds besides the policy
};

// The network of a checkpoint, its masked greedy and stochastic policies, on its game and
// with its gamma. The checkpoint's own errors (missing, corrupt) as LoadCheckpoint.
Result<ScoredPolicy> LoadCheckpointPolicy(const std::string& path);
// A policy file (learner/tabular/policy_csv.h) on the game its rows say, dry. InvalidArgument for
// a file that is not one.
Result<ScoredPolicy> LoadPolicyFile(const std::string& path, double gamma);

struct PolicyScores {
  PolicyScore greedy;
  std::optional<PolicyScore> stochastic;  // a network's; a tabular policy is deterministic
  std::optional<double> sampled_greedy;   // mean undiscounted return, with sample_episodes
  std::optional<double> sampled_stochastic;
};

// The exact scores on policy.game; with sample_episodes > 0 also the mean return of that
// many episodes of each policy, from seed sample_seed.
PolicyScores ScorePolicy(const ScoredPolicy& policy, int sample_episodes, uint64_t sample_seed);

}  // namespace taxirl::commands
