// The network's hand-written backward pass against central finite differences, and the
// masked softmax helpers against their definitions.

#include "common/net/actor_critic_net.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace taxirl {
namespace {

struct Sample {
  int state;
  int action;
  float advantage;
  float target_return;
};

constexpr float kEntropyBeta = 0.3f;  // large, so that the entropy term shows in the check
constexpr float kValueCoefficient = 0.7f;

// The loss the gradient is of, in double from the network's outputs: per sample
// -A log pi(a) - beta H(pi) + c_v (R - V)^2 / 2, pi the masked softmax.
double Loss(ActorCriticNet* net, const std::vector<Sample>& samples) {
  std::vector<int> states;
  for (const Sample& s : samples) states.push_back(s.state);
  net->Forward(states);
  double loss = 0.0;
  for (size_t b = 0; b < samples.size(); ++b) {
    const float* out = net->output(static_cast<int>(b));
    const ActionMask mask = PolicyMask(samples[b].state, Masking::kOn);
    double max_logit = -1e300;
    for (int a = 0; a < kNumActions; ++a) {
      if (mask.allows(a)) max_logit = std::max(max_logit, static_cast<double>(out[a]));
    }
    double sum = 0.0;
    for (int a = 0; a < kNumActions; ++a) {
      if (mask.allows(a)) sum += std::exp(out[a] - max_logit);
    }
    double entropy = 0.0;
    for (int a = 0; a < kNumActions; ++a) {
      if (!mask.allows(a)) continue;
      const double log_p = out[a] - max_logit - std::log(sum);
      entropy -= std::exp(log_p) * log_p;
    }
    const double log_pa = out[samples[b].action] - max_logit - std::log(sum);
    const double value_error = samples[b].target_return - out[kValueOutput];
    loss += -samples[b].advantage * log_pa - kEntropyBeta * entropy +
            kValueCoefficient * value_error * value_error / 2.0;
  }
  return loss;
}

Eigen::VectorXf AnalyticGradient(ActorCriticNet* net, const std::vector<Sample>& samples) {
  std::vector<int> states;
  for (const Sample& s : samples) states.push_back(s.state);
  net->Forward(states);
  for (size_t b = 0; b < samples.size(); ++b) {
    const int column = static_cast<int>(b);
    float* g = net->output_gradient(column);
    PolicyLossGradient(net->output(column), PolicyMask(samples[b].state, Masking::kOn),
                       samples[b].action, samples[b].advantage, kEntropyBeta, g);
    g[kValueOutput] = -kValueCoefficient * (samples[b].target_return - net->value(column));
  }
  Eigen::VectorXf gradient = Eigen::VectorXf::Zero(net->num_parameters());
  net->Backward(static_cast<int>(samples.size()), &gradient);
  return gradient;
}

// A batch with a masked action set in every state, actions drawn among the allowed ones.
std::vector<Sample> MakeSamples(Game game, int count, uint64_t seed) {
  Rng rng(seed);
  const int num_states = game == Game::kClassic ? kClassicStates : 3 * kClassicStates;
  std::vector<Sample> samples;
  while (static_cast<int>(samples.size()) < count) {
    Sample s;
    s.state = static_cast<int>(rng.UniformInt(num_states));
    const ActionMask mask = PolicyMask(s.state, Masking::kOn);
    do {
      s.action = static_cast<int>(rng.UniformInt(kNumActions));
    } while (!mask.allows(s.action));
    s.advantage = static_cast<float>(2.0 * rng.UniformDouble() - 1.0);
    s.target_return = static_cast<float>(2.0 * rng.UniformDouble() - 1.0);
    samples.push_back(s);
  }
  return samples;
}

struct ShapeCase {
  Game game;
  Encoding encoding;
  Activation activation;
};

class BackwardTest : public ::testing::TestWithParam<ShapeCase> {};

TEST_P(BackwardTest, MatchesCentralFiniteDifferencesInEveryBlock) {
  NetworkShape shape;
  shape.game = GetParam().game;
  shape.encoding = GetParam().encoding;
  shape.activation = GetParam().activation;
  shape.hidden = {9, 7, 6};  // three hidden layers: first, middle and last blocks all exist
  ASSERT_TRUE(shape.Validate().ok());
  const std::vector<Sample> samples = MakeSamples(shape.game, 6, 42);
  ActorCriticNet net(shape, 8);
  net.Initialize(7);
  // Larger weights than the default make the logits, the entropy and the value far from
  // trivial, so every term of the loss contributes.
  net.mutable_parameters() *= 2.0f;
  const Eigen::VectorXf analytic = AnalyticGradient(&net, samples);

  const float h = 2e-3f;
  const double center = Loss(&net, samples);
  int kinks = 0, total = 0;
  for (int layer = 0; layer < shape.num_layers(); ++layer) {
    double max_gradient = 0.0;
    for (int64_t i = shape.weight_offset(layer); i < shape.weight_offset(layer + 1); ++i) {
      const float saved = net.parameters()[i];
      net.mutable_parameters()[i] = saved + h;
      const double plus = Loss(&net, samples);
      net.mutable_parameters()[i] = saved - h;
      const double minus = Loss(&net, samples);
      net.mutable_parameters()[i] = saved;
      ++total;
      // A ReLU unit whose pre-activation lies within h of 0 makes the loss non-smooth
      // there: the one-sided slopes disagree and the central difference means nothing.
      const double slope_up = (plus - center) / h, slope_down = (center - minus) / h;
      if (shape.activation == Activation::kRelu && std::abs(slope_up - slope_down) > 5e-3) {
        ++kinks;
        continue;
      }
      const double numeric = (plus - minus) / (2.0 * h);
      max_gradient = std::max(max_gradient, std::abs(numeric));
      EXPECT_LT(std::abs(numeric - analytic[i]), 2e-3 + 1e-2 * std::abs(numeric))
          << "layer " << layer << " parameter " << i << ": numeric " << numeric << ", analytic "
          << analytic[i];
    }
    // The block must matter: a gradient that is zero everywhere would pass trivially.
    EXPECT_GT(max_gradient, 1e-2) << "layer " << layer;
  }
  // Kinks are rare; many would mean the check skipped what it should test.
  EXPECT_LE(kinks, total / 100 + 2) << kinks << " of " << total << " parameters at a kink";
}

INSTANTIATE_TEST_SUITE_P(
    Shapes, BackwardTest,
    ::testing::Values(ShapeCase{Game::kClassic, Encoding::kFeatures, Activation::kTanh},
                      ShapeCase{Game::kClassic, Encoding::kFeatures, Activation::kRelu},
                      ShapeCase{Game::kClassic, Encoding::kOneHot, Activation::kTanh},
                      ShapeCase{Game::kClassic, Encoding::kOneHot, Activation::kRelu},
                      ShapeCase{Game::kThreePassengers, Encoding::kFeatures, Activation::kTanh},
                      ShapeCase{Game::kThreePassengers, Encoding::kOneHot, Activation::kRelu}),
    [](const ::testing::TestParamInfo<ShapeCase>& info) {
      return std::string(GameName(info.param.game)) + "_" +
             std::string(EncodingName(info.param.encoding)) + "_" +
             std::string(ActivationName(info.param.activation));
    });

TEST(ActorCriticNetTest, ForwardAtOneColumnMatchesBatchForward) {
  NetworkShape shape;
  shape.game = Game::kThreePassengers;
  shape.hidden = {128, 128};
  ActorCriticNet batch(shape, 4), single(shape, 4);
  batch.Initialize(3);
  single.Initialize(3);
  const std::vector<int> states = {0, 777, 1499, 123};
  batch.Forward(states);
  for (int b = 3; b >= 0; --b) single.ForwardAt(b, states[b]);
  for (int b = 0; b < 4; ++b) {
    for (int k = 0; k < kNumOutputs; ++k) {
      EXPECT_NEAR(batch.output(b)[k], single.output(b)[k], 1e-5f);
    }
  }
}

TEST(ActorCriticNetTest, ParameterCountAndOffsetsFollowTheLayout) {
  NetworkShape shape;
  shape.game = Game::kClassic;
  shape.encoding = Encoding::kOneHot;
  shape.hidden = {128, 128};
  EXPECT_EQ(shape.num_parameters(), 500 * 128 + 128 + 128 * 128 + 128 + 128 * 7 + 7);
  EXPECT_EQ(shape.bias_offset(0), 500 * 128);
  EXPECT_EQ(shape.weight_offset(1), 500 * 128 + 128);
  shape.encoding = Encoding::kFeatures;
  shape.game = Game::kThreePassengers;
  EXPECT_EQ(shape.input_width(), 22);
  EXPECT_EQ(shape.Describe(), "features 22 -> 128 -> 128 -> 7, relu");
}

TEST(ActorCriticNetTest, InitializeIsDeterministicAndBounded) {
  NetworkShape shape;
  shape.hidden = {128, 128};
  ActorCriticNet a(shape, 1), b(shape, 1), c(shape, 1);
  a.Initialize(5);
  b.Initialize(5);
  c.Initialize(6);
  EXPECT_EQ(a.parameters(), b.parameters());
  EXPECT_NE(a.parameters(), c.parameters());
  EXPECT_LE(a.Weights(a.parameters(), 0).cwiseAbs().maxCoeff(), 1.0f / std::sqrt(22.0f));
}

TEST(ActorCriticNetTest, ValidateRejectsBadWidths) {
  NetworkShape shape;
  shape.hidden = {};
  EXPECT_FALSE(shape.Validate().ok());
  shape.hidden = {128, 0};
  const Status status = shape.Validate();
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("got 0"), std::string::npos) << status.message();
}

