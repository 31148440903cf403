// TabularModel::Build against an independent Taxi: Gymnasium's Taxi-v3, transcribed here
// from its own logic (its map string, its P-table loop, its `taxi_loc in locs` dropoff
// rule, its action_mask), with the rainy rule and the three-passenger rule as SPEC 2
// words them. Nothing here calls into taxi_world.cc except through TabularModel::Build
// and ComputeActionMask, which are what is compared.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "common/game/tabular_model.h"
#include "common/game/taxi_world.h"

namespace taxirl {
namespace {

// One transition as Gymnasium lists it in P[s][a]: (probability, next state, reward, done).
struct Transition {
  double probability;
  int next_state;
  double reward;
  bool done;
};

struct ReferenceRewards {
  double step = -1;
  double delivery = 20;
  double illegal = -10;
};

// Gymnasium's gymnasium/envs/toy_text/taxi.py, in C++. Gymnasium writes the rewards as
// literals (-1, 20, -10); here they are parameters so that other settings can be checked.
class ReferenceTaxi {
 public:
  // rainy_p: 1 for dry roads. three: the three-passenger game of SPEC 2.
  ReferenceTaxi(double rainy_p, bool three, ReferenceRewards rewards)
      : rainy_p_(rainy_p), three_(three), rewards_(rewards) {
    const int deliveries = three_ ? 3 : 1;
    P_.resize(500 * deliveries);
    initial_state_distrib_.assign(500 * deliveries, 0.0);
    for (int delivered = 0; delivered < deliveries; ++delivered) {
      for (int row = 0; row < kNumRows; ++row) {
        for (int col = 0; col < kNumColumns; ++col) {
          for (int pass_idx = 0; pass_idx < 5; ++pass_idx) {
            for (int dest_idx = 0; dest_idx < 4; ++dest_idx) {
              const int state = encode(row, col, pass_idx, dest_idx) + 500 * delivered;
              if (pass_idx < 4 && pass_idx != dest_idx && delivered == 0) {
                initial_state_distrib_[state] += 1;
              }
              for (int action = 0; action < 6; ++action) {
                P_[state].resize(6);
                P_[state][action] = Transitions(row, col, pass_idx, dest_idx, delivered, action);
              }
            }
          }
        }
      }
    }
    double total = 0;
    for (double w : initial_state_distrib_) total += w;
    for (double& w : initial_state_distrib_) w /= total;
  }

  const std::vector<Transition>& P(int state, int action) const { return P_[state][action]; }
  const std::vector<double>& initial_state_distrib() const { return initial_state_distrib_; }

  // Gymnasium's TaxiEnv.action_mask, for the classic part of a state.
  std::array<bool, 6> action_mask(int state) const {
    const auto [taxi_row, taxi_col, pass_loc, dest_idx] = decode(state % 500);
    std::array<bool, 6> mask{};
    if (taxi_row < 4) mask[0] = true;
    if (taxi_row > 0) mask[1] = true;
    if (taxi_col < 4 && kDesc[taxi_row + 1][2 * taxi_col + 2] == ':') mask[2] = true;
    if (taxi_col > 0 && kDesc[taxi_row + 1][2 * taxi_col] == ':') mask[3] = true;
    const std::pair<int, int> taxi_loc{taxi_row, taxi_col};
    if (pass_loc < 4 && taxi_loc == kLocs[pass_loc]) mask[4] = true;
    if (pass_loc == 4 && (taxi_loc == kLocs[dest_idx] || IndexIn(taxi_loc) >= 0)) {
      mask[5] = true;
    }
    return mask;
  }

 private:
  static constexpr int kNumRows = 5;
  static constexpr int kNumColumns = 5;
  static constexpr int kMaxRow = kNumRows - 1;
  static constexpr int kMaxCol = kNumColumns - 1;
  // Gymnasium's MAP.
  static constexpr const char* kDesc[7] = {
      "+---------+", "|R: | : :G|", "| : | : : |", "| : : : : |",
      "| | : | : |", "|Y| : |B: |", "+---------+",
  };
  // self.locs = [(0, 0), (0, 4), (4, 0), (4, 3)]
  static constexpr std::array<std::pair<int, int>, 4> kLocs = {{{0, 0}, {0, 4}, {4, 0}, {4, 3}}};

