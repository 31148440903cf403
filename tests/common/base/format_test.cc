// Number formatting for people: ShortNumber reads back exactly, RoundedNumber hides noise.
#include "common/base/format.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

namespace taxirl {
namespace {

TEST(ShortNumber, WritesTheShortestTextThatReadsBackAsTheSameDouble) {
  EXPECT_EQ(ShortNumber(0.8), "0.8");
  EXPECT_EQ(ShortNumber(1e-5), "1e-05");
  EXPECT_EQ(ShortNumber(0.0014), "0.0014");
  EXPECT_EQ(ShortNumber(-10.0), "-10");
  for (double value : {0.1 + 0.2, 1.0 / 3.0, 6.02214076e23, -7.93}) {
    EXPECT_EQ(std::stod(ShortNumber(value)), value) << ShortNumber(value);
  }
}

TEST(ShortNumber, WritesAFloatAsTheFloatItIs) {
  EXPECT_EQ(ShortNumber(0.99f), "0.99");
  EXPECT_EQ(ShortNumber(1e-8f), "1e-08");
  // The same value as a double shows the float's rounding.
  EXPECT_NE(ShortNumber(static_cast<double>(0.99f)), "0.99");
}

TEST(ShortNumber, NamesTheValuesThatAreNotNumbers) {
  EXPECT_EQ(ShortNumber(std::numeric_limits<double>::quiet_NaN()), "nan");
  EXPECT_EQ(ShortNumber(std::numeric_limits<double>::infinity()), "inf");
  EXPECT_EQ(ShortNumber(-std::numeric_limits<float>::infinity()), "-inf");
}

TEST(RoundedNumber, KeepsSixSignificantDigits) {
  EXPECT_EQ(RoundedNumber(-0.1 - 0.1 - 0.1), "-0.3");
  EXPECT_EQ(RoundedNumber(12.0), "12");
  EXPECT_EQ(RoundedNumber(1234567.0), "1.23457e+06");
}

}  // namespace
}  // namespace taxirl
