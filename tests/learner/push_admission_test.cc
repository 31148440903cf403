// The learner's push rules (learner/push_admission.h) on their own: the counters a push
// may claim (issue 11 rows 3, 4) and the gradients it may carry (rows 2, 5).
#include "learner/push_admission.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "common/random.h"

namespace taxirl {
namespace {

using ::testing::HasSubstr;

TEST(PushLimitsTest, DerivedFromTheRolloutShapeAndTheRewards) {
  TrainOptions options;  // a3c, t_max 20, rewards -1/+20/-10, time limit 200
  PushLimits limits = PushLimits::For(options, 4);
  EXPECT_EQ(limits.max_env_steps, 80);
  EXPECT_EQ(limits.min_episode_return, -10.0 * 200);
  EXPECT_EQ(limits.max_episode_return, 20.0 * 200);
  options.algorithm = Algorithm::kA2c;
  EXPECT_EQ(PushLimits::For(options, 1).max_env_steps, 16 * 5);
  options.algorithm = Algorithm::kVpg;
  EXPECT_EQ(PushLimits::For(options, 1).max_env_steps, 4 * 200);
}

TEST(PushAdmissionTest, RealCountersAreAccepted) {
  PushAdmission admission(PushLimits::For(TrainOptions{}, 1), {});
  EXPECT_TRUE(admission.CheckCounters(20, 0, 0.0).ok());
  EXPECT_TRUE(admission.CheckCounters(20, 1, 7.0).ok());
  EXPECT_TRUE(admission.CheckCounters(13, 2, -200.0).ok());
}

// Row 3: one push claiming 20,000,000 env steps stopped the run as "max-steps".
// Row 4: a return of 1e308 made every later checkpoint fail.
TEST(PushAdmissionTest, ImpossibleCountersAreRefusedWithTheBound) {
  PushAdmission admission(PushLimits::For(TrainOptions{}, 1), {});
  Status status = admission.CheckCounters(20'000'000, 0, 0.0);
  ASSERT_FALSE(status.ok());
  EXPECT_THAT(status.message(), HasSubstr("env steps: required 1 to 20"));
  EXPECT_FALSE(admission.CheckCounters(0, 0, 0.0).ok());
  EXPECT_FALSE(admission.CheckCounters(-5, 0, 0.0).ok());
  EXPECT_FALSE(admission.CheckCounters(10, 11, 0.0).ok());
  EXPECT_FALSE(admission.CheckCounters(10, -1, 0.0).ok());
  status = admission.CheckCounters(20, 1, 1e308);
  ASSERT_FALSE(status.ok());
  EXPECT_THAT(status.message(), HasSubstr("sum of returns"));
  EXPECT_FALSE(admission.CheckCounters(20, 1, std::numeric_limits<double>::infinity()).ok());
  EXPECT_FALSE(admission.CheckCounters(20, 1, std::nan("")).ok());
  EXPECT_FALSE(admission.CheckCounters(20, 0, 5.0).ok()) << "returns without an episode";
  EXPECT_FALSE(admission.CheckCounters(20, 1, -2001.0).ok());
}

TEST(StableNormTest, MatchesTheNaiveNormAndNeverOverflows) {
  Rng rng(3);
  std::vector<float> values(1000);
  double naive = 0.0;
  for (float& value : values) {
    value = static_cast<float>(rng.UniformDouble() - 0.5);
    naive += static_cast<double>(value) * value;
  }
  // A float sum (the fast path) against a double one: within float resolution.
  EXPECT_NEAR(StableNorm(values), std::sqrt(naive), 1e-5 * std::sqrt(naive));
  // Row 5: with 1e30 the float norm overflowed and the gradient was zeroed and applied.
  std::vector<float> huge(30'000, 1e30f);
  EXPECT_NEAR(StableNorm(huge), 1e30 * std::sqrt(30'000.0), 1e-6 * 1e30 * std::sqrt(30'000.0));
  std::vector<float> tiny(4, 1e-40f);  // denormal: the squares would underflow to 0
  EXPECT_GT(StableNorm(tiny), 0.0);
  EXPECT_EQ(StableNorm(std::vector<float>(5, 0.0f)), 0.0);
  huge[7] = std::numeric_limits<float>::infinity();
  EXPECT_TRUE(std::isinf(StableNorm(huge)));
  huge[7] = std::nanf("");
  EXPECT_TRUE(std::isinf(StableNorm(huge)));
}

std::vector<float> GradientOfNorm(double norm, size_t size, Rng* rng) {
  std::vector<float> gradient(size);
  for (float& value : gradient) value = static_cast<float>(rng->UniformDouble() - 0.5);
  const double scale = norm / StableNorm(gradient);
  for (float& value : gradient) value = static_cast<float>(value * scale);
  return gradient;
}

// Row 2: 2,000 all-ones gradients destroyed a solved model; row 5: 1e17 gradients, clipped
// to norm 40 and applied, kept the run from ever solving.
TEST(PushAdmissionTest, NormOutliersAreRefusedAfterTheWarmup) {
  const GradientRule rule{.window = 32, .warmup = 8, .outlier_multiple = 10.0};
  PushAdmission admission(PushLimits::For(TrainOptions{}, 1), rule);
  Rng rng(5);
  for (int i = 0; i < rule.warmup; ++i) {
    double norm = 0.0;
    ASSERT_TRUE(admission.CheckGradient(GradientOfNorm(1.0 + 0.1 * i, 500, &rng), &norm).ok());
    admission.Accepted(norm);
  }
  EXPECT_NEAR(admission.MedianNorm(), 1.4, 0.11);
  // Real gradients vary within a few times the median.
  EXPECT_TRUE(admission.CheckGradient(GradientOfNorm(5.0, 500, &rng)).ok());
  const std::vector<float> ones(500, 1.0f);  // norm 22.4 > 10 x 1.4
  Status status = admission.CheckGradient(ones);
  ASSERT_FALSE(status.ok());
  EXPECT_THAT(status.message(), HasSubstr("x the median"));
  EXPECT_FALSE(admission.CheckGradient(std::vector<float>(500, 1e17f)).ok());
  EXPECT_EQ(admission.outliers(), 2);
  EXPECT_FALSE(admission.CheckGradient(std::vector<float>(500, std::nanf(""))).ok());
  EXPECT_EQ(admission.outliers(), 2) << "not finite is not counted as an outlier";
}

TEST(PushAdmissionTest, TheMedianFollowsAGraduallyGrowingNorm) {
  const GradientRule rule{.window = 16, .warmup = 4, .outlier_multiple = 10.0};
  PushAdmission admission(PushLimits::For(TrainOptions{}, 1), rule);
  Rng rng(9);
  double norm = 1.0;
  for (int i = 0; i < 200; ++i, norm *= 1.05) {  // x17,000 over the run, 5% a step
    double measured = 0.0;
    ASSERT_TRUE(admission.CheckGradient(GradientOfNorm(norm, 64, &rng), &measured).ok()) << i;
    admission.Accepted(measured);
  }
  EXPECT_EQ(admission.outliers(), 0);
}

}  // namespace
}  // namespace taxirl