  static int encode(int taxi_row, int taxi_col, int pass_loc, int dest_idx) {
    int i = taxi_row;
    i *= 5;
    i += taxi_col;
    i *= 5;
    i += pass_loc;
    i *= 4;
    i += dest_idx;
    return i;
  }
  static std::tuple<int, int, int, int> decode(int i) {
    const int dest_idx = i % 4;
    i /= 4;
    const int pass_loc = i % 5;
    i /= 5;
    const int taxi_col = i % 5;
    i /= 5;
    return {i, taxi_col, pass_loc, dest_idx};
  }
  // locs.index(taxi_loc), or -1 when `taxi_loc not in locs`.
  static int IndexIn(std::pair<int, int> taxi_loc) {
    for (int i = 0; i < 4; ++i) {
      if (kLocs[i] == taxi_loc) return i;
    }
    return -1;
  }

  // Gymnasium's dry move, as in its P-table loop.
  static std::pair<int, int> DryMove(int row, int col, int action) {
    int new_row = row;
    int new_col = col;
    if (action == 0) {
      new_row = std::min(row + 1, kMaxRow);
    } else if (action == 1) {
      new_row = std::max(row - 1, 0);
    }
    if (action == 2 && kDesc[1 + row][2 * col + 2] == ':') {
      new_col = std::min(col + 1, kMaxCol);
    } else if (action == 3 && kDesc[1 + row][2 * col] == ':') {
      new_col = std::max(col - 1, 0);
    }
    return {new_row, new_col};
  }

  std::vector<Transition> Transitions(int row, int col, int pass_idx, int dest_idx, int delivered,
                                      int action) const {
    const int offset = 500 * delivered;
    const std::pair<int, int> taxi_loc{row, col};
    std::vector<Transition> out;

    if (action <= 3) {
      const auto [new_row, new_col] = DryMove(row, col, action);
      const int moved = encode(new_row, new_col, pass_idx, dest_idx) + offset;
      const bool blocked = new_row == row && new_col == col;
      // SPEC 2: "if the intended move itself is blocked, the taxi stays put with
      // probability 1"; otherwise p the intended way and (1-p)/2 each perpendicular way,
      // a perpendicular move into a wall staying put.
      if (rainy_p_ == 1.0 || blocked) {
        out.push_back({1.0, moved, rewards_.step, false});
        return out;
      }
      const std::array<int, 2> perpendicular =
          action <= 1 ? std::array<int, 2>{2, 3} : std::array<int, 2>{0, 1};
      out.push_back({rainy_p_, moved, rewards_.step, false});
      for (int slip : perpendicular) {
        const auto [slip_row, slip_col] = DryMove(row, col, slip);
        out.push_back({(1 - rainy_p_) / 2, encode(slip_row, slip_col, pass_idx, dest_idx) + offset,
                       rewards_.step, false});
      }
      return out;
    }

    int new_pass_idx = pass_idx;
    double reward = rewards_.step;
    bool terminated = false;
    if (action == 4) {
      if (pass_idx < 4 && taxi_loc == kLocs[pass_idx]) {
        new_pass_idx = 4;
      } else {  // passenger not at location
        reward = rewards_.illegal;
      }
    } else {  // action == 5
      if (taxi_loc == kLocs[dest_idx] && pass_idx == 4) {
        new_pass_idx = dest_idx;
        terminated = true;
        reward = rewards_.delivery;
      } else if (IndexIn(taxi_loc) >= 0 && pass_idx == 4) {
        new_pass_idx = IndexIn(taxi_loc);
      } else {  // dropoff at wrong location
        reward = rewards_.illegal;
      }
    }
    // SPEC 2, three passengers: a delivery with delivered < 2 is not terminal; the taxi
    // stays, and a new passenger appears at a uniform stand bound for a uniform other one.
    if (three_ && terminated && delivered < 2) {
      for (int spawn = 0; spawn < 4; ++spawn) {
        for (int dest = 0; dest < 4; ++dest) {
          if (dest == spawn) continue;
          out.push_back(
              {1.0 / 12, encode(row, col, spawn, dest) + 500 * (delivered + 1), reward, false});
        }
      }
      return out;
    }
    out.push_back({1.0, encode(row, col, new_pass_idx, dest_idx) + offset, reward, terminated});
    return out;
  }

