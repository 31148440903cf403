// The simulator against the model (SPEC 2: "the simulator and the model never disagree").
//
// For every (state, action) the simulator is put in the state (SetState) and stepped.
// Deterministic pairs must give the model's one outcome exactly. Pairs with chance (rainy
// moves, three-passenger respawns) are sampled kSamples times with a fixed seed, and:
//   - every sample must be one of the model's outcomes (next state, reward, terminal);
//   - each outcome's count must pass an exact two-sided Chernoff bound for
//     Binomial(kSamples, q): P(|X/n - q| that far) <= 2 exp(-n KL(X/n || q)), at
//     kPerOutcomeAlpha, which is tiny because thousands of outcomes are tested;
//   - the chi-square statistic summed over all pairs must stay under its 1 - 1e-9
//     quantile (Wilson-Hilferty, accurate at thousands of degrees of freedom). That sum
//     sees a small bias that would hide in any one pair.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "common/game/tabular_model.h"
#include "common/game/taxi_world.h"

namespace taxirl {
namespace {

constexpr int kSamples = 4000;
constexpr double kPerOutcomeAlpha = 1e-10;
constexpr double kGlobalZ = 6.0;  // one-sided normal quantile of 1 - 1e-9

// Kullback-Leibler divergence of Bernoulli(x) from Bernoulli(q).
double BernoulliKl(double x, double q) {
  double kl = 0;
  if (x > 0) kl += x * std::log(x / q);
  if (x < 1) kl += (1 - x) * std::log((1 - x) / (1 - q));
  return kl;
}

// Upper bound on the two-sided tail probability of seeing `count` or something as far
// from the mean in Binomial(n, q) (Chernoff-Hoeffding, exact as a bound).
double TwoSidedTailBound(int count, int n, double q) {
  return std::min(1.0, 2.0 * std::exp(-n * BernoulliKl(static_cast<double>(count) / n, q)));
}

// The chi-square quantile at 1 - alpha for `df` degrees of freedom, via Wilson-Hilferty.
double ChiSquareQuantile(double df, double z) {
  const double a = 2.0 / (9.0 * df);
  return df * std::pow(1.0 - a + z * std::sqrt(a), 3.0);
}

struct Totals {
  int deterministic_pairs = 0;
  int random_pairs = 0;
  double chi_square = 0;
  int degrees_of_freedom = 0;
};

// Checks every (state, action) of `config`; `totals` says what was checked.
void CheckSimulatorAgainstModel(const GameConfig& config, uint64_t seed, Totals* out) {
  const TabularModel model = TabularModel::Build(config);
  TaxiWorld world(config);
  world.Reset(seed);
  Totals& totals = *out;
  std::vector<int> counts;
  for (int state = 0; state < model.num_states; ++state) {
    for (int action = 0; action < kNumActions; ++action) {
      const int begin = model.begin(state, action);
      const int outcomes = model.end(state, action) - begin;
      const std::string where = "state " + std::to_string(state) + " action " +
                                std::to_string(action) + " (" + config.Describe() + ")";
      if (outcomes == 1) {
        ++totals.deterministic_pairs;
        for (int repeat = 0; repeat < 3; ++repeat) {
          world.SetState(state);
          const StepResult r = world.Step(action);
          EXPECT_EQ(r.state, model.next_state[begin]) << where;
          EXPECT_EQ(r.reward, model.reward[begin]) << where;
          EXPECT_EQ(r.terminated, model.terminal[begin] != 0) << where;
          EXPECT_FALSE(r.truncated) << where;
          EXPECT_EQ(world.state(), r.state) << where;
        }
        continue;
      }
      ++totals.random_pairs;
      counts.assign(outcomes, 0);
      for (int sample = 0; sample < kSamples; ++sample) {
        world.SetState(state);
        const StepResult r = world.Step(action);
        int matched = -1;
        for (int i = 0; i < outcomes; ++i) {
          if (model.next_state[begin + i] == r.state && model.reward[begin + i] == r.reward &&
              (model.terminal[begin + i] != 0) == r.terminated) {
            matched = i;
          }
        }
        ASSERT_GE(matched, 0) << where << ": the simulator gave next state " << r.state
                              << ", reward " << r.reward << ", which the model does not list";
        ++counts[matched];
      }
      for (int i = 0; i < outcomes; ++i) {
        const double q = model.probability[begin + i];
        const double expected = q * kSamples;
        EXPECT_GT(TwoSidedTailBound(counts[i], kSamples, q), kPerOutcomeAlpha)
            << where << ": outcome " << model.next_state[begin + i] << " came " << counts[i]
            << " times in " << kSamples << ", expected " << expected;
        totals.chi_square += (counts[i] - expected) * (counts[i] - expected) / expected;
      }
      totals.degrees_of_freedom += outcomes - 1;
    }
  }
}

Totals Check(const GameConfig& config, uint64_t seed) {
  Totals totals;
  CheckSimulatorAgainstModel(config, seed, &totals);
  return totals;
}

void ExpectGlobalChiSquareFits(const Totals& totals) {
  ASSERT_GT(totals.degrees_of_freedom, 0);
  const double limit = ChiSquareQuantile(totals.degrees_of_freedom, kGlobalZ);
  EXPECT_LT(totals.chi_square, limit)
      << "chi-square " << totals.chi_square << " on " << totals.degrees_of_freedom << " df";
  // A simulator that copied the model's expectations would give a sum far below its
  // degrees of freedom: the counts must also scatter as binomials do.
  EXPECT_GT(totals.chi_square, ChiSquareQuantile(totals.degrees_of_freedom, -kGlobalZ));
}

TEST(SimulatorVsModel, ClassicDryIsDeterministicAndExact) {
  GameConfig config;
  config.game = Game::kClassic;
  const Totals totals = Check(config, 1);
  EXPECT_EQ(totals.deterministic_pairs, 500 * kNumActions);
  EXPECT_EQ(totals.random_pairs, 0);
}

TEST(SimulatorVsModel, ClassicRainySamplesMatchTheModel) {
  GameConfig config;
  config.game = Game::kClassic;
  config.move_success_probability = 0.8;
  const Totals totals = Check(config, 2);
  EXPECT_GT(totals.random_pairs, 1000);
  EXPECT_GT(totals.deterministic_pairs, 1000);  // pickup, dropoff, blocked moves
  ExpectGlobalChiSquareFits(totals);
}

TEST(SimulatorVsModel, ThreePassengersDryRespawnsMatchTheModel) {
  GameConfig config;
  config.game = Game::kThreePassengers;
  const Totals totals = Check(config, 3);
  // Chance only in the respawn: taxi on the destination with the passenger aboard,
  // delivered 0 or 1: 4 destinations x 2.
  EXPECT_EQ(totals.random_pairs, 8);
  EXPECT_EQ(totals.degrees_of_freedom, 8 * 11);
  ExpectGlobalChiSquareFits(totals);
}

TEST(SimulatorVsModel, ThreePassengersRainySamplesMatchTheModel) {
  GameConfig config;
  config.game = Game::kThreePassengers;
  config.move_success_probability = 0.8;
  const Totals totals = Check(config, 4);
  EXPECT_GT(totals.random_pairs, 3000);
  ExpectGlobalChiSquareFits(totals);
}

TEST(SimulatorVsModel, ALowSuccessProbabilityMatchesTheModel) {
  GameConfig config;
  config.game = Game::kClassic;
  config.move_success_probability = 0.3;
  ExpectGlobalChiSquareFits(Check(config, 5));
}

}  // namespace
}  // namespace taxirl
