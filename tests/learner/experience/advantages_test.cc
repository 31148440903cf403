// V-trace, GAE and PPO's clipped surrogate against naive implementations of their
// definitions (the paper's sums, not the backward recursions the code uses), on random
// segments with terminal and truncated steps and every clipping regime.

#include "learner/experience/advantages.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "common/base/random.h"

namespace taxirl {
namespace {

struct Segment {
  std::vector<float> rewards, values, next_values, log_rhos;
  std::vector<SegmentStepEnd> ends;
  SegmentSteps steps() const { return {rewards, values, next_values, ends}; }
};

// A random segment: its next values are the next step's value where the step continues
// (the bootstrap state's at the end), an unrelated state's value at a truncation.
Segment RandomSegment(Rng* rng, int length) {
  Segment s;
  auto uniform = [rng](double lo, double hi) {
    return static_cast<float>(lo + (hi - lo) * rng->UniformDouble());
  };
  for (int t = 0; t < length; ++t) {
    s.rewards.push_back(uniform(-1, 1));
    s.values.push_back(uniform(-2, 2));
    s.log_rhos.push_back(uniform(-2, 2));
    const double end = rng->UniformDouble();
    s.ends.push_back(end < 0.1   ? SegmentStepEnd::kTerminal
                     : end < 0.2 ? SegmentStepEnd::kTruncated
                                 : SegmentStepEnd::kContinues);
  }
  const float bootstrap = uniform(-2, 2);
  for (int t = 0; t < length; ++t) {
    const bool last = t + 1 == length;
    s.next_values.push_back(s.ends[t] == SegmentStepEnd::kTruncated ? uniform(-2, 2)
                            : last                                  ? bootstrap
                                                                    : s.values[t + 1]);
  }
  return s;
}

// The last step of the trace that starts at s: the first that ends an episode or the
// segment.
size_t TraceEnd(const Segment& seg, size_t s) {
  size_t t = s;
  while (seg.ends[t] == SegmentStepEnd::kContinues && t + 1 < seg.ends.size()) ++t;
  return t;
}

double NextValue(const Segment& seg, size_t t) {
  return seg.ends[t] == SegmentStepEnd::kTerminal ? 0.0 : seg.next_values[t];
}

// Espeholt et al. (2018), equation (1): v_s = V(x_s) + sum_t gamma^(t-s) (prod c_i) delta_t.
std::vector<double> NaiveVTraceTargets(const Segment& seg, const VTraceOptions& o) {
  std::vector<double> targets;
  for (size_t s = 0; s < seg.rewards.size(); ++s) {
    double sum = 0.0, discount = 1.0, traces = 1.0;
    for (size_t t = s; t <= TraceEnd(seg, s); ++t) {
      const double ratio = std::exp(static_cast<double>(seg.log_rhos[t]));
      const double rho = std::min<double>(o.rho_bar, ratio);
      const double delta = rho * (seg.rewards[t] + o.gamma * NextValue(seg, t) - seg.values[t]);
      sum += discount * traces * delta;
      discount *= o.gamma;
      traces *= std::min<double>(o.c_bar, ratio);
    }
    targets.push_back(seg.values[s] + sum);
  }
  return targets;
}

TEST(VTraceTest, MatchesThePapersSumOnRandomSegmentsWithEveryClipping) {
  Rng rng(11);
  constexpr float kInf = std::numeric_limits<float>::infinity();
  for (const VTraceOptions options :
       {VTraceOptions{}, VTraceOptions{0.9f, 0.5f, 0.5f}, VTraceOptions{0.99f, 2.0f, 0.7f},
        VTraceOptions{0.95f, kInf, kInf}}) {
    for (int trial = 0; trial < 200; ++trial) {
      const Segment seg = RandomSegment(&rng, 1 + static_cast<int>(rng.UniformInt(30)));
      const size_t n = seg.rewards.size();
      std::vector<float> targets(n), pg(n);
      VTrace(seg.steps(), seg.log_rhos, options, targets, pg);
      const std::vector<double> expected = NaiveVTraceTargets(seg, options);
      for (size_t s = 0; s < n; ++s) {
        ASSERT_NEAR(targets[s], expected[s], 1e-4 * (1 + std::abs(expected[s])))
            << "trial " << trial << " step " << s;
        const bool continues = s != TraceEnd(seg, s);
        const double next = continues ? expected[s + 1] : NextValue(seg, s);
        const double rho =
            std::min<double>(options.rho_bar, std::exp(static_cast<double>(seg.log_rhos[s])));
        const double want = rho * (seg.rewards[s] + options.gamma * next - seg.values[s]);
        ASSERT_NEAR(pg[s], want, 1e-4 * (1 + std::abs(want))) << "trial " << trial << " step " << s;
      }
    }
  }
}

// On-policy (pi = mu) and without clipping, V-trace's target is the n-step return: the
// discounted rewards to the trace's end, then its bootstrap value.
TEST(VTraceTest, OnPolicyTargetIsTheNStepReturn) {
  Rng rng(5);
  for (int trial = 0; trial < 100; ++trial) {
    Segment seg = RandomSegment(&rng, 1 + static_cast<int>(rng.UniformInt(25)));
    std::fill(seg.log_rhos.begin(), seg.log_rhos.end(), 0.0f);
    const size_t n = seg.rewards.size();
    std::vector<float> targets(n), pg(n);
    const VTraceOptions options{0.97f, 1.0f, 1.0f};
    VTrace(seg.steps(), seg.log_rhos, options, targets, pg);
    for (size_t s = 0; s < n; ++s) {
      double ret = 0.0, discount = 1.0;
      const size_t end = TraceEnd(seg, s);
      for (size_t t = s; t <= end; ++t) {
        ret += discount * seg.rewards[t];
        discount *= options.gamma;
      }
      ret += discount * NextValue(seg, end);
      ASSERT_NEAR(targets[s], ret, 1e-4 * (1 + std::abs(ret))) << "trial " << trial;
    }
  }
}

TEST(GaeTest, MatchesTheDiscountedSumOfTdErrorsAndItsTwoLimits) {
  Rng rng(3);
  for (const float lambda : {0.0f, 0.5f, 0.95f, 1.0f}) {
    for (int trial = 0; trial < 200; ++trial) {
      const Segment seg = RandomSegment(&rng, 1 + static_cast<int>(rng.UniformInt(30)));
      const size_t n = seg.rewards.size();
      const float gamma = 0.99f;
      std::vector<float> advantages(n), targets(n);
      Gae(seg.steps(), gamma, lambda, advantages, targets);
      for (size_t t = 0; t < n; ++t) {
        double expected = 0.0, weight = 1.0;
        for (size_t l = t; l <= TraceEnd(seg, t); ++l) {
          expected += weight * (seg.rewards[l] + gamma * NextValue(seg, l) - seg.values[l]);
          weight *= gamma * lambda;
        }
        ASSERT_NEAR(advantages[t], expected, 1e-4 * (1 + std::abs(expected)))
            << "lambda " << lambda << " trial " << trial << " step " << t;
        ASSERT_NEAR(targets[t], expected + seg.values[t], 1e-4 * (1 + std::abs(expected)));
        if (lambda == 0.0f) {
          // GAE(0) is the one-step TD error.
          const double td = seg.rewards[t] + gamma * NextValue(seg, t) - seg.values[t];
          ASSERT_NEAR(advantages[t], td, 1e-5 * (1 + std::abs(td)));
        }
      }
    }
  }
}

TEST(ClippedSurrogateTest, IsTheMinimumOfBothTermsAndItsGradientMatchesFiniteDifferences) {
  Rng rng(9);
  const double epsilon = 0.2;
  int clipped = 0, unclipped = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    const double old_log_prob = -3.0 * rng.UniformDouble();
    const double log_prob = old_log_prob + 1.0 * (rng.UniformDouble() - 0.5);
    const double advantage = 4.0 * (rng.UniformDouble() - 0.5);
    double gradient = 0.0;
    const double value = ClippedSurrogate(log_prob, old_log_prob, advantage, epsilon, &gradient);
    const double ratio = std::exp(log_prob - old_log_prob);
    const double naive =
        std::min(ratio * advantage, std::clamp(ratio, 1 - epsilon, 1 + epsilon) * advantage);
    ASSERT_NEAR(value, naive, 1e-12);
    // Away from the kinks at ratio = 1 +- epsilon, the derivative is the finite difference.
    if (std::abs(ratio - (1 + epsilon)) < 1e-3 || std::abs(ratio - (1 - epsilon)) < 1e-3) continue;
    const double h = 1e-6;
    double ignored = 0.0;
    const double numeric =
        (ClippedSurrogate(log_prob + h, old_log_prob, advantage, epsilon, &ignored) -
         ClippedSurrogate(log_prob - h, old_log_prob, advantage, epsilon, &ignored)) /
        (2 * h);
    ASSERT_NEAR(gradient, numeric, 1e-5) << "ratio " << ratio << " advantage " << advantage;
    (gradient == 0.0 ? clipped : unclipped) += 1;
  }
  EXPECT_GT(clipped, 100) << "the clipped regime is exercised";
  EXPECT_GT(unclipped, 100);
}

}  // namespace
}  // namespace taxirl
