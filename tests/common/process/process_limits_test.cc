#include "common/process/process_limits.h"

#include <gtest/gtest.h>
#include <sys/resource.h>

namespace taxirl {
namespace {

TEST(ProcessLimitsTest, RaisesTheSoftOpenFileLimitTowardsTheHardOneAndNeverLowersIt) {
  rlimit saved{};
  ASSERT_EQ(::getrlimit(RLIMIT_NOFILE, &saved), 0);
  rlimit low = saved;
  low.rlim_cur = 256;
  ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &low), 0);
  const uint64_t hard = saved.rlim_max == RLIM_INFINITY ? 4096 : saved.rlim_max;
  const uint64_t wanted = std::min<uint64_t>(hard, 4096);
  Result<uint64_t> raised = RaiseOpenFileLimit(wanted);
  ASSERT_TRUE(raised.ok()) << raised.status().ToString();
  EXPECT_EQ(*raised, wanted);
  rlimit now{};
  ASSERT_EQ(::getrlimit(RLIMIT_NOFILE, &now), 0);
  EXPECT_EQ(now.rlim_cur, wanted);
  Result<uint64_t> again = RaiseOpenFileLimit(300);  // lower than now: unchanged
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(*again, wanted);
  ASSERT_EQ(::setrlimit(RLIMIT_NOFILE, &saved), 0);
}

}  // namespace
}  // namespace taxirl
