#include "common/process/process_priority.h"

#include <gtest/gtest.h>
#include <sys/resource.h>

#include <cerrno>
#include <thread>

namespace taxirl {
namespace {

int Niceness() {
  errno = 0;
  return getpriority(PRIO_PROCESS, 0);
}

// Run on a thread of its own: the niceness applies to the calling thread, not to the test's.
TEST(ProcessPriorityTest, LowersTheCallingThreadAndTheThreadsItStarts) {
  const int before = Niceness();
  std::thread lowered([before] {
    ASSERT_TRUE(LowerPriority(3).ok());
    EXPECT_EQ(Niceness(), before + 3 > 19 ? 19 : before + 3);
    std::thread child([before] { EXPECT_EQ(Niceness(), before + 3 > 19 ? 19 : before + 3); });
    child.join();
    ASSERT_TRUE(LowerPriority(19).ok());  // capped at the lowest priority, not an error
    EXPECT_EQ(Niceness(), 19);
  });
  lowered.join();
  EXPECT_EQ(Niceness(), before);  // this thread was never lowered
}

TEST(ProcessPriorityTest, RefusesStepsOutsideZeroToNineteen) {
  for (int steps : {-1, 20}) {
    const Status status = LowerPriority(steps);
    EXPECT_EQ(status.code(), Status::Code::kInvalidArgument);
    EXPECT_NE(status.message().find("required 0-19"), std::string::npos) << status.message();
  }
}

}  // namespace
}  // namespace taxirl
