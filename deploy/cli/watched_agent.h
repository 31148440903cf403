// The agent `taxi watch` shows: the network of a checkpoint, or a tabular policy from
// `taxi solve --out`, each seen through what it makes of a state (action probabilities,
// the most likely action, V(s)).
#pragma once

#include <array>
#include <functional>
#include <optional>
#include <string>

#include "common/base/status.h"
#include "common/game/taxi_world.h"

namespace taxirl::commands {

// What the agent makes of one state.
struct StateView {
  std::array<float, kNumActions> probabilities{};
  int greedy = 0;
  std::optional<double> value;  // V(s) in game rewards, when the agent has one
};
using Agent = std::function<StateView(int state)>;

// The agent and the game it drives in.
struct Watched {
  Agent agent;
  GameConfig game;
  std::string description;
};

// The network of a checkpoint on the game it was trained on; V(s) is its critic, in game
// rewards (divided by the run's reward scale).
Result<Watched> FromCheckpoint(const std::string& path);
// A policy file (policy_csv.h) on the game its number of rows says (500: classic, 1500:
// three passengers), dry; V(s) from its value column when it has one.
Result<Watched> FromPolicyCsv(const std::string& path);

}  // namespace taxirl::commands
