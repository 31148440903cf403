// The learner's push rules (learner/service/push_admission.h) on their own: the counters a push
// may claim and the gradients it may carry.
#include "learner/service/push_admission.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "common/base/random.h"
#include "common/wire/wire_codec.h"
#include "learner/training/parameter_server.h"
#include "tests/testing/plausible_gradient.h"
#include "worker/rules/learning_rules.h"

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
  PushAdmission admission(PushLimits::For(TrainOptions{}, 1), {}, TrainOptions{}.network_shape());
  EXPECT_TRUE(admission.CheckCounters(20, 0, 0.0).ok());
  EXPECT_TRUE(admission.CheckCounters(20, 1, 7.0).ok());
  EXPECT_TRUE(admission.CheckCounters(13, 2, -200.0).ok());
}

// Counted, one push claiming 20,000,000 env steps would stop the run as "max-steps", and a
// return of 1e308 would make every later checkpoint fail.
TEST(PushAdmissionTest, ImpossibleCountersAreRefusedWithTheBound) {
  PushAdmission admission(PushLimits::For(TrainOptions{}, 1), {}, TrainOptions{}.network_shape());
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
  // At 1e30 a float norm overflows; the gradient would be zeroed and applied.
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

// Applied, 2,000 all-ones gradients destroy a solved model, and 1e17 gradients, clipped to
// norm 40, keep the run from ever solving.
TEST(PushAdmissionTest, NormOutliersAreRefusedAfterTheWarmup) {
  const GradientRule rule{.window = 32, .warmup = 8, .outlier_multiple = 10.0};
  PushAdmission admission(PushLimits::For(TrainOptions{}, 1), rule, TrainOptions{}.network_shape());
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
  PushAdmission admission(PushLimits::For(TrainOptions{}, 1), rule, TrainOptions{}.network_shape());
  Rng rng(9);
  double norm = 1.0;
  for (int i = 0; i < 200; ++i, norm *= 1.05) {  // x17,000 over the run, 5% a step
    double measured = 0.0;
    ASSERT_TRUE(admission.CheckGradient(GradientOfNorm(norm, 64, &rng), &measured).ok()) << i;
    admission.Accepted(measured);
  }
  EXPECT_EQ(admission.outliers(), 0);
}

// --- The policy head's structure ---

// One push's gradient as a taxi-worker makes it: the rule's rollouts_summed_per_push()
// rollouts from the same weights, summed in float (worker/rules/rollout_sum.h).
RolloutGradient WorkerPush(LearningRule* rule) {
  RolloutGradient push;
  rule->ComputePush(&push);
  return push;
}

// How close a gradient's policy head comes to the tolerance: the largest
// |sum_k G_ik| / (head_sum_relative * sum_k |G_ik| + head_sum_floor * |G|) over its rows
// (1: at the tolerance), and the largest |sum_k G_ik| / sum_k |G_ik|.
struct HeadResidual {
  double share_of_tolerance = 0.0;
  double relative = 0.0;
};
HeadResidual MeasureHead(const NetworkShape& shape, const Eigen::VectorXf& gradient,
                         const GradientRule& rule) {
  const int last = shape.num_layers() - 1;
  const int64_t inputs = shape.layer_inputs(last);
  std::vector<double> sums(inputs + 1, 0.0), sizes(inputs + 1, 0.0);
  for (int64_t row = 0; row <= inputs; ++row) {
    for (int k = 0; k < kNumActions; ++k) {
      const double value = row < inputs ? gradient[shape.weight_offset(last) + k * inputs + row]
                                        : gradient[shape.bias_offset(last) + k];
      sums[row] += value;
      sizes[row] += std::abs(value);
    }
  }
  const double norm = StableNorm(std::span<const float>(gradient.data(), gradient.size()));
  HeadResidual residual;
  for (int64_t row = 0; row <= inputs; ++row) {
    const double tolerance = rule.head_sum_relative * sizes[row] + rule.head_sum_floor * norm;
    if (tolerance > 0) {
      residual.share_of_tolerance =
          std::max(residual.share_of_tolerance, std::abs(sums[row]) / tolerance);
    }
    if (sizes[row] > 0)
      residual.relative = std::max(residual.relative, std::abs(sums[row]) / sizes[row]);
  }
  return residual;
}

struct RuleCase {
  const char* name;
  Algorithm algorithm;
  Game game;
  Activation activation;
  Masking masking;
  int rollouts;  // summed into one push, as rollouts_per_push
  int pushes;    // applied one after the other: early and later gradients both
};

// Every gradient the worker's rules compute passes, through either wire encoding, for
// a3c (one rollout of 20 steps, and 16 summed: 320), a2c (16 environments x 5 steps) and
// vpg (a batch of 4 whole episodes), as the network learns; and from a policy far more confident
// than training makes it (the head's weights x20 and x100: the other actions' probabilities round
// away next to 1, a step's logit gradient no longer sums to zero in float, and only the floor keeps
// the push). The worst residual is printed: the margin GradientRule's comment states.
TEST(PolicyHeadTest, RealGradientsOfEveryRulePassThroughBothEncodings) {
  const std::vector<RuleCase> cases = {
      {"a3c x1", Algorithm::kA3c, Game::kClassic, Activation::kRelu, Masking::kOn, 1, 1000},
      {"a3c x16", Algorithm::kA3c, Game::kClassic, Activation::kRelu, Masking::kOn, 16, 300},
      {"a3c x16 tanh unmasked three", Algorithm::kA3c, Game::kThreePassengers, Activation::kTanh,
       Masking::kOff, 16, 100},
      {"a2c", Algorithm::kA2c, Game::kClassic, Activation::kRelu, Masking::kOn, 1, 1000},
      {"vpg", Algorithm::kVpg, Game::kClassic, Activation::kRelu, Masking::kOn, 1, 240},
  };
  const GradientRule rule;
  double worst_share = 0.0, worst_relative = 0.0;
  for (const RuleCase& c : cases) {
    SCOPED_TRACE(c.name);
    TrainOptions options;
    options.algorithm = c.algorithm;
    options.game.game = c.game;
    options.activation = c.activation;
    options.masking = c.masking;
    options.seed = 7;
    options.rollouts_per_push = c.rollouts;
    ASSERT_TRUE(options.Validate().ok());
    const NetworkShape shape = options.network_shape();
    PushAdmission admission(PushLimits::For(options, c.rollouts), rule, shape);
    ParameterServer server(ParameterServerOptions::From(options));
    std::unique_ptr<LearningRule> learning_rule = MakeLearningRule(options, options.seed);
    for (int i = 0; i < c.pushes; ++i) {
      const int64_t version = server.CopyWeights(learning_rule->weights_buffer());
      const RolloutGradient push = WorkerPush(learning_rule.get());
      for (GradientEncoding encoding :
           {GradientEncoding::kDense, GradientEncoding::kSparseWhenSmaller}) {
        wire::GradientPush wire_push;
        EncodeGradient(shape, push.gradient, encoding, &wire_push);
        Eigen::VectorXf received;
        ASSERT_TRUE(DecodeGradient(shape, wire_push, &received).ok());
        const std::span<const float> values(received.data(), received.size());
        const Status status = admission.CheckPolicyHead(values, StableNorm(values));
        ASSERT_TRUE(status.ok()) << "push " << i << ": " << status.message();
        const HeadResidual residual = MeasureHead(shape, received, rule);
        worst_share = std::max(worst_share, residual.share_of_tolerance);
        worst_relative = std::max(worst_relative, residual.relative);
      }
      ASSERT_TRUE(server.Apply(push, version).accepted());
    }
    for (float confidence : {20.0f, 100.0f}) {
      server.CopyWeights(learning_rule->weights_buffer());
      Eigen::VectorXf& weights = *learning_rule->weights_buffer();
      const int last = shape.num_layers() - 1;
      const int64_t inputs = shape.layer_inputs(last);
      for (int k = 0; k < kNumActions; ++k) {
        weights.segment(shape.weight_offset(last) + k * inputs, inputs) *= confidence;
        weights[shape.bias_offset(last) + k] *= confidence;
      }
      const RolloutGradient push = WorkerPush(learning_rule.get());
      const std::span<const float> values(push.gradient.data(), push.gradient.size());
      const Status status = admission.CheckPolicyHead(values, StableNorm(values));
      EXPECT_TRUE(status.ok()) << "x" << confidence << ": " << status.message();
      const HeadResidual residual = MeasureHead(shape, push.gradient, rule);
      worst_share = std::max(worst_share, residual.share_of_tolerance);
      worst_relative = std::max(worst_relative, residual.relative);
    }
    EXPECT_EQ(admission.implausible(), 0);
  }
  std::printf(
      "worst policy-head residual: %.3g of its row's sum |G| (rule %.3g), %.3g of the "
      "tolerance\n",
      worst_relative, rule.head_sum_relative, worst_share);
  // A margin of 10x at least: float rounding on another machine moves it by far less.
  EXPECT_LT(worst_share, 0.1);
}

// A gradient of a real push with an all-ones one, with one head weight moved by as much
// as its row holds, and scaled far down (RMSProp divides the scale out).
TEST(PolicyHeadTest, AllOnesAndPerturbedHeadsAreRefusedAndCounted) {
  TrainOptions options;
  options.seed = 3;
  const NetworkShape shape = options.network_shape();
  PushAdmission admission(PushLimits::For(options, 1), {}, shape);
  std::unique_ptr<LearningRule> rule = MakeLearningRule(options, options.seed);
  ActorCriticNet net(shape, 1);
  net.Initialize(options.seed);
  *rule->weights_buffer() = net.parameters();
  const RolloutGradient real = WorkerPush(rule.get());
  auto check = [&](const Eigen::VectorXf& gradient) {
    const std::span<const float> values(gradient.data(), gradient.size());
    return admission.CheckPolicyHead(values, StableNorm(values));
  };
  ASSERT_TRUE(check(real.gradient).ok()) << check(real.gradient).message();
  EXPECT_EQ(admission.implausible(), 0);

  const Status ones = check(Eigen::VectorXf::Ones(shape.num_parameters()));
  ASSERT_FALSE(ones.ok());
  EXPECT_THAT(ones.message(), HasSubstr("not of a softmax policy"));
  EXPECT_THAT(ones.message(), HasSubstr("hidden unit 0 sum to 6"));
  EXPECT_FALSE(check(Eigen::VectorXf::Constant(shape.num_parameters(), 1e-9f)).ok());
  EXPECT_FALSE(check(Eigen::VectorXf::Constant(shape.num_parameters(), -1e17f)).ok());
  EXPECT_EQ(admission.implausible(), 3);

  // One head column of the real gradient perturbed: the weight from hidden unit 17 into
  // logit 2 moved by a tenth of what its row holds.
  const int last = shape.num_layers() - 1;
  const int64_t inputs = shape.layer_inputs(last);
  int64_t row = 17;
  double size = 0.0;
  // The first unit from 17 on that the rollout used (a dead ReLU's row is all zeros).
  for (; row < inputs; ++row) {
    size = 0.0;
    for (int k = 0; k < kNumActions; ++k) {
      size += std::abs(real.gradient[shape.weight_offset(last) + k * inputs + row]);
    }
    if (size > 0) break;
  }
  ASSERT_LT(row, inputs);
  Eigen::VectorXf perturbed = real.gradient;
  perturbed[shape.weight_offset(last) + 2 * inputs + row] += static_cast<float>(0.1 * size);
  const Status column = check(perturbed);
  ASSERT_FALSE(column.ok());
  EXPECT_THAT(column.message(), HasSubstr("hidden unit " + std::to_string(row) + " "));
  // A bias of the head moved instead.
  Eigen::VectorXf bias = real.gradient;
  bias[shape.bias_offset(last) + 4] += 0.5f;
  const Status biases = check(bias);
  ASSERT_FALSE(biases.ok());
  EXPECT_THAT(biases.message(), HasSubstr("biases"));
  EXPECT_EQ(admission.implausible(), 5);
  // The value head and the hidden layers are not constrained: a change there passes.
  Eigen::VectorXf value = real.gradient;
  value[shape.weight_offset(last) + kValueOutput * inputs + 3] += 1.0f;
  value[0] += 1.0f;
  EXPECT_TRUE(check(value).ok());
  // Made-up gradients with a zero-sum head, as the service tests push, pass.
  EXPECT_TRUE(check(testutil::WithZeroSumPolicyHead(
                        shape, Eigen::VectorXf::Constant(shape.num_parameters(), 0.01f)))
                  .ok());
  EXPECT_TRUE(check(Eigen::VectorXf::Zero(shape.num_parameters())).ok());
  EXPECT_EQ(admission.implausible(), 5);
}

}  // namespace
}  // namespace taxirl
