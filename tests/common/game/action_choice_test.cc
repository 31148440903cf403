// GreedyAction over a row of action values: the lowest index among the best, also when the
// row holds NaN or infinities (values that overflowed), and never an index past the row.

#include "common/game/action_choice.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <limits>

namespace taxirl {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// The row is followed by more values, so that a read past it would find something.
int GreedyOf(const std::array<double, kNumActions>& row) {
  std::array<double, 2 * kNumActions> padded;
  padded.fill(kNaN);
  std::copy(row.begin(), row.end(), padded.begin());
  return GreedyAction(padded.data());
}

TEST(GreedyActionTest, TiesGoToTheLowestIndex) {
  EXPECT_EQ(GreedyOf({1.0, 2.0, 2.0, 0.0, 2.0, -1.0}), 1);
  EXPECT_EQ(GreedyOf({-3.0, -3.0, -3.0, -3.0, -3.0, -3.0}), 0);
}

TEST(GreedyActionTest, NaNValuesAreLeftOut) {
  EXPECT_EQ(GreedyOf({kNaN, 1.0, 3.0, kNaN, 3.0, 2.0}), 2);
  EXPECT_EQ(GreedyOf({kNaN, kNaN, kNaN, kNaN, kNaN, 5.0}), 5);
}

TEST(GreedyActionTest, ARowOfNaNGivesTheFirstAction) {
  EXPECT_EQ(GreedyOf({kNaN, kNaN, kNaN, kNaN, kNaN, kNaN}), 0);
}

TEST(GreedyActionTest, AnInfiniteMaximumTiesWithItself) {
  EXPECT_EQ(GreedyOf({1.0, kInf, 2.0, kInf, 0.0, 0.0}), 1);
  EXPECT_EQ(GreedyOf({kNaN, -kInf, -kInf, -kInf, -kInf, -kInf}), 1);
  EXPECT_EQ(GreedyOf({-kInf, -kInf, -kInf, -kInf, -kInf, -kInf}), 0);
  EXPECT_EQ(GreedyOf({-kInf, 1e308, kNaN, 1e308, -1e308, kInf}), 5);
}

TEST(GreedyActionTest, LargeFiniteValuesKeepTheRelativeTolerance) {
  // 1e300 and 1e300 * (1 + 1e-12) are one value up to rounding; 1e300 * 0.99 is not.
  EXPECT_EQ(GreedyOf({1e300 * 0.99, 1e300, 1e300 * (1 + 1e-12), 0.0, 0.0, 0.0}), 1);
  EXPECT_EQ(GreedyOf({-1e308, -1e308 * 0.5, -1e308, -1e308, -1e308, -1e308}), 1);
}

}  // namespace
}  // namespace taxirl
