#include "common/process/processor_affinity.h"

#include <gtest/gtest.h>
#include <sched.h>

#include <thread>

namespace taxirl {
namespace {

// Run on a thread of its own: pinning applies to the calling thread, not to the test's.
TEST(ProcessorAffinityTest, PinsTheCallingThreadToTheIndexedAllowedProcessor) {
  const int allowed = AllowedProcessorCount();
  ASSERT_GE(allowed, 1);
  for (int index : {0, allowed - 1}) {
    std::thread pinned([&] {
      ASSERT_TRUE(PinToProcessor(index).ok());
      cpu_set_t set;
      ASSERT_EQ(sched_getaffinity(0, sizeof(set), &set), 0);
      EXPECT_EQ(CPU_COUNT(&set), 1);
      EXPECT_EQ(AllowedProcessorCount(), 1);
      // A thread started now follows.
      std::thread child([] { EXPECT_EQ(AllowedProcessorCount(), 1); });
      child.join();
    });
    pinned.join();
  }
  EXPECT_EQ(AllowedProcessorCount(), allowed);  // this thread was never pinned
}

TEST(ProcessorAffinityTest, RefusesAnIndexOutsideTheAllowedOnes) {
  const int allowed = AllowedProcessorCount();
  std::thread pinned([&] {
    for (int index : {-1, allowed}) {
      const Status status = PinToProcessor(index);
      EXPECT_EQ(status.code(), Status::Code::kInvalidArgument);
      EXPECT_NE(status.message().find("required 0-"), std::string::npos) << status.message();
    }
    EXPECT_EQ(AllowedProcessorCount(), allowed);
  });
  pinned.join();
}

}  // namespace
}  // namespace taxirl
