// TabularModel: the full model of a Taxi World game, for the tabular solvers and the
// exact scorer.
//
// For each (state, action) it lists every outcome (probability, next state, reward,
// terminal), taken from ListOutcomes(), the same rules the simulator samples. Outcomes are
// stored flat (CSR layout): those of (s, a) are the indices
// [first_outcome[s*kNumActions + a], first_outcome[s*kNumActions + a + 1]).
// Immutable after Build(); safe to share between threads.
#pragma once

#include <cstdint>
#include <ostream>
#include <vector>

#include "common/game/taxi_world.h"

namespace taxirl {

struct TabularModel {
  GameConfig config;
  int num_states = 0;
  std::vector<int32_t> first_outcome;  // num_states * kNumActions + 1 entries
  std::vector<int32_t> next_state;
  std::vector<double> probability;
  std::vector<double> reward;
  std::vector<uint8_t> terminal;
  std::vector<double> start_probability;  // per state; sums to 1
  std::vector<ActionMask> action_mask;    // per state

  // `config` must be valid.
  static TabularModel Build(const GameConfig& config);

  int begin(int state, int action) const { return first_outcome[state * kNumActions + action]; }
  int end(int state, int action) const { return first_outcome[state * kNumActions + action + 1]; }
  int num_outcomes() const { return static_cast<int>(next_state.size()); }
};

enum class ModelFormat { kCsv, kJson };

// CSV: header `state,action,probability,next_state,reward,terminal`, one row per outcome.
// JSON: {"game":..., "num_states":..., "num_actions":6, "transitions":[[s,a,p,s',r,t],...]}.
// Numbers print as the shortest decimal that reads back exactly.
void WriteModel(const TabularModel& model, ModelFormat format, std::ostream& out);

}  // namespace taxirl
