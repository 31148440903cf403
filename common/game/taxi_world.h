// Taxi World: the rules of the game, its state encoding and a Gymnasium-style simulator.
//
// Two games share one set of rules (SPEC 1-2):
//   - classic: one passenger, state for state the Taxi-v3 of Gymnasium (500 states);
//   - three passengers: the game of the course note, 1500 states.
// Rainy roads and the reward settings apply to both.
//
// The rules live in one place in taxi_world.cc: a table of the dry outcome of every
// (state, action), computed at compile time. ListOutcomes() lists every outcome of one
// action from it (rain and respawns added), TabularModel (tabular_model.h) records that
// list, and the simulator's Step() reads the same table, so the two cannot disagree
// (tests/common/game/simulator_vs_model_test.cc samples one against the other).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

#include "common/base/random.h"
#include "common/base/status.h"

namespace taxirl {

inline constexpr int kGridSize = 5;
inline constexpr int kNumStands = 4;
inline constexpr int kInTaxi = 4;  // passenger location meaning "aboard"
inline constexpr int kNumActions = 6;
inline constexpr int kClassicStates = 500;
inline constexpr int kThreePassengerDeliveries = 3;
// The largest number of distinct outcomes of one action: the 12 respawns of a dropoff.
inline constexpr int kMaxOutcomes = 12;

// The map, exactly as Gymnasium draws it: '|' is a wall, ':' an open crossing.
inline constexpr std::array<std::string_view, 7> kMap = {
    "+---------+", "|R: | : :G|", "| : | : : |", "| : : : : |",
    "| | : | : |", "|Y| : |B: |", "+---------+",
};

enum Action : int {
  kSouth = 0,  // row + 1
  kNorth = 1,  // row - 1
  kEast = 2,   // col + 1
  kWest = 3,   // col - 1
  kPickup = 4,
  kDropoff = 5,
};

// "South", "North", ...; and its one-letter form for the grid ('v', '^', '>', '<', 'P', 'D').
std::string_view ActionName(int action);
char ActionSymbol(int action);

enum class Game { kClassic, kThreePassengers };
std::string_view GameName(Game game);  // "classic" or "three"

// The states of `game`: 500 classic ones, or as many for each number of passengers
// already delivered (1500).
constexpr int NumStates(Game game) {
  return game == Game::kClassic ? kClassicStates : kThreePassengerDeliveries * kClassicStates;
}

struct Stand {
  int row;
  int col;
};
// R, G, Y, B: stands 0..3.
inline constexpr std::array<Stand, kNumStands> kStands = {{{0, 0}, {0, 4}, {4, 0}, {4, 3}}};
inline constexpr std::array<char, kNumStands> kStandLetters = {'R', 'G', 'Y', 'B'};

// The reward of each kind of step. The defaults are the game.
struct RewardSettings {
  double step = -1.0;      // every step not covered below (the "living reward")
  double delivery = 20.0;  // dropping the passenger at the destination
  double illegal = -10.0;  // a pickup or dropoff that the rules do not allow
};

struct GameConfig {
  Game game = Game::kThreePassengers;
  // Rainy roads: the probability that a move goes the intended way. 1 means dry roads;
  // Gymnasium's rainy default is 0.8.
  double move_success_probability = 1.0;
  RewardSettings rewards;
  // Steps after which an episode is truncated (not terminated).
  int time_limit = 200;

  bool rainy() const { return move_success_probability < 1.0; }
  int num_states() const { return NumStates(game); }
  // Says which field is wrong and what it accepts.
  Status Validate() const;
  // "three passengers, rainy p=0.8, rewards -1/+20/-10"
  std::string Describe() const;
};

struct TaxiState {
  int row = 0;
  int col = 0;
  int passenger = 0;    // 0..3 at a stand, 4 = in the taxi
  int destination = 0;  // 0..3
  int delivered = 0;    // passengers already delivered (three-passenger game), 0..2

