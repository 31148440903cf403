// The learner's cost line: its ratios appear only where they are defined.

#include "learner/training/training_report.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>

namespace taxirl {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;

TEST(CostLineTest, ARunWithPushesGivesTheCpuPerPushAndTheChecksShare) {
  ServiceCost cost;
  cost.pushes = 1200;
  cost.seconds = 3.0;
  cost.cpu_seconds = 2.5;
  cost.evaluation_seconds = 0.12;
  cost.a2c_left_out = 2;
  EXPECT_EQ(CostLine(cost),
            "cost: 1200 pushes in 3.000 s, 2.500 s CPU (all threads), 2083.33 us CPU per push; "
            "exact checks 0.1200 s (4.0% of the run); 2 workers left out of a2c steps");
}

// No worker registered: no push to share the CPU among, no run to take a share of.
TEST(CostLineTest, ARunOfNoLengthAndNoPushesPrintsNoRatio) {
  ServiceCost cost;
  cost.cpu_seconds = 0.027421;
  cost.evaluation_seconds = 0.0887953;
  const std::string line = CostLine(cost);
  EXPECT_EQ(line,
            "cost: 0 pushes in 0.000 s, 0.027 s CPU (all threads); exact checks 0.0888 s; "
            "0 workers left out of a2c steps");
  EXPECT_THAT(line, Not(HasSubstr("per push")));
  EXPECT_THAT(line, Not(HasSubstr("%")));
}

TEST(CostLineTest, EachRatioIsPrintedOnlyWhenItsDenominatorIsThere) {
  ServiceCost pushes_in_no_time;
  pushes_in_no_time.pushes = 4;
  pushes_in_no_time.cpu_seconds = 0.004;
  EXPECT_THAT(CostLine(pushes_in_no_time), HasSubstr("1000.00 us CPU per push"));
  EXPECT_THAT(CostLine(pushes_in_no_time), Not(HasSubstr("of the run")));

  ServiceCost time_without_pushes;
  time_without_pushes.seconds = 2.0;
  time_without_pushes.evaluation_seconds = 0.5;
  EXPECT_THAT(CostLine(time_without_pushes), Not(HasSubstr("per push")));
  EXPECT_THAT(CostLine(time_without_pushes), HasSubstr("(25.0% of the run)"));
}

}  // namespace
}  // namespace taxirl