TEST(MaskedSoftmaxTest, MaskedActionsGetNoProbabilityAndNoGradient) {
  const float logits[kNumActions] = {0.5f, -1.0f, 2.0f, 0.0f, 3.0f, 1.0f};
  const ActionMask mask(0b001101);  // South, East, West
  float p[kNumActions];
  MaskedSoftmax(logits, mask, p);
  const double z = std::exp(0.5) + std::exp(2.0) + std::exp(0.0);
  EXPECT_NEAR(p[0], std::exp(0.5) / z, 1e-6);
  EXPECT_NEAR(p[2], std::exp(2.0) / z, 1e-6);
  EXPECT_EQ(p[1], 0.0f);
  EXPECT_EQ(p[4], 0.0f);
  EXPECT_EQ(p[5], 0.0f);
  EXPECT_EQ(GreedyAction(logits, mask), 2);  // Pickup has the top logit but is masked
  EXPECT_EQ(GreedyAction(logits, ActionMask::All()), 4);

  float g[kNumActions];
  const float entropy = PolicyLossGradient(logits, mask, 0, 1.5f, 0.1f, g);
  double expected_entropy = 0.0;
  for (int a : {0, 2, 3}) expected_entropy -= p[a] * std::log(p[a]);
  EXPECT_NEAR(entropy, expected_entropy, 1e-5);
  EXPECT_EQ(g[1], 0.0f);
  EXPECT_EQ(g[4], 0.0f);
  EXPECT_EQ(g[5], 0.0f);
  // The policy term's gradient sums to zero over the allowed logits (softmax invariance).
  EXPECT_NEAR(g[0] + g[2] + g[3], 0.0, 1e-6);
}