  bool operator==(const TaxiState&) const = default;
};

// ((row*5 + col)*5 + passenger)*4 + destination + 500*delivered.
inline int EncodeState(const TaxiState& s) {
  return (((s.row * kGridSize + s.col) * 5 + s.passenger) * 4 + s.destination) +
         kClassicStates * s.delivered;
}
inline TaxiState DecodeState(int state) {
  TaxiState s;
  s.delivered = state / kClassicStates;
  int rest = state % kClassicStates;
  s.destination = rest % 4;
  rest /= 4;
  s.passenger = rest % 5;
  rest /= 5;
  s.col = rest % kGridSize;
  s.row = rest / kGridSize;
  return s;
}

// Which actions are allowed (SPEC 1), one bit per action.
class ActionMask {
 public:
  constexpr ActionMask() = default;
  constexpr explicit ActionMask(uint8_t bits) : bits_(bits) {}
  static constexpr ActionMask All() { return ActionMask(0x3F); }
  constexpr bool allows(int action) const { return (bits_ >> action) & 1; }
  constexpr uint8_t bits() const { return bits_; }
  int count() const { return __builtin_popcount(bits_); }
  constexpr bool operator==(const ActionMask&) const = default;

 private:
  uint8_t bits_ = 0;
};

// South if row<4; North if row>0; East/West if no wall that way; Pickup on the waiting
// passenger's stand; Dropoff with the passenger aboard on any stand.
ActionMask ComputeActionMask(const TaxiState& state);

// True when the map has an open crossing from (row, col) one step in direction `move`.
bool CanMove(int row, int col, int move);

struct Outcome {
  double probability;
  int next_state;
  double reward;
  bool terminal;
};

struct OutcomeList {
  std::array<Outcome, kMaxOutcomes> items;
  int size = 0;
  const Outcome* begin() const { return items.data(); }
  const Outcome* end() const { return items.data() + size; }
};

// The rules: every distinct outcome of `action` in `state`; outcomes with the same
// next state, reward and termination are merged. Probabilities sum to 1. A state outside
// [0, config.num_states()) or an action outside [0, kNumActions) is a programmer error:
// it aborts with a message.
void ListOutcomes(const GameConfig& config, int state, int action, OutcomeList* outcomes);

// The start distribution: uniform over the 300 states with the passenger at a stand other
// than the destination (and nothing delivered). `index` in [0, 300) picks one, in
// increasing state order.
inline constexpr int kNumStartStates = 300;
int StartState(int index);

struct Observation {
  int state;
  ActionMask action_mask;
};

struct StepResult {
  int state;
  double reward;
  bool terminated;  // the episode ended in a terminal state
  bool truncated;   // the time limit ended the episode; the state is not terminal
  ActionMask action_mask;
};

// One game being played. Reset() as Gymnasium: with a seed it reseeds, without it the
// stream goes on. Step() must not be called after an episode ended, before Reset().
// An action outside [0, kNumActions) or a state outside the game is a programmer error:
// Step() and SetState() print what they got and abort, never read past the rules' table
// (a user's input is checked before it gets here). Allocation-free. Not thread-safe: one
// TaxiWorld per thread.
class TaxiWorld {
 public:
  // `config` must be valid (GameConfig::Validate()).
  explicit TaxiWorld(const GameConfig& config);

  Observation Reset(uint64_t seed);
  Observation Reset();
  StepResult Step(int action);  // `action` in [0, kNumActions)

  // Puts the game in `state` (in [0, config().num_states())) with `elapsed_steps` (in
  // [0, time_limit)) already taken (tests, `taxi watch`).
  void SetState(int state, int elapsed_steps = 0);

  int state() const { return state_; }
  int elapsed_steps() const { return elapsed_steps_; }
  const GameConfig& config() const { return config_; }
  Rng& rng() { return rng_; }

 private:
  GameConfig config_;
  Rng rng_;
  int state_ = 0;
  int elapsed_steps_ = 0;
};

}  // namespace taxirl
