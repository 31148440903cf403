// LogLimiter (common/base/log_limiter.h): at most `burst` lines a period, and the next line
// logged says how many were left out.
#include "common/base/log_limiter.h"

#include <gtest/gtest.h>

namespace taxirl {
namespace {

using std::chrono::milliseconds;

TEST(LogLimiterTest, AFloodLogsTheBurstPerPeriodAndCountsTheRest) {
  LogLimiter limiter(milliseconds(1000), 3);
  const LogLimiter::Clock::time_point start{};
  int64_t suppressed = -1;
  int logged = 0;
  for (int i = 0; i < 100; ++i) logged += limiter.Allow(start + milliseconds(i), &suppressed);
  EXPECT_EQ(logged, 3);
  EXPECT_EQ(suppressed, 0) << "the first lines left nothing out";
  // The next period: the first line says how many of the last period were not logged.
  ASSERT_TRUE(limiter.Allow(start + milliseconds(1000), &suppressed));
  EXPECT_EQ(suppressed, 97);
  ASSERT_TRUE(limiter.Allow(start + milliseconds(1001), &suppressed));
  EXPECT_EQ(suppressed, 0);
}

}  // namespace
}  // namespace taxirl
