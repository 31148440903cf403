// Status and Result<T>: what a Result holds, and the programmer errors it refuses loudly
// (common/status.h): reading the value of a failed Result, making one from an OK Status.

#include "common/base/status.h"

#include <gtest/gtest.h>

#include <string>
#include <utility>

namespace taxirl {
namespace {

Result<std::string> Failed() { return Status::IoError("cannot open 'x'"); }

TEST(ResultTest, HoldsAValueOrTheStatusWhyNot) {
  Result<std::string> good = std::string("weights");
  ASSERT_TRUE(good.ok());
  EXPECT_TRUE(good.status().ok());
  EXPECT_EQ(*good, "weights");
  EXPECT_EQ(good->size(), 7u);
  EXPECT_EQ(std::move(good).value(), "weights");

  const Result<std::string> bad = Failed();
  EXPECT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), Status::Code::kIoError);
  EXPECT_EQ(bad.status().message(), "cannot open 'x'");
}

TEST(ResultDeathTest, ReadingTheValueOfAFailedResultAbortsWithItsStatus) {
  const char* const kMessage =
      "Result: value read from a Result that holds an error: I/O error: cannot open 'x'";
  Result<std::string> bad = Failed();
  const Result<std::string>& read_only = bad;
  EXPECT_DEATH((void)bad.value(), kMessage);
  EXPECT_DEATH((void)read_only.value(), kMessage);
  EXPECT_DEATH((void)std::move(bad).value(), kMessage);
  EXPECT_DEATH((void)*bad, kMessage);
  EXPECT_DEATH((void)*read_only, kMessage);
  EXPECT_DEATH((void)bad->size(), kMessage);
  EXPECT_DEATH((void)read_only->size(), kMessage);
}

TEST(ResultDeathTest, AResultMadeFromAnOkStatusAborts) {
  EXPECT_DEATH((void)Result<int>(Status::Ok()),
               "Result: made from an OK Status, which carries no value: OK");
}

}  // namespace
}  // namespace taxirl
