// Where `taxi eval` and `taxi watch` take their agent from: --checkpoint FILE (a network of
// taxi train) or --policy FILE (a tabular policy of taxi solve --out), exactly one, and
// --rainy P to put it in another rain than its own.
#pragma once

#include <CLI/CLI.hpp>
#include <optional>
#include <string>

#include "common/game/taxi_world.h"

namespace taxirl::commands {

struct PolicySource {
  std::string checkpoint;
  std::string policy;
  std::optional<double> rainy;  // probability that a move goes as intended

  // `game` in the rain of --rainy, when it was given.
  void ApplyRain(GameConfig* game) const {
    if (rainy) game->move_success_probability = *rainy;
  }
};

// Adds --checkpoint, --policy (excluding each other) and --rainy; `rainy_use` says what the
// rain is for ("Score", "Drive").
void AddPolicySourceOptions(CLI::App* app, PolicySource* source, const std::string& rainy_use);

// "--checkpoint, --policy: required one of them" unless exactly one was given; "" then.
std::string PolicySourceError(const PolicySource& source);

}  // namespace taxirl::commands
