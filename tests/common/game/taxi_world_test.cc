// Every rule of SPEC 1-2, one behaviour per test: walls and border, pickup and dropoff,
// the start distribution, the time limit, the three-passenger respawn, rainy roads, the
// reward settings, the state encoding, the action mask and seeding.
#include "common/game/taxi_world.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <map>
#include <set>
#include <tuple>
#include <vector>

namespace taxirl {
namespace {

constexpr int kR = 0, kG = 1, kY = 2, kB = 3;

GameConfig Classic() {
  GameConfig config;
  config.game = Game::kClassic;
  return config;
}
GameConfig Three() {
  GameConfig config;
  config.game = Game::kThreePassengers;
  return config;
}
GameConfig Rainy(Game game, double p) {
  GameConfig config;
  config.game = game;
  config.move_success_probability = p;
  return config;
}

int S(int row, int col, int passenger, int destination, int delivered = 0) {
  return EncodeState({row, col, passenger, destination, delivered});
}

std::vector<Outcome> Outcomes(const GameConfig& config, int state, int action) {
  OutcomeList list;
  ListOutcomes(config, state, action, &list);
  return std::vector<Outcome>(list.begin(), list.end());
}

// The single outcome of a deterministic (state, action).
Outcome Only(const GameConfig& config, int state, int action) {
  const std::vector<Outcome> outcomes = Outcomes(config, state, action);
  EXPECT_EQ(outcomes.size(), 1u) << "state " << state << " action " << action;
  EXPECT_DOUBLE_EQ(outcomes.at(0).probability, 1.0);
  return outcomes.at(0);
}

// next state -> probability, over outcomes that must all have `reward` and not end.
std::map<int, double> MoveDistribution(const GameConfig& config, int state, int action) {
  std::map<int, double> distribution;
  for (const Outcome& o : Outcomes(config, state, action)) {
    EXPECT_EQ(o.reward, config.rewards.step);
    EXPECT_FALSE(o.terminal);
    EXPECT_EQ(distribution.count(o.next_state), 0u) << "duplicate outcome " << o.next_state;
    distribution[o.next_state] = o.probability;
  }
  return distribution;
}

// The walls of SPEC 1, written out by hand (not read from kMap): (row, col, move) that
// a wall inside the grid blocks. The border is added by BlockedByHand().
const std::set<std::tuple<int, int, int>>& InnerWalls() {
  static const auto* walls = new std::set<std::tuple<int, int, int>>{
      // between columns 1|2 in rows 0 and 1
      {0, 1, kEast},
      {0, 2, kWest},
      {1, 1, kEast},
      {1, 2, kWest},
      // between columns 0|1 in rows 3 and 4
      {3, 0, kEast},
      {3, 1, kWest},
      {4, 0, kEast},
      {4, 1, kWest},
      // between columns 2|3 in rows 3 and 4
      {3, 2, kEast},
      {3, 3, kWest},
      {4, 2, kEast},
      {4, 3, kWest},
  };
  return *walls;
}

bool BlockedByHand(int row, int col, int move) {
  if (move == kSouth && row == 4) return true;
  if (move == kNorth && row == 0) return true;
  if (move == kEast && col == 4) return true;
  if (move == kWest && col == 0) return true;
  return InnerWalls().count({row, col, move}) > 0;
}

std::pair<int, int> Moved(int row, int col, int move) {
  if (BlockedByHand(row, col, move)) return {row, col};
  constexpr int kDr[] = {1, -1, 0, 0};
  constexpr int kDc[] = {0, 0, 1, -1};
  return {row + kDr[move], col + kDc[move]};
}

// ---- walls and border -------------------------------------------------------------

TEST(TaxiWorldWalls, EachInnerWallBlocksBothDirections) {
  for (const auto& [row, col, move] : InnerWalls()) {
    SCOPED_TRACE(testing::Message() << "(" << row << "," << col << ") " << ActionName(move));
    EXPECT_FALSE(CanMove(row, col, move));
    const int state = S(row, col, kY, kG);
    const Outcome o = Only(Classic(), state, move);
    EXPECT_EQ(o.next_state, state);
    EXPECT_EQ(o.reward, -1.0);
    EXPECT_FALSE(o.terminal);
  }
  // Each wall seen from both sides: 6 walls, 12 blocked (cell, move) pairs.
  EXPECT_EQ(InnerWalls().size(), 12u);
}

TEST(TaxiWorldWalls, BorderBlocksEveryOutwardMove) {
  for (int i = 0; i < kGridSize; ++i) {
    for (const auto& [row, col, move] : std::vector<std::tuple<int, int, int>>{
             {0, i, kNorth}, {4, i, kSouth}, {i, 0, kWest}, {i, 4, kEast}}) {
      SCOPED_TRACE(testing::Message() << "(" << row << "," << col << ") " << ActionName(move));
      EXPECT_FALSE(CanMove(row, col, move));
      const int state = S(row, col, kInTaxi, kB);
      const Outcome o = Only(Classic(), state, move);
      EXPECT_EQ(o.next_state, state);
      EXPECT_EQ(o.reward, -1.0);
    }
  }
}

TEST(TaxiWorldWalls, EveryMoveOfEveryCellMatchesTheHandWrittenMap) {
  int open = 0;
  for (int row = 0; row < kGridSize; ++row) {
    for (int col = 0; col < kGridSize; ++col) {
      for (int move = kSouth; move <= kWest; ++move) {
        SCOPED_TRACE(testing::Message() << "(" << row << "," << col << ") " << ActionName(move));
        EXPECT_EQ(CanMove(row, col, move), !BlockedByHand(row, col, move));
        const auto [next_row, next_col] = Moved(row, col, move);
        for (int passenger = 0; passenger <= kInTaxi; ++passenger) {
          const Outcome o = Only(Classic(), S(row, col, passenger, kR), move);
          EXPECT_EQ(o.next_state, S(next_row, next_col, passenger, kR));
          EXPECT_EQ(o.reward, -1.0);
          EXPECT_FALSE(o.terminal);
        }
        open += CanMove(row, col, move);
      }
    }
  }
  // 100 (cell, move) pairs, 20 into the border, 12 into inner walls.
  EXPECT_EQ(open, 100 - 20 - 12);
}

TEST(TaxiWorldWalls, OpenCrossingsNextToWallsAreOpen) {
  EXPECT_TRUE(CanMove(0, 0, kEast));  // R: -> (0,1)
  EXPECT_TRUE(CanMove(2, 1, kEast));  // row 2 has no walls
  EXPECT_TRUE(CanMove(2, 2, kWest));
  EXPECT_TRUE(CanMove(3, 1, kEast));   // "| | : | : |": 1|2 open in row 3
  EXPECT_TRUE(CanMove(4, 3, kEast));   // B: -> (4,4)
  EXPECT_TRUE(CanMove(1, 1, kSouth));  // no horizontal walls
  EXPECT_TRUE(CanMove(3, 0, kNorth));
}

// ---- pickup ------------------------------------------------------------------------

TEST(TaxiWorldPickup, OnThePassengersStandBoards) {
  for (int stand = 0; stand < kNumStands; ++stand) {
    for (int destination = 0; destination < kNumStands; ++destination) {
      const auto [row, col] = kStands[stand];
      const Outcome o = Only(Classic(), S(row, col, stand, destination), kPickup);
      EXPECT_EQ(o.next_state, S(row, col, kInTaxi, destination));
      EXPECT_EQ(o.reward, -1.0);
      EXPECT_FALSE(o.terminal);
    }
  }
}

TEST(TaxiWorldPickup, OnAnotherStandIsIllegal) {
  for (int stand = 0; stand < kNumStands; ++stand) {
    for (int passenger = 0; passenger < kNumStands; ++passenger) {
      if (passenger == stand) continue;
      const auto [row, col] = kStands[stand];
      const int state = S(row, col, passenger, kB == passenger ? kR : kB);
      const Outcome o = Only(Classic(), state, kPickup);
      EXPECT_EQ(o.next_state, state);
      EXPECT_EQ(o.reward, -10.0);
      EXPECT_FALSE(o.terminal);
    }
  }
}

TEST(TaxiWorldPickup, OffAnyStandIsIllegal) {
  const int state = S(2, 2, kG, kY);
  const Outcome o = Only(Classic(), state, kPickup);
  EXPECT_EQ(o.next_state, state);
  EXPECT_EQ(o.reward, -10.0);
}

TEST(TaxiWorldPickup, WithThePassengerAboardIsIllegal) {
  for (const auto& [row, col] : std::vector<std::pair<int, int>>{{0, 0}, {4, 3}, {2, 2}}) {
    const int state = S(row, col, kInTaxi, kG);
    const Outcome o = Only(Classic(), state, kPickup);
    EXPECT_EQ(o.next_state, state);
    EXPECT_EQ(o.reward, -10.0);
    EXPECT_FALSE(o.terminal);
  }
}

// ---- dropoff -----------------------------------------------------------------------

TEST(TaxiWorldDropoff, AtTheDestinationDeliversAndTerminates) {
  for (int destination = 0; destination < kNumStands; ++destination) {
    const auto [row, col] = kStands[destination];
    const Outcome o = Only(Classic(), S(row, col, kInTaxi, destination), kDropoff);
    EXPECT_EQ(o.next_state, S(row, col, destination, destination));
    EXPECT_EQ(o.reward, 20.0);
    EXPECT_TRUE(o.terminal);
  }
}

TEST(TaxiWorldDropoff, AtAWrongStandLeavesThePassengerThere) {
  for (int stand = 0; stand < kNumStands; ++stand) {
    for (int destination = 0; destination < kNumStands; ++destination) {
      if (destination == stand) continue;
      for (const Game game : {Game::kClassic, Game::kThreePassengers}) {
        GameConfig config;
        config.game = game;
        const int delivered = game == Game::kClassic ? 0 : 1;
        const auto [row, col] = kStands[stand];
        const Outcome o = Only(config, S(row, col, kInTaxi, destination, delivered), kDropoff);
        EXPECT_EQ(o.next_state, S(row, col, stand, destination, delivered));
        EXPECT_EQ(o.reward, -1.0);
        EXPECT_FALSE(o.terminal);
      }
    }
  }
}

TEST(TaxiWorldDropoff, OffAnyStandIsIllegal) {
  const int state = S(1, 3, kInTaxi, kB);
  const Outcome o = Only(Classic(), state, kDropoff);
  EXPECT_EQ(o.next_state, state);
  EXPECT_EQ(o.reward, -10.0);
  EXPECT_FALSE(o.terminal);
}

TEST(TaxiWorldDropoff, WithoutThePassengerIsIllegalEvenAtTheDestination) {
  // Taxi on the destination, passenger waiting elsewhere; taxi on the passenger's stand.
  for (const int state : {S(4, 3, kR, kB), S(0, 0, kR, kB), S(2, 2, kY, kG)}) {
    const Outcome o = Only(Classic(), state, kDropoff);
    EXPECT_EQ(o.next_state, state);
    EXPECT_EQ(o.reward, -10.0);
    EXPECT_FALSE(o.terminal);
  }
}

// ---- start states ------------------------------------------------------------------

TEST(TaxiWorldStart, StartStatesAreThe300WithPassengerAtAnotherStand) {
  std::set<int> expected;
  for (int row = 0; row < kGridSize; ++row) {
    for (int col = 0; col < kGridSize; ++col) {
      for (int passenger = 0; passenger < kNumStands; ++passenger) {
        for (int destination = 0; destination < kNumStands; ++destination) {
          if (passenger != destination) expected.insert(S(row, col, passenger, destination));
        }
      }
    }
  }
  ASSERT_EQ(expected.size(), 300u);
  std::vector<int> listed;
  for (int i = 0; i < kNumStartStates; ++i) listed.push_back(StartState(i));
  EXPECT_TRUE(std::is_sorted(listed.begin(), listed.end()));
  EXPECT_EQ(std::set<int>(listed.begin(), listed.end()), expected);
}

TEST(TaxiWorldStart, ResetReachesAll300StartStatesUniformlyAndNoOther) {
  for (const Game game : {Game::kClassic, Game::kThreePassengers}) {
    GameConfig config;
    config.game = game;
    TaxiWorld world(config);
    world.Reset(7);
    constexpr int kResets = 300 * 1000;
    std::map<int, int> counts;
    for (int i = 0; i < kResets; ++i) {
      const Observation obs = world.Reset();
      const TaxiState s = DecodeState(obs.state);
      ASSERT_LT(s.passenger, kInTaxi);
      ASSERT_NE(s.passenger, s.destination);
      ASSERT_EQ(s.delivered, 0);
      ASSERT_EQ(world.elapsed_steps(), 0);
      ASSERT_EQ(obs.action_mask, ComputeActionMask(s));
      ++counts[obs.state];
    }
    EXPECT_EQ(counts.size(), 300u);
    // Each count is Binomial(300000, 1/300): mean 1000, sd 31.6; 7 sd either side.
    for (const auto& [state, count] : counts) {
      EXPECT_GE(count, 780) << "state " << state;
      EXPECT_LE(count, 1220) << "state " << state;
    }
  }
}

// ---- time limit --------------------------------------------------------------------

TEST(TaxiWorldTimeLimit, TheTwoHundredthStepTruncatesWithoutTerminating) {
  for (const Game game : {Game::kClassic, Game::kThreePassengers}) {
    GameConfig config;
    config.game = game;
    TaxiWorld world(config);
    world.Reset(1);
    world.SetState(S(0, 0, kG, kY));
    for (int step = 1; step < 200; ++step) {
      const StepResult r = world.Step(kNorth);  // into the border: nothing else happens
      ASSERT_FALSE(r.truncated) << "step " << step;
      ASSERT_FALSE(r.terminated) << "step " << step;
    }
    const StepResult last = world.Step(kNorth);
    EXPECT_TRUE(last.truncated);
    EXPECT_FALSE(last.terminated);
    EXPECT_EQ(last.state, S(0, 0, kG, kY));
    EXPECT_EQ(world.elapsed_steps(), 200);
  }
}

TEST(TaxiWorldTimeLimit, ResetStartsTheCountAgainAndTheLimitIsConfigurable) {
  GameConfig config = Classic();
  config.time_limit = 3;
  TaxiWorld world(config);
  world.Reset(2);
  EXPECT_FALSE(world.Step(kPickup).truncated);
  EXPECT_FALSE(world.Step(kPickup).truncated);
  EXPECT_TRUE(world.Step(kPickup).truncated);
  world.Reset();
  EXPECT_EQ(world.elapsed_steps(), 0);
  EXPECT_FALSE(world.Step(kPickup).truncated);
}

TEST(TaxiWorldTimeLimit, ADeliveryOnTheLastStepTerminatesAndIsNotTruncated) {
  TaxiWorld world(Classic());
  world.Reset(3);
  world.SetState(S(4, 3, kInTaxi, kB), 199);
  const StepResult r = world.Step(kDropoff);
  EXPECT_TRUE(r.terminated);
  EXPECT_FALSE(r.truncated);
  EXPECT_EQ(r.reward, 20.0);
}

// ---- three passengers --------------------------------------------------------------

TEST(TaxiWorldThreePassengers, DeliveryRespawnsOneOfTwelvePassengersWithProbabilityOneTwelfth) {
  for (int delivered = 0; delivered < 2; ++delivered) {
    for (int destination = 0; destination < kNumStands; ++destination) {
      const auto [row, col] = kStands[destination];
      const std::vector<Outcome> outcomes =
          Outcomes(Three(), S(row, col, kInTaxi, destination, delivered), kDropoff);
      ASSERT_EQ(outcomes.size(), 12u);
      std::set<std::pair<int, int>> pairs;
      for (const Outcome& o : outcomes) {
        const TaxiState next = DecodeState(o.next_state);
        EXPECT_DOUBLE_EQ(o.probability, 1.0 / 12.0);
        EXPECT_EQ(o.reward, 20.0);
        EXPECT_FALSE(o.terminal);
        EXPECT_EQ(next.row, row);  // the taxi stays where it is
        EXPECT_EQ(next.col, col);
        EXPECT_EQ(next.delivered, delivered + 1);
        EXPECT_LT(next.passenger, kInTaxi);
        EXPECT_NE(next.passenger, next.destination);
        pairs.insert({next.passenger, next.destination});
      }
      EXPECT_EQ(pairs.size(), 12u);  // every (stand, other destination) once
    }
  }
}

TEST(TaxiWorldThreePassengers, TheThirdDeliveryTerminates) {
  for (int destination = 0; destination < kNumStands; ++destination) {
    const auto [row, col] = kStands[destination];
    const Outcome o = Only(Three(), S(row, col, kInTaxi, destination, 2), kDropoff);
    EXPECT_EQ(o.next_state, S(row, col, destination, destination, 2));
    EXPECT_EQ(o.reward, 20.0);
    EXPECT_TRUE(o.terminal);
  }
}

TEST(TaxiWorldThreePassengers, EveryOtherRuleKeepsTheDeliveredCount) {
  for (int state = kClassicStates; state < 3 * kClassicStates; ++state) {
    const TaxiState s = DecodeState(state);
    for (int action = 0; action < kNumActions; ++action) {
      const bool delivery = action == kDropoff && s.passenger == kInTaxi &&
                            kStands[s.destination].row == s.row &&
                            kStands[s.destination].col == s.col;
      if (delivery) continue;
      // The same outcome as the classic game, shifted by 500 * delivered.
      const Outcome three = Only(Three(), state, action);
      const Outcome classic = Only(Classic(), state % kClassicStates, action);
      ASSERT_EQ(three.next_state, classic.next_state + kClassicStates * s.delivered);
      ASSERT_EQ(three.reward, classic.reward);
      ASSERT_EQ(three.terminal, classic.terminal);
    }
  }
}

TEST(TaxiWorldThreePassengers, APlayedGameDeliversThreePassengersThenEnds) {
  TaxiWorld world(Three());
  world.Reset(11);
  int deliveries = 0;
  // Each round puts the taxi on the passenger's stand (SetState), boards, puts it on the
  // destination and drops off: pickup and dropoff go through Step().
  for (int round = 0; round < 3; ++round) {
    TaxiState s = DecodeState(world.state());
    ASSERT_EQ(s.delivered, round);
    ASSERT_NE(s.passenger, kInTaxi);
    s.row = kStands[s.passenger].row;
    s.col = kStands[s.passenger].col;
    world.SetState(EncodeState(s), world.elapsed_steps());
    ASSERT_EQ(world.Step(kPickup).reward, -1.0);
    s = DecodeState(world.state());
    s.row = kStands[s.destination].row;
    s.col = kStands[s.destination].col;
    world.SetState(EncodeState(s), world.elapsed_steps());
    const StepResult r = world.Step(kDropoff);
    EXPECT_EQ(r.reward, 20.0);
    ++deliveries;
    EXPECT_EQ(r.terminated, deliveries == 3);
    const TaxiState after = DecodeState(r.state);
    EXPECT_EQ(after.row, s.row);
    EXPECT_EQ(after.col, s.col);
    if (!r.terminated) {
      EXPECT_EQ(after.delivered, deliveries);
    }
  }
}

// ---- rainy roads -------------------------------------------------------------------

TEST(TaxiWorldRainy, AnOpenMoveGoesTheIntendedWayWithPAndSlipsSidewaysWithHalfTheRest) {
  for (const double p : {0.8, 0.5, 0.3}) {
    const GameConfig config = Rainy(Game::kClassic, p);
    const std::map<int, double> south = MoveDistribution(config, S(2, 2, kR, kG), kSouth);
    ASSERT_EQ(south.size(), 3u);
    EXPECT_DOUBLE_EQ(south.at(S(3, 2, kR, kG)), p);
    EXPECT_DOUBLE_EQ(south.at(S(2, 3, kR, kG)), (1 - p) / 2);
    EXPECT_DOUBLE_EQ(south.at(S(2, 1, kR, kG)), (1 - p) / 2);
    const std::map<int, double> east = MoveDistribution(config, S(2, 2, kInTaxi, kG), kEast);
    ASSERT_EQ(east.size(), 3u);
    EXPECT_DOUBLE_EQ(east.at(S(2, 3, kInTaxi, kG)), p);
    EXPECT_DOUBLE_EQ(east.at(S(3, 2, kInTaxi, kG)), (1 - p) / 2);
    EXPECT_DOUBLE_EQ(east.at(S(1, 2, kInTaxi, kG)), (1 - p) / 2);
  }
}

TEST(TaxiWorldRainy, ABlockedIntendedMoveStaysPutWithProbabilityOne) {
  const GameConfig config = Rainy(Game::kClassic, 0.8);
  // Inner walls and the border, in all four directions.
  for (const auto& [row, col, move] :
       std::vector<std::tuple<int, int, int>>{{0, 1, kEast},
                                              {1, 2, kWest},
                                              {3, 2, kEast},
                                              {4, 1, kWest},  // walls
                                              {4, 2, kSouth},
                                              {0, 3, kNorth},
                                              {2, 4, kEast},
                                              {2, 0, kWest}}) {  // border
    SCOPED_TRACE(testing::Message() << "(" << row << "," << col << ") " << ActionName(move));
    const int state = S(row, col, kY, kB);
    const std::map<int, double> d = MoveDistribution(config, state, move);
    ASSERT_EQ(d.size(), 1u);
    EXPECT_DOUBLE_EQ(d.at(state), 1.0);
  }
}

TEST(TaxiWorldRainy, TheSimulatorNeverSlipsOnABlockedMove) {
  TaxiWorld world(Rainy(Game::kThreePassengers, 0.5));
  world.Reset(8);
  for (const auto& [row, col, move] :
       std::vector<std::tuple<int, int, int>>{{0, 1, kEast}, {4, 2, kSouth}, {2, 0, kWest}}) {
    const int state = S(row, col, kB, kG, 1);
    for (int i = 0; i < 500; ++i) {
      world.SetState(state);
      ASSERT_EQ(world.Step(move).state, state) << "(" << row << "," << col << ") " << move;
    }
  }
}

TEST(TaxiWorldRainy, APerpendicularSlipIntoAWallStaysPut) {
  const GameConfig config = Rainy(Game::kClassic, 0.8);
  // (0,1) South: slips East into the 1|2 wall (stays) or West to R.
  const std::map<int, double> d = MoveDistribution(config, S(0, 1, kG, kR), kSouth);
  ASSERT_EQ(d.size(), 3u);
  EXPECT_DOUBLE_EQ(d.at(S(1, 1, kG, kR)), 0.8);
  EXPECT_DOUBLE_EQ(d.at(S(0, 1, kG, kR)), 0.1);
  EXPECT_DOUBLE_EQ(d.at(S(0, 0, kG, kR)), 0.1);
  // (1,0) South: slips West into the border (stays) or East to (1,1).
  const std::map<int, double> border = MoveDistribution(config, S(1, 0, kG, kR), kSouth);
  ASSERT_EQ(border.size(), 3u);
  EXPECT_DOUBLE_EQ(border.at(S(2, 0, kG, kR)), 0.8);
  EXPECT_DOUBLE_EQ(border.at(S(1, 0, kG, kR)), 0.1);  // West is the border
  EXPECT_DOUBLE_EQ(border.at(S(1, 1, kG, kR)), 0.1);
}

TEST(TaxiWorldRainy, TwoBlockedSlipsAreMergedIntoOneOutcome) {
  const GameConfig config = Rainy(Game::kClassic, 0.8);
  // (3,0) North: West is the border, East the 0|1 wall: both slips stay put.
  const std::map<int, double> d = MoveDistribution(config, S(3, 0, kB, kR), kNorth);
  ASSERT_EQ(d.size(), 2u);
  EXPECT_DOUBLE_EQ(d.at(S(2, 0, kB, kR)), 0.8);
  EXPECT_DOUBLE_EQ(d.at(S(3, 0, kB, kR)), 0.2);
}

TEST(TaxiWorldRainy, EveryMoveDistributionSumsToOneWithoutDuplicates) {
  for (const Game game : {Game::kClassic, Game::kThreePassengers}) {
    for (const double p : {0.8, 0.0, 1.0}) {
      const GameConfig config = Rainy(game, p);
      for (int state = 0; state < config.num_states(); ++state) {
        for (int action = 0; action < kNumActions; ++action) {
          double total = 0;
          std::set<std::tuple<int, double, bool>> seen;
          for (const Outcome& o : Outcomes(config, state, action)) {
            EXPECT_GT(o.probability, 0.0);
            total += o.probability;
            EXPECT_TRUE(seen.insert({o.next_state, o.reward, o.terminal}).second);
          }
          ASSERT_NEAR(total, 1.0, 1e-12) << "state " << state << " action " << action;
        }
      }
    }
  }
}

TEST(TaxiWorldRainy, PickupAndDropoffStayDeterministic) {
  const GameConfig config = Rainy(Game::kClassic, 0.8);
  EXPECT_EQ(Only(config, S(0, 4, kG, kR), kPickup).next_state, S(0, 4, kInTaxi, kR));
  EXPECT_EQ(Only(config, S(0, 0, kInTaxi, kR), kDropoff).next_state, S(0, 0, kR, kR));
  EXPECT_EQ(Only(config, S(4, 0, kInTaxi, kR), kDropoff).next_state, S(4, 0, kY, kR));
  EXPECT_EQ(Only(config, S(2, 2, kInTaxi, kR), kDropoff).reward, -10.0);
}

TEST(TaxiWorldRainy, CombinesWithThreePassengers) {
  const GameConfig config = Rainy(Game::kThreePassengers, 0.8);
  const std::map<int, double> d = MoveDistribution(config, S(2, 2, kR, kG, 2), kNorth);
  ASSERT_EQ(d.size(), 3u);
  EXPECT_DOUBLE_EQ(d.at(S(1, 2, kR, kG, 2)), 0.8);
  EXPECT_DOUBLE_EQ(d.at(S(2, 3, kR, kG, 2)), 0.1);
  EXPECT_DOUBLE_EQ(d.at(S(2, 1, kR, kG, 2)), 0.1);
  EXPECT_EQ(Outcomes(config, S(4, 3, kInTaxi, kB, 1), kDropoff).size(), 12u);
}

// ---- reward settings ---------------------------------------------------------------

TEST(TaxiWorldRewards, EachKindOfStepUsesItsSetting) {
  for (const Game game : {Game::kClassic, Game::kThreePassengers}) {
    GameConfig config;
    config.game = game;
    config.rewards = {-0.5, 7.0, -3.0};
    EXPECT_EQ(Only(config, S(0, 0, kInTaxi, kG), kSouth).reward, -0.5);  // an open move
    EXPECT_EQ(Only(config, S(0, 1, kInTaxi, kG), kEast).reward, -0.5);   // into a wall
    EXPECT_EQ(Only(config, S(0, 0, kR, kG), kPickup).reward, -0.5);
    EXPECT_EQ(Only(config, S(0, 1, kR, kG), kPickup).reward, -3.0);
    EXPECT_EQ(Only(config, S(0, 0, kInTaxi, kG), kDropoff).reward, -0.5);  // wrong stand
    EXPECT_EQ(Only(config, S(0, 1, kInTaxi, kG), kDropoff).reward, -3.0);
    for (const Outcome& o : Outcomes(config, S(0, 4, kInTaxi, kG), kDropoff)) {
      EXPECT_EQ(o.reward, 7.0);
    }
    config.move_success_probability = 0.8;
    const std::vector<Outcome> rainy = Outcomes(config, S(2, 2, kR, kG), kSouth);
    EXPECT_EQ(rainy.size(), 3u);
    for (const Outcome& o : rainy) EXPECT_EQ(o.reward, -0.5);
  }
}

TEST(TaxiWorldRewards, TheDefaultsAreTheGame) {
  const GameConfig config;
  EXPECT_EQ(config.rewards.step, -1.0);
  EXPECT_EQ(config.rewards.delivery, 20.0);
  EXPECT_EQ(config.rewards.illegal, -10.0);
  EXPECT_EQ(config.time_limit, 200);
  EXPECT_EQ(config.game, Game::kThreePassengers);
  EXPECT_FALSE(config.rainy());
}

TEST(TaxiWorldConfig, ValidateNamesTheBadField) {
  GameConfig config;
  config.move_success_probability = 1.5;
  Status status = config.Validate();
  EXPECT_FALSE(status.ok());
  EXPECT_THAT(status.message(), testing::HasSubstr("rainy"));
  config = GameConfig();
  config.time_limit = 0;
  EXPECT_THAT(config.Validate().message(), testing::HasSubstr("time limit"));
  config = GameConfig();
  config.rewards.delivery = std::numeric_limits<double>::infinity();
  EXPECT_THAT(config.Validate().message(), testing::HasSubstr("rewards"));
  EXPECT_TRUE(GameConfig().Validate().ok());
}

// ---- state encoding ----------------------------------------------------------------

TEST(TaxiWorldEncoding, EncodeDecodeRoundTripsAll1500States) {
  std::set<int> seen;
  for (int delivered = 0; delivered < 3; ++delivered) {
    for (int row = 0; row < kGridSize; ++row) {
      for (int col = 0; col < kGridSize; ++col) {
        for (int passenger = 0; passenger <= kInTaxi; ++passenger) {
          for (int destination = 0; destination < kNumStands; ++destination) {
            const TaxiState s{row, col, passenger, destination, delivered};
            const int index = EncodeState(s);
            ASSERT_EQ(index, ((row * 5 + col) * 5 + passenger) * 4 + destination + 500 * delivered);
            ASSERT_EQ(DecodeState(index), s);
            seen.insert(index);
          }
        }
      }
    }
  }
  EXPECT_EQ(seen.size(), 1500u);
  EXPECT_EQ(*seen.begin(), 0);
  EXPECT_EQ(*seen.rbegin(), 1499);
  for (int i = 0; i < 1500; ++i) ASSERT_EQ(EncodeState(DecodeState(i)), i);
  // Gymnasium's documented example: env.encode(3, 1, 2, 0) == 328.
  EXPECT_EQ(EncodeState({3, 1, 2, 0, 0}), 328);
}

// ---- action mask -------------------------------------------------------------------

TEST(TaxiWorldActionMask, MatchesSpecOneForAll1500States) {
  for (int state = 0; state < 1500; ++state) {
    const TaxiState s = DecodeState(state);
    int stand = -1;
    for (int i = 0; i < kNumStands; ++i) {
      if (kStands[i].row == s.row && kStands[i].col == s.col) stand = i;
    }
    const ActionMask mask = ComputeActionMask(s);
    ASSERT_EQ(mask.allows(kSouth), s.row < 4) << state;
    ASSERT_EQ(mask.allows(kNorth), s.row > 0) << state;
    ASSERT_EQ(mask.allows(kEast), !BlockedByHand(s.row, s.col, kEast)) << state;
    ASSERT_EQ(mask.allows(kWest), !BlockedByHand(s.row, s.col, kWest)) << state;
    ASSERT_EQ(mask.allows(kPickup), s.passenger < kInTaxi && stand == s.passenger) << state;
    ASSERT_EQ(mask.allows(kDropoff), s.passenger == kInTaxi && stand >= 0) << state;
  }
}

TEST(TaxiWorldActionMask, EveryMaskedOutActionIsANoOpOrIllegal) {
  // What the mask leaves out never changes the state for the better: it stays put.
  for (int state = 0; state < 1500; ++state) {
    const ActionMask mask = ComputeActionMask(DecodeState(state));
    for (int action = 0; action < kNumActions; ++action) {
      if (mask.allows(action)) continue;
      const Outcome o = Only(Three(), state, action);
      ASSERT_EQ(o.next_state, state);
      ASSERT_FALSE(o.terminal);
    }
  }
}

TEST(TaxiWorldActionMask, ResetAndStepReturnTheMaskOfTheNewState) {
  TaxiWorld world(Rainy(Game::kThreePassengers, 0.8));
  const Observation obs = world.Reset(5);
  EXPECT_EQ(obs.action_mask, ComputeActionMask(DecodeState(obs.state)));
  Rng actions(6);
  for (int i = 0; i < 2000; ++i) {
    const StepResult r = world.Step(static_cast<int>(actions.UniformInt(kNumActions)));
    ASSERT_EQ(r.action_mask, ComputeActionMask(DecodeState(r.state)));
    ASSERT_EQ(r.state, world.state());
    if (r.terminated || r.truncated) world.Reset();
  }
}

// ---- seeding -----------------------------------------------------------------------

std::vector<std::tuple<int, double, bool, bool>> Trajectory(const GameConfig& config, uint64_t seed,
                                                            int steps) {
  TaxiWorld world(config);
  world.Reset(seed);
  Rng actions(seed + 1000);
  std::vector<std::tuple<int, double, bool, bool>> trajectory;
  for (int i = 0; i < steps; ++i) {
    const StepResult r = world.Step(static_cast<int>(actions.UniformInt(kNumActions)));
    trajectory.emplace_back(r.state, r.reward, r.terminated, r.truncated);
    if (r.terminated || r.truncated) trajectory.emplace_back(world.Reset().state, 0, false, false);
  }
  return trajectory;
}

TEST(TaxiWorldSeeding, TheSameSeedGivesTheSameTrajectory) {
  for (const GameConfig& config : {Classic(), Three(), Rainy(Game::kThreePassengers, 0.8)}) {
    EXPECT_EQ(Trajectory(config, 42, 5000), Trajectory(config, 42, 5000));
    EXPECT_NE(Trajectory(config, 42, 5000), Trajectory(config, 43, 5000));
  }
}

TEST(TaxiWorldSeeding, ResetWithASeedReseedsAndWithoutOneContinues) {
  TaxiWorld a(Classic());
  TaxiWorld b(Classic());
  std::vector<int> first, second;
  a.Reset(9);
  for (int i = 0; i < 50; ++i) first.push_back(a.Reset().state);
  b.Reset(9);
  for (int i = 0; i < 50; ++i) second.push_back(b.Reset().state);
  EXPECT_EQ(first, second);
  EXPECT_GT(std::set<int>(first.begin(), first.end()).size(), 10u);
}

// The rules' table has kNumActions columns and num_states() rows: an action or a state
// outside them is a programmer error that stops the program, not a read past the table.
TEST(TaxiWorldDeathTest, StepOutsideTheActionsAborts) {
  TaxiWorld world(Classic());
  world.Reset(1);
  EXPECT_DEATH(world.Step(kNumActions), "TaxiWorld::Step: required an action in \\[0, 6\\), got 6");
  EXPECT_DEATH(world.Step(-1), "TaxiWorld::Step: required an action in \\[0, 6\\), got -1");
}

TEST(TaxiWorldDeathTest, SetStateOutsideTheGameAborts) {
  TaxiWorld classic(Classic());
  EXPECT_DEATH(classic.SetState(kClassicStates),
               "TaxiWorld::SetState: required a state in \\[0, 500\\), got 500");
  EXPECT_DEATH(classic.SetState(-1), "required a state in \\[0, 500\\), got -1");
  EXPECT_DEATH(classic.SetState(0, 200), "required elapsed steps in \\[0, 200\\), got 200");
  EXPECT_DEATH(classic.SetState(0, -1), "required elapsed steps in \\[0, 200\\), got -1");
  TaxiWorld three(Three());
  EXPECT_DEATH(three.SetState(3 * kClassicStates), "got 1500");
  three.SetState(3 * kClassicStates - 1, 199);  // the last state and step are inside
  EXPECT_EQ(three.state(), 3 * kClassicStates - 1);
}

TEST(TaxiWorldDeathTest, ListOutcomesOutsideTheTableAborts) {
  OutcomeList outcomes;
  EXPECT_DEATH(ListOutcomes(Classic(), kClassicStates, kSouth, &outcomes),
               "ListOutcomes: required a state in \\[0, 500\\), got 500");
  EXPECT_DEATH(ListOutcomes(Three(), 0, kNumActions, &outcomes),
               "ListOutcomes: required an action in \\[0, 6\\), got 6");
}

}  // namespace
}  // namespace taxirl
