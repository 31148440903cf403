// Reading a run's learning curve: a path the system refuses is an error naming it, not a
// std::filesystem exception past the Status.

#include "learner/presentation/learning_curves.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

namespace taxirl {
namespace {

using ::testing::HasSubstr;

TEST(ReadRunCurveTest, APathTheSystemCannotStatIsAnError) {
  const std::string too_long =
      (std::filesystem::temp_directory_path() / std::string(300, 'r')).string();
  const Result<RunCurve> curve = ReadRunCurve(too_long);
  ASSERT_FALSE(curve.ok());
  EXPECT_EQ(curve.status().code(), Status::Code::kIoError);
  EXPECT_THAT(curve.status().message(), HasSubstr("cannot read " + too_long));
}

}  // namespace
}  // namespace taxirl
