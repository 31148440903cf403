#include "common/game/taxi_world.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "common/base/format.h"

namespace taxirl {
namespace {

// A programmer error: the caller broke the documented range of an argument.
[[noreturn]] void FailOutOfRange(const char* function, const char* what, int value, int end) {
  std::fprintf(stderr, "%s: required %s in [0, %d), got %d\n", function, what, end, value);
  std::abort();
}

constexpr std::array<int, 4> kRowDelta = {1, -1, 0, 0};
constexpr std::array<int, 4> kColDelta = {0, 0, 1, -1};
// The two ways a rainy move can slip, in action order; pickup and dropoff do not slip.
constexpr std::array<std::array<int, 2>, kNumActions> kSlip = {{{kEast, kWest},
                                                                {kEast, kWest},
                                                                {kSouth, kNorth},
                                                                {kSouth, kNorth},
                                                                {kPickup, kPickup},
                                                                {kDropoff, kDropoff}}};

// Bit `move` of kOpenMoves[row][col] is set when that move leaves the cell; read off kMap
// once, at compile time, so the walls have one source.
constexpr std::array<std::array<uint8_t, kGridSize>, kGridSize> ComputeOpenMoves() {
  std::array<std::array<uint8_t, kGridSize>, kGridSize> open{};
  for (int row = 0; row < kGridSize; ++row) {
    for (int col = 0; col < kGridSize; ++col) {
      const std::string_view line = kMap[1 + row];
      uint8_t bits = 0;
      if (row < kGridSize - 1) bits |= 1 << kSouth;
      if (row > 0) bits |= 1 << kNorth;
      if (line[2 * col + 2] == ':') bits |= 1 << kEast;
      if (line[2 * col] == ':') bits |= 1 << kWest;
      open[row][col] = bits;
    }
  }
  return open;
}
constexpr auto kOpenMoves = ComputeOpenMoves();

// The stand at (row, col), or -1.
constexpr std::array<std::array<int8_t, kGridSize>, kGridSize> ComputeStandAt() {
  std::array<std::array<int8_t, kGridSize>, kGridSize> stand{};
  for (auto& row : stand) row.fill(-1);
  for (int i = 0; i < kNumStands; ++i)
    stand[kStands[i].row][kStands[i].col] = static_cast<int8_t>(i);
  return stand;
}
constexpr auto kStandAt = ComputeStandAt();

constexpr int Encode(int row, int col, int passenger, int destination) {
  return ((row * kGridSize + col) * 5 + passenger) * 4 + destination;
}

// What a deterministic step earns: which of the three reward settings applies.
enum RewardKind : uint8_t { kStepReward, kIllegalReward, kDeliveryReward };

// The dry outcome of one action in one state: SPEC 1 itself, `delivered` carried along.
// A delivery is listed as terminal; the three-passenger respawn is put in its place by
// ListOutcomes() and Step().
struct DryOutcome {
  int16_t next_state;  // state index, 0..1499
  RewardKind reward;
  uint8_t next_mask;  // ActionMask bits of next_state, so a step needs one look-up
};

constexpr uint8_t ComputeMaskBits(int row, int col, int passenger) {
  uint8_t bits = kOpenMoves[row][col];
  const int stand = kStandAt[row][col];
  if (passenger < kInTaxi && stand == passenger) bits |= 1 << kPickup;
  if (passenger == kInTaxi && stand >= 0) bits |= 1 << kDropoff;
  return bits;
}

constexpr DryOutcome ComputeDryOutcome(int full_state, int action) {
  const int offset = full_state / kClassicStates * kClassicStates;
  const int state = full_state - offset;
  const int destination = state % 4;
  const int passenger = state / 4 % 5;
  const int col = state / 20 % kGridSize;
  const int row = state / 100;
  const int stand = kStandAt[row][col];
  int next = state;
  RewardKind reward = kStepReward;
  if (action < kPickup) {  // a move; a blocked one stays put
    if ((kOpenMoves[row][col] >> action) & 1) {
      next = Encode(row + kRowDelta[action], col + kColDelta[action], passenger, destination);
    }
  } else if (action == kPickup) {
    if (passenger < kInTaxi && stand == passenger) {
      next = Encode(row, col, kInTaxi, destination);
    } else {
      reward = kIllegalReward;
    }
  } else if (passenger == kInTaxi && stand == destination) {  // dropoff: delivered
    next = Encode(row, col, destination, destination);
    reward = kDeliveryReward;
  } else if (passenger == kInTaxi && stand >= 0) {  // left at another stand
    next = Encode(row, col, stand, destination);
  } else {
    reward = kIllegalReward;
  }
  return {static_cast<int16_t>(next + offset), reward,
          ComputeMaskBits(next / 100, next / 20 % kGridSize, next / 4 % 5)};
}

// The rules tabulated once, at compile time, for the simulator's fast path and for
// ListOutcomes(). Indexed by the full state (not the classic part), so that a step's
// chain of dependent operations is one load.
constexpr int kMaxStates = NumStates(Game::kThreePassengers);
constexpr std::array<std::array<DryOutcome, kNumActions>, kMaxStates> ComputeDryTable() {
  std::array<std::array<DryOutcome, kNumActions>, kMaxStates> table{};
  for (int state = 0; state < kMaxStates; ++state) {
    for (int action = 0; action < kNumActions; ++action) {
      table[state][action] = ComputeDryOutcome(state, action);
    }
  }
  return table;
}
constexpr auto kDry = ComputeDryTable();

double RewardOf(const RewardSettings& rewards, RewardKind kind) {
  // A look-up, not a branch: step and illegal alternate at random under a random policy.
  const double by_kind[3] = {rewards.step, rewards.illegal, rewards.delivery};
  return by_kind[kind];
}

void AddOutcome(OutcomeList* outcomes, double probability, int next_state, double reward,
                bool terminal) {
  for (int i = 0; i < outcomes->size; ++i) {
    Outcome& o = outcomes->items[i];
    if (o.next_state == next_state && o.reward == reward && o.terminal == terminal) {
      o.probability += probability;
      return;
    }
  }
  outcomes->items[outcomes->size++] = {probability, next_state, reward, terminal};
}

// True when a delivery, with `delivered` passengers already in, brings the next passenger
// rather than ending the game.
bool RespawnsAfterDelivery(const GameConfig& config, int delivered) {
  return config.game == Game::kThreePassengers && delivered < kThreePassengerDeliveries - 1;
}

}  // namespace

std::string_view ActionName(int action) {
  static constexpr std::array<std::string_view, kNumActions> kNames = {
      "South", "North", "East", "West", "Pickup", "Dropoff"};
  return action >= 0 && action < kNumActions ? kNames[action] : "?";
}

char ActionSymbol(int action) {
  static constexpr std::array<char, kNumActions> kSymbols = {'v', '^', '>', '<', 'P', 'D'};
  return action >= 0 && action < kNumActions ? kSymbols[action] : '?';
}

std::string_view GameName(Game game) { return game == Game::kClassic ? "classic" : "three"; }

Status GameConfig::Validate() const {
  if (!(move_success_probability >= 0.0 && move_success_probability <= 1.0)) {
    return Status::InvalidArgument("rainy: required a probability in [0, 1], got " +
                                   std::to_string(move_success_probability));
  }
  if (time_limit < 1) {
    return Status::InvalidArgument("time limit: required at least 1 step, got " +
                                   std::to_string(time_limit));
  }
  for (double reward : {rewards.step, rewards.delivery, rewards.illegal}) {
    if (!std::isfinite(reward)) {
      return Status::InvalidArgument("rewards: required finite numbers, got " +
                                     std::to_string(reward));
    }
  }
  return Status::Ok();
}

std::string GameConfig::Describe() const {
  char buffer[160];
  std::snprintf(
      buffer, sizeof(buffer), "%s, %s, rewards %g/%+g/%g, time limit %d",
      game == Game::kClassic ? "classic" : "three passengers",
      rainy() ? ("rainy p=" + ShortNumber(move_success_probability)).c_str() : "dry roads",
      rewards.step, rewards.delivery, rewards.illegal, time_limit);
  return buffer;
}

bool CanMove(int row, int col, int move) { return (kOpenMoves[row][col] >> move) & 1; }

ActionMask ComputeActionMask(const TaxiState& s) {
  return ActionMask(ComputeMaskBits(s.row, s.col, s.passenger));
}

void ListOutcomes(const GameConfig& config, int state, int action, OutcomeList* outcomes) {
  if (state < 0 || state >= config.num_states()) {
    FailOutOfRange("ListOutcomes", "a state", state, config.num_states());
  }
  if (action < 0 || action >= kNumActions) {
    FailOutOfRange("ListOutcomes", "an action", action, kNumActions);
  }
  outcomes->size = 0;
  const int delivered = state / kClassicStates;
  const RewardSettings& rewards = config.rewards;
  const DryOutcome dry = kDry[state][action];

  if (action < kPickup) {  // a move
    const double p = config.move_success_probability;
    // A blocked move stays put for sure, rain or not.
    if (dry.next_state == state || p == 1.0) {
      AddOutcome(outcomes, 1.0, dry.next_state, rewards.step, false);
      return;
    }
    if (p > 0.0) AddOutcome(outcomes, p, dry.next_state, rewards.step, false);
    // A slip is the dry move that way: into a wall it stays put.
    for (int slip : kSlip[action]) {
      AddOutcome(outcomes, (1.0 - p) / 2.0, kDry[state][slip].next_state, rewards.step, false);
    }
    return;
  }

  if (dry.reward != kDeliveryReward) {  // pickup, or a dropoff that delivers nobody
    AddOutcome(outcomes, 1.0, dry.next_state, RewardOf(rewards, dry.reward), false);
    return;
  }
  if (!RespawnsAfterDelivery(config, delivered)) {
    AddOutcome(outcomes, 1.0, dry.next_state, rewards.delivery, true);
    return;
  }
  // The next passenger appears at a random stand, bound for one of the other three; the
  // taxi stays where it is.
  constexpr double kRespawnProbability = 1.0 / 12.0;
  const int next_cell = state - state % 20 + kClassicStates;  // passenger 0, destination 0
  for (int passenger = 0; passenger < kNumStands; ++passenger) {
    for (int destination = 0; destination < kNumStands; ++destination) {
      if (destination == passenger) continue;
      AddOutcome(outcomes, kRespawnProbability, next_cell + passenger * 4 + destination,
                 rewards.delivery, false);
    }
  }
}

int StartState(int index) {
  // 12 (passenger, destination) pairs per taxi cell, in increasing state order.
  const int cell = index / 12;
  int pair = index % 12;
  const int passenger = pair / 3;
  int destination = pair % 3;
  if (destination >= passenger) ++destination;
  return EncodeState({cell / kGridSize, cell % kGridSize, passenger, destination, 0});
}

TaxiWorld::TaxiWorld(const GameConfig& config) : config_(config) {}

Observation TaxiWorld::Reset(uint64_t seed) {
  rng_.Seed(seed);
  return Reset();
}

Observation TaxiWorld::Reset() {
  state_ = StartState(static_cast<int>(rng_.UniformInt(kNumStartStates)));
  elapsed_steps_ = 0;
  return {state_, ComputeActionMask(DecodeState(state_))};
}

void TaxiWorld::SetState(int state, int elapsed_steps) {
  if (state < 0 || state >= config_.num_states()) {
    FailOutOfRange("TaxiWorld::SetState", "a state", state, config_.num_states());
  }
  if (elapsed_steps < 0 || elapsed_steps >= config_.time_limit) {
    FailOutOfRange("TaxiWorld::SetState", "elapsed steps", elapsed_steps, config_.time_limit);
  }
  state_ = state;
  elapsed_steps_ = elapsed_steps;
}

namespace {

// The rare step with chance in a dry game: a delivery that brings the next passenger,
// sampled from ListOutcomes()' 12 respawns. Kept out of line so that the common step
// stays small.
[[gnu::noinline]] Outcome SampleRespawn(const GameConfig& config, int state, int action, Rng& rng) {
  OutcomeList outcomes;
  ListOutcomes(config, state, action, &outcomes);
  double u = rng.UniformDouble();
  const Outcome* chosen = &outcomes.items[0];
  for (const Outcome& o : outcomes) {
    chosen = &o;
    if (u < o.probability) break;
    u -= o.probability;
  }
  return *chosen;
}

// Which way a step in a rainy world goes: ListOutcomes()' list, sampled the same way, the
// intended move with p, then each slip with (1-p)/2 in kSlip order (a slip is the dry move
// that way). One draw per step, and integer selects rather than branches: under a random
// policy which way a step goes is a coin toss for the branch predictor. Out of line, so
// that the dry step stays small.
[[gnu::noinline]] int RainyDirection(const GameConfig& config, int state, int action, Rng& rng) {
  const double p = config.move_success_probability;
  const double u = rng.UniformDouble();
  const int slips = (action < kPickup) & (kDry[state][action].next_state != state) & !(u < p);
  const int second = !(u - p < (1.0 - p) / 2.0);
  return action + slips * (kSlip[action][second] - action);
}

}  // namespace

StepResult TaxiWorld::Step(int action) {
  // One unsigned compare: negative actions wrap to large values.
  if (static_cast<unsigned>(action) >= static_cast<unsigned>(kNumActions)) [[unlikely]] {
    FailOutOfRange("TaxiWorld::Step", "an action", action, kNumActions);
  }
  const int taken = config_.rainy() ? RainyDirection(config_, state_, action, rng_) : action;
  const DryOutcome dry = kDry[state_][taken];
  double reward;
  bool terminal;
  uint8_t mask;
  if (dry.reward != kDeliveryReward || !RespawnsAfterDelivery(config_, state_ / kClassicStates))
      [[likely]] {
    state_ = dry.next_state;
    reward = RewardOf(config_.rewards, dry.reward);
    terminal = dry.reward == kDeliveryReward;
    mask = dry.next_mask;
  } else {
    const Outcome next = SampleRespawn(config_, state_, action, rng_);
    state_ = next.next_state;
    reward = next.reward;
    terminal = next.terminal;
    mask = ComputeActionMask(DecodeState(state_)).bits();
  }
  ++elapsed_steps_;
  const bool truncated = !terminal && elapsed_steps_ >= config_.time_limit;
  return {state_, reward, terminal, truncated, ActionMask(mask)};
}

}  // namespace taxirl