  double rainy_p_;
  bool three_;
  ReferenceRewards rewards_;
  std::vector<std::vector<std::vector<Transition>>> P_;
  std::vector<double> initial_state_distrib_;
};

// Outcomes with the same (next state, reward, done) merged, sorted: the form in which two
// models that list duplicates differently can be compared.
std::vector<Transition> Canonical(std::vector<Transition> transitions) {
  std::sort(transitions.begin(), transitions.end(), [](const Transition& a, const Transition& b) {
    return std::tie(a.next_state, a.reward, a.done) < std::tie(b.next_state, b.reward, b.done);
  });
  std::vector<Transition> merged;
  for (const Transition& t : transitions) {
    if (!merged.empty() && merged.back().next_state == t.next_state &&
        merged.back().reward == t.reward && merged.back().done == t.done) {
      merged.back().probability += t.probability;
    } else {
      merged.push_back(t);
    }
  }
  // Gymnasium lists zero-probability outcomes at p = 1 or 0; they are not outcomes.
  std::erase_if(merged, [](const Transition& t) { return t.probability == 0.0; });
  return merged;
}

std::vector<Transition> FromModel(const TabularModel& model, int state, int action) {
  std::vector<Transition> out;
  for (int i = model.begin(state, action); i < model.end(state, action); ++i) {
    out.push_back(
        {model.probability[i], model.next_state[i], model.reward[i], model.terminal[i] != 0});
  }
  return out;
}

struct Case {
  std::string name;
  Game game;
  double p;
  ReferenceRewards rewards;
};

class ReferenceTaxiTest : public testing::TestWithParam<Case> {};

TEST_P(ReferenceTaxiTest, ModelMatchesTheReferenceStateForStateActionForAction) {
  const Case& c = GetParam();
  GameConfig config;
  config.game = c.game;
  config.move_success_probability = c.p;
  config.rewards = {c.rewards.step, c.rewards.delivery, c.rewards.illegal};
  const TabularModel model = TabularModel::Build(config);
  const ReferenceTaxi reference(c.p, c.game == Game::kThreePassengers, c.rewards);

  ASSERT_EQ(model.num_states, c.game == Game::kClassic ? 500 : 1500);
  int outcomes = 0;
  for (int state = 0; state < model.num_states; ++state) {
    for (int action = 0; action < kNumActions; ++action) {
      const std::vector<Transition> expected = Canonical(reference.P(state, action));
      const std::vector<Transition> actual = FromModel(model, state, action);
      // The model already merges duplicates; it must list each outcome once.
      ASSERT_EQ(actual.size(), expected.size()) << "state " << state << " action " << action;
      const std::vector<Transition> sorted = Canonical(actual);
      ASSERT_EQ(sorted.size(), actual.size()) << "duplicate outcomes at state " << state;
      for (size_t i = 0; i < expected.size(); ++i) {
        SCOPED_TRACE(testing::Message() << "state " << state << " action " << action << " #" << i);
        ASSERT_EQ(sorted[i].next_state, expected[i].next_state);
        ASSERT_EQ(sorted[i].reward, expected[i].reward);
        ASSERT_EQ(sorted[i].done, expected[i].done);
        ASSERT_NEAR(sorted[i].probability, expected[i].probability, 1e-15);
      }
      outcomes += static_cast<int>(actual.size());
    }
  }
  EXPECT_EQ(outcomes, model.num_outcomes());
}

TEST_P(ReferenceTaxiTest, StartDistributionAndActionMaskMatch) {
  const Case& c = GetParam();
  GameConfig config;
  config.game = c.game;
  config.move_success_probability = c.p;
  const TabularModel model = TabularModel::Build(config);
  const ReferenceTaxi reference(c.p, c.game == Game::kThreePassengers, c.rewards);
  for (int state = 0; state < model.num_states; ++state) {
    ASSERT_NEAR(model.start_probability[state], reference.initial_state_distrib()[state], 1e-15)
        << "state " << state;
    const std::array<bool, 6> mask = reference.action_mask(state);
    for (int action = 0; action < kNumActions; ++action) {
      ASSERT_EQ(model.action_mask[state].allows(action), mask[action])
          << "state " << state << " action " << action;
      ASSERT_EQ(ComputeActionMask(DecodeState(state)).allows(action), mask[action]);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(
    Games, ReferenceTaxiTest,
    testing::Values(Case{"ClassicDry", Game::kClassic, 1.0, {}},
                    Case{"ClassicRainy08", Game::kClassic, 0.8, {}},
                    Case{"ClassicRainy03", Game::kClassic, 0.3, {}},
                    Case{"ThreeDry", Game::kThreePassengers, 1.0, {}},
                    Case{"ThreeRainy08", Game::kThreePassengers, 0.8, {}},
                    Case{"ClassicOtherRewards", Game::kClassic, 1.0, {-0.5, 3, -2}},
                    Case{"ThreeRainyOtherRewards", Game::kThreePassengers, 0.8, {-2, 50, -7}}),
    [](const testing::TestParamInfo<Case>& info) { return info.param.name; });

// Gymnasium's dry P has exactly one outcome per (state, action): 3000 in all.
TEST(ReferenceTaxi, ClassicDryHasOneOutcomePerStateAction) {
  GameConfig config;
  config.game = Game::kClassic;
  EXPECT_EQ(TabularModel::Build(config).num_outcomes(), 500 * 6);
}

}  // namespace
}  // namespace taxirl