TEST(MaskedSoftmaxTest, GreedyTiesGoToTheLowestIndex) {
  const float logits[kNumActions] = {1.0f, 2.0f, 2.0f, 2.0f, 0.0f, 0.0f};
  EXPECT_EQ(GreedyAction(logits, ActionMask::All()), 1);
  EXPECT_EQ(GreedyAction(logits, ActionMask(0b001100)), 2);
}

// Logits that overflowed: an infinite top logit is the greedy action, NaN is never chosen
// while an allowed action has a number.
TEST(MaskedSoftmaxTest, GreedyTakesAnInfiniteLogitAndPassesOverNaN) {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
  const float logits[kNumActions] = {1.0f, kInf, kNaN, kInf, 0.0f, 2.0f};
  EXPECT_EQ(GreedyAction(logits, ActionMask::All()), 1);
  EXPECT_EQ(GreedyAction(logits, ActionMask(0b110101)), 5);  // South, NaN, Pickup, Dropoff
}

TEST(MaskedSoftmaxTest, SampleActionFollowsTheProbabilities) {
  const float p[kNumActions] = {0.5f, 0.0f, 0.25f, 0.25f, 0.0f, 0.0f};
  Rng rng(9);
  int counts[kNumActions] = {};
  const int n = 40000;
  for (int i = 0; i < n; ++i) ++counts[SampleAction(p, &rng)];
  EXPECT_EQ(counts[1] + counts[4] + counts[5], 0);
  EXPECT_NEAR(counts[0] / static_cast<double>(n), 0.5, 0.01);
  EXPECT_NEAR(counts[2] / static_cast<double>(n), 0.25, 0.01);
}

