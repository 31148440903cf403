// The observation encodings of SPEC 3: widths, active units, and the dense form.
#include "common/game/observation.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <set>
#include <vector>

namespace taxirl {
namespace {

std::vector<int> Active(Game game, Encoding encoding, int state) {
  const SparseObservation obs = Observe(game, encoding, state);
  return std::vector<int>(obs.active.begin(), obs.active.begin() + obs.size);
}

// The states of SPEC 3, written out rather than taken from the code under test.
int StatesOf(Game game) { return game == Game::kClassic ? 500 : 1500; }

TEST(Observation, WidthsAreThoseOfSpecThree) {
  EXPECT_EQ(ObservationWidth(Game::kClassic, Encoding::kOneHot), 500);
  EXPECT_EQ(ObservationWidth(Game::kThreePassengers, Encoding::kOneHot), 1500);
  EXPECT_EQ(ObservationWidth(Game::kClassic, Encoding::kFeatures), 19);
  EXPECT_EQ(ObservationWidth(Game::kThreePassengers, Encoding::kFeatures), 22);
  EXPECT_EQ(EncodingName(Encoding::kOneHot), "onehot");
  EXPECT_EQ(EncodingName(Encoding::kFeatures), "features");
}

TEST(Observation, OneHotActivatesTheStateIndexOnly) {
  for (const Game game : {Game::kClassic, Game::kThreePassengers}) {
    for (int state = 0; state < StatesOf(game); ++state) {
      ASSERT_EQ(Active(game, Encoding::kOneHot, state), std::vector<int>{state});
    }
  }
}

TEST(Observation, FeaturesAreConcatenatedOneHotsOfRowColPassengerDestination) {
  // (row 3, col 1, passenger Y=2, destination R=0): units 3, 5+1, 10+2, 15+0.
  const int state = EncodeState({3, 1, 2, 0, 0});
  EXPECT_EQ(Active(Game::kClassic, Encoding::kFeatures, state), (std::vector<int>{3, 6, 12, 15}));
  // Passenger aboard (4) and delivered 2 in the three-passenger game: 10+4 and 19+2.
  const int aboard = EncodeState({0, 4, kInTaxi, 3, 2});
  EXPECT_EQ(Active(Game::kThreePassengers, Encoding::kFeatures, aboard),
            (std::vector<int>{0, 9, 14, 18, 21}));
}

TEST(Observation, FeaturesTellEveryStateApartAndStayInTheirBlocks) {
  for (const Game game : {Game::kClassic, Game::kThreePassengers}) {
    const int width = ObservationWidth(game, Encoding::kFeatures);
    const int expected_units = game == Game::kClassic ? 4 : 5;
    // The blocks: row [0,5), col [5,10), passenger [10,15), destination [15,19),
    // delivered [19,22).
    const std::vector<std::pair<int, int>> blocks = {{0, 5}, {5, 10}, {10, 15}, {15, 19}, {19, 22}};
    std::set<std::vector<int>> seen;
    for (int state = 0; state < StatesOf(game); ++state) {
      const std::vector<int> active = Active(game, Encoding::kFeatures, state);
      ASSERT_EQ(static_cast<int>(active.size()), expected_units);
      for (int i = 0; i < expected_units; ++i) {
        ASSERT_GE(active[i], blocks[i].first) << "state " << state;
        ASSERT_LT(active[i], blocks[i].second) << "state " << state;
        ASSERT_LT(active[i], width);
      }
      const TaxiState s = DecodeState(state);
      ASSERT_EQ(active[0], s.row);
      ASSERT_EQ(active[1], 5 + s.col);
      ASSERT_EQ(active[2], 10 + s.passenger);
      ASSERT_EQ(active[3], 15 + s.destination);
      if (game == Game::kThreePassengers) {
        ASSERT_EQ(active[4], 19 + s.delivered);
      }
      seen.insert(active);
    }
    EXPECT_EQ(static_cast<int>(seen.size()), StatesOf(game));
  }
}

TEST(Observation, DenseVectorHasOnesExactlyAtTheActiveUnits) {
  for (const Game game : {Game::kClassic, Game::kThreePassengers}) {
    for (const Encoding encoding : {Encoding::kOneHot, Encoding::kFeatures}) {
      const int width = ObservationWidth(game, encoding);
      // One spare slot on each side, filled with a sentinel that must survive.
      std::vector<float> buffer(width + 2, 7.0f);
      for (int state = 0; state < StatesOf(game); state += 37) {
        std::fill(buffer.begin() + 1, buffer.end() - 1, 0.5f);  // stale data to overwrite
        ObserveDense(game, encoding, state, buffer.data() + 1);
        const std::vector<int> active = Active(game, encoding, state);
        const std::set<int> on(active.begin(), active.end());
        for (int unit = 0; unit < width; ++unit) {
          ASSERT_EQ(buffer[unit + 1], on.count(unit) ? 1.0f : 0.0f)
              << EncodingName(encoding) << " state " << state << " unit " << unit;
        }
        ASSERT_EQ(buffer.front(), 7.0f);
        ASSERT_EQ(buffer.back(), 7.0f);
      }
    }
  }
}

}  // namespace
}  // namespace taxirl
