// Optimisers against steps computed by hand, and the learning-rate schedules.

#include "common/net/optimizer.h"

#include <gtest/gtest.h>

#include <cmath>

namespace taxirl {
namespace {

Eigen::VectorXf Vec(std::initializer_list<float> values) {
  Eigen::VectorXf v(values.size());
  int i = 0;
  for (float x : values) v[i++] = x;
  return v;
}

TEST(OptimizerTest, RmsPropMatchesThePaperStepByHand) {
  OptimizerOptions options;
  options.rmsprop_alpha = 0.9f;
  options.rmsprop_epsilon = 0.01f;
  Optimizer optimizer(options, 2);
  Eigen::VectorXf theta = Vec({1.0f, -2.0f});
  optimizer.Step(0.1f, Vec({2.0f, -1.0f}), &theta);
  // g = 0.1 d^2 = {0.4, 0.1}; theta -= 0.1 d / sqrt(g + 0.01).
  EXPECT_NEAR(optimizer.state()[0][0], 0.4f, 1e-6);
  EXPECT_NEAR(theta[0], 1.0 - 0.1 * 2.0 / std::sqrt(0.41), 1e-5);
  EXPECT_NEAR(theta[1], -2.0 + 0.1 * 1.0 / std::sqrt(0.11), 1e-5);
  optimizer.Step(0.1f, Vec({1.0f, 0.0f}), &theta);
  // g = 0.9 * 0.4 + 0.1 * 1 = 0.46; the zero gradient leaves theta[1] alone.
  EXPECT_NEAR(optimizer.state()[0][0], 0.46f, 1e-6);
  EXPECT_NEAR(optimizer.state()[0][1], 0.09f, 1e-6);
  EXPECT_NEAR(theta[0], 1.0 - 0.2 / std::sqrt(0.41) - 0.1 / std::sqrt(0.47), 1e-5);
  EXPECT_NEAR(theta[1], -2.0 + 0.1 / std::sqrt(0.11), 1e-5);
  EXPECT_EQ(optimizer.steps(), 2);
}

TEST(OptimizerTest, AdamMatchesTheBiasCorrectedStepByHand) {
  OptimizerOptions options;
  options.kind = OptimizerKind::kAdam;
  Optimizer optimizer(options, 1);
  Eigen::VectorXf theta = Vec({0.5f});
  optimizer.Step(0.01f, Vec({3.0f}), &theta);
  // Step 1: m_hat = d, v_hat = d^2, so the step is lr * d / (|d| + eps) = lr.
  EXPECT_NEAR(theta[0], 0.5 - 0.01 * 3.0 / (3.0 + 1e-8), 1e-6);
  optimizer.Step(0.01f, Vec({1.0f}), &theta);
  const double m = 0.9 * 0.1 * 3.0 + 0.1 * 1.0, v = 0.999 * 0.001 * 9.0 + 0.001 * 1.0;
  const double m_hat = m / (1 - 0.81), v_hat = v / (1 - 0.999 * 0.999);
  EXPECT_NEAR(theta[0], 0.49 - 0.01 * m_hat / (std::sqrt(v_hat) + 1e-8), 1e-6);
  EXPECT_NEAR(optimizer.state()[0][0], m, 1e-6);
  EXPECT_NEAR(optimizer.state()[1][0], v, 1e-6);
}

TEST(OptimizerTest, SgdStepsAlongTheGradient) {
  OptimizerOptions options;
  options.kind = OptimizerKind::kSgd;
  Optimizer optimizer(options, 2);
  Eigen::VectorXf theta = Vec({1.0f, 1.0f});
  optimizer.Step(0.5f, Vec({2.0f, -4.0f}), &theta);
  EXPECT_FLOAT_EQ(theta[0], 0.0f);
  EXPECT_FLOAT_EQ(theta[1], 3.0f);
  EXPECT_TRUE(optimizer.state().empty());
}

TEST(OptimizerTest, SetStateRestoresAndChecksSizes) {
  Optimizer optimizer(OptimizerOptions{}, 3);
  EXPECT_TRUE(optimizer.SetState({Vec({1, 2, 3})}, 7).ok());
  EXPECT_EQ(optimizer.steps(), 7);
  EXPECT_EQ(optimizer.state()[0][2], 3.0f);
  const Status wrong_size = optimizer.SetState({Vec({1, 2})}, 7);
  ASSERT_FALSE(wrong_size.ok());
  EXPECT_NE(wrong_size.message().find("got 2"), std::string::npos) << wrong_size.message();
  EXPECT_FALSE(optimizer.SetState({}, 7).ok());
  EXPECT_FALSE(optimizer.SetState({Vec({1, NAN, 3})}, 7).ok());
}

TEST(OptimizerOptionsTest, ValidateNamesTheField) {
  OptimizerOptions options;
  options.rmsprop_alpha = 1.0f;
  const Status status = options.Validate();
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("rmsprop-alpha: required [0, 1)"), std::string::npos);
}

TEST(LearningRateScheduleTest, ConstantAndLinearToZero) {
  LearningRateSchedule constant;
  constant.base = 0.1;
  EXPECT_DOUBLE_EQ(constant.At(1'000'000), 0.1);
  LearningRateSchedule linear;
  linear.kind = ScheduleKind::kLinear;
  linear.base = 0.1;
  linear.decay_steps = 1000;
  EXPECT_DOUBLE_EQ(linear.At(0), 0.1);
  EXPECT_DOUBLE_EQ(linear.At(250), 0.075);
  EXPECT_DOUBLE_EQ(linear.At(1000), 0.0);
  EXPECT_DOUBLE_EQ(linear.At(5000), 0.0);
  linear.decay_steps = 0;
  EXPECT_FALSE(linear.Validate().ok());
}

}  // namespace
}  // namespace taxirl