TEST(ComputePoliciesTest, GreedyIsAllowedAndRowsSumToOne) {
  NetworkShape shape;
  shape.game = Game::kClassic;
  shape.hidden = {128, 128};
  ActorCriticNet net(shape, 64);
  net.Initialize(11);
  for (Masking masking : {Masking::kOn, Masking::kOff}) {
    const NetworkPolicies policies = ComputePolicies(&net, masking);
    ASSERT_EQ(policies.greedy.size(), 500u);
    ASSERT_EQ(policies.probabilities.size(), 3000u);
    for (int s = 0; s < 500; ++s) {
      const ActionMask mask = PolicyMask(s, masking);
      EXPECT_TRUE(mask.allows(policies.greedy[s])) << s;
      double sum = 0.0;
      for (int a = 0; a < kNumActions; ++a) {
        const double p = policies.probabilities[s * kNumActions + a];
        if (!mask.allows(a)) {
          EXPECT_EQ(p, 0.0);
        }
        sum += p;
      }
      EXPECT_NEAR(sum, 1.0, 1e-5);
    }
  }
}

// At 1e30 the float sum of squares overflows; taken alone, it would make the factor 0 and
// zero the gradient. In double the norm is right and the result has the limit.
TEST(ClipGlobalNormTest, HugeValuesAreClippedToTheLimitNotZeroed) {
  Eigen::VectorXf g = Eigen::VectorXf::Constant(10'000, 1e30f);
  EXPECT_NEAR(ClipGlobalNorm(&g, 40.0), 1e32, 1e32 * 1e-6);
  EXPECT_TRUE(g.allFinite());
  EXPECT_NEAR(std::sqrt(g.cast<double>().squaredNorm()), 40.0, 40.0 * 1e-5);
}

TEST(ClipGlobalNormTest, ScalesDownOnlyAboveTheLimit) {
  Eigen::VectorXf g(4);
  g << 3, 0, 4, 0;  // norm 5
  EXPECT_NEAR(ClipGlobalNorm(&g, 10.0), 5.0, 1e-6);
  EXPECT_FLOAT_EQ(g[0], 3.0f);
  EXPECT_NEAR(ClipGlobalNorm(&g, 1.0), 5.0, 1e-6);
  EXPECT_NEAR(g.norm(), 1.0, 1e-6);
  EXPECT_FLOAT_EQ(g[2] / g[0], 4.0f / 3.0f);
  g << 3, 0, 4, 0;
  ClipGlobalNorm(&g, 0.0);  // off
  EXPECT_FLOAT_EQ(g[2], 4.0f);
}

}  // namespace
}  // namespace taxirl
