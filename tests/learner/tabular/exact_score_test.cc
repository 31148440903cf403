#include "learner/tabular/exact_score.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "common/base/random.h"
#include "common/game/taxi_world.h"
#include "learner/tabular/value_iteration.h"

namespace taxirl {
namespace {

GameConfig Classic() {
  GameConfig config;
  config.game = Game::kClassic;
  return config;
}
GameConfig Three() { return GameConfig{}; }

std::vector<double> UniformRandom(int num_states) {
  return std::vector<double>(static_cast<size_t>(num_states) * kNumActions, 1.0 / kNumActions);
}

std::vector<int> OptimalPolicy(const ExactScorer& scorer) {
  Result<ValueIterationResult> vi =
      RunValueIteration(BellmanModel::Build(scorer.model()), ValueIterationOptions{});
  EXPECT_TRUE(vi.ok()) << vi.status().ToString();
  return vi->policy;
}

// The mean undiscounted return of `episodes` simulated episodes, and its standard error.
struct SampleMean {
  double mean;
  double standard_error;
};
SampleMean Simulate(const GameConfig& config, const std::vector<double>& probabilities,
                    int episodes, uint64_t seed) {
  TaxiWorld world(config);
  world.Reset(seed);
  Rng policy_rng(Rng::DeriveSeed(seed, 1));
  double sum = 0.0;
  double sum_squares = 0.0;
  for (int e = 0; e < episodes; ++e) {
    int state = world.Reset().state;
    double episode_return = 0.0;
    while (true) {
      double u = policy_rng.UniformDouble();
      int action = 0;
      while (action < kNumActions - 1 && u >= probabilities[state * kNumActions + action]) {
        u -= probabilities[state * kNumActions + action];
        ++action;
      }
      const StepResult step = world.Step(action);
      episode_return += step.reward;
      state = step.state;
      if (step.terminated || step.truncated) break;
    }
    sum += episode_return;
    sum_squares += episode_return * episode_return;
  }
  const double mean = sum / episodes;
  const double variance = (sum_squares - episodes * mean * mean) / (episodes - 1);
  return {mean, std::sqrt(variance / episodes)};
}

// The reference: the time-indexed DP of SPEC 4 written plainly over every state and the raw
// outcome lists, with no renumbering, lifting or early stop.
double NaiveScore(const TabularModel& model, const std::vector<double>& probabilities) {
  std::vector<double> value(model.num_states, 0.0);
  for (int t = 0; t < model.config.time_limit; ++t) {
    std::vector<double> next(model.num_states, 0.0);
    for (int s = 0; s < model.num_states; ++s) {
      for (int a = 0; a < kNumActions; ++a) {
        for (int i = model.begin(s, a); i < model.end(s, a); ++i) {
          next[s] += probabilities[s * kNumActions + a] * model.probability[i] *
                     (model.reward[i] + (model.terminal[i] ? 0.0 : value[model.next_state[i]]));
        }
      }
    }
    value = next;
  }
  double score = 0.0;
  for (int s = 0; s < model.num_states; ++s) score += model.start_probability[s] * value[s];
  return score;
}

TEST(ExactScorerTest, AgreesWithANaiveFiniteHorizonDp) {
  GameConfig rainy = Three();
  rainy.move_success_probability = 0.8;
  GameConfig short_three = Three();
  short_three.time_limit = 37;  // odd: every bit of the lifting matters
  for (const GameConfig& config : {Classic(), Three(), rainy, short_three}) {
    SCOPED_TRACE(config.Describe());
    const ExactScorer scorer(config);
    const int n = scorer.model().num_states;
    std::vector<int> spoiled = OptimalPolicy(scorer);
    for (int s = 0; s < n; s += 5) spoiled[s] = (s / 5) % kNumActions;
    const std::vector<int> all_west(n, kWest);
    for (const std::vector<int>& policy : {OptimalPolicy(scorer), spoiled, all_west}) {
      const double naive = NaiveScore(scorer.model(), PolicyProbabilities(policy));
      EXPECT_NEAR(scorer.ScoreDeterministic(policy).score, naive, 1e-9 * std::abs(naive));
      EXPECT_NEAR(scorer.ScoreStochastic(PolicyProbabilities(policy)).score, naive,
                  1e-9 * std::abs(naive));
    }
    const std::vector<double> uniform = UniformRandom(n);
    const double naive = NaiveScore(scorer.model(), uniform);
    EXPECT_NEAR(scorer.ScoreStochastic(uniform).score, naive, 1e-9 * std::abs(naive));
  }
}

TEST(ExactScorerTest, OptimalScoreOfClassicIsExactly7_93) {
  const ExactScorer scorer(Classic());
  EXPECT_NEAR(scorer.optimal_score(), 7.93, 1e-9);
}

TEST(ExactScorerTest, OptimalScoreOfThreePassengersIsExactly23_18) {
  const ExactScorer scorer(Three());
  EXPECT_NEAR(scorer.optimal_score(), 23.18, 1e-9);
}

TEST(ExactScorerTest, OptimalPolicyIsSolvedWithEveryActionOptimal) {
  for (const GameConfig& config : {Classic(), Three()}) {
    const ExactScorer scorer(config);
    const PolicyScore score = scorer.ScoreDeterministic(OptimalPolicy(scorer));
    EXPECT_NEAR(score.score, scorer.optimal_score(), 1e-9);
    EXPECT_NEAR(score.gap, 0.0, 1e-9);
    EXPECT_TRUE(score.solved);
    EXPECT_DOUBLE_EQ(score.optimal_action_share, 1.0);
  }
}

TEST(ExactScorerTest, UniformRandomPolicyScoresAboutMinus771AndMinus784) {
  const ExactScorer classic(Classic());
  const PolicyScore classic_score = classic.ScoreStochastic(UniformRandom(kClassicStates));
  EXPECT_NEAR(classic_score.score, -771.0, 1.0);
  EXPECT_FALSE(classic_score.solved);
  const ExactScorer three(Three());
  const PolicyScore three_score = three.ScoreStochastic(UniformRandom(3 * kClassicStates));
  EXPECT_NEAR(three_score.score, -784.0, 1.0);
  // Uniform on ties: the most likely action is South everywhere.
  EXPECT_GT(three_score.optimal_action_share, 0.0);
  EXPECT_LT(three_score.optimal_action_share, 1.0);
}

TEST(ExactScorerTest, StochasticScoreOfADeterministicPolicyMatchesTheDeterministicOne) {
  const ExactScorer scorer(Three());
  std::vector<int> policy = OptimalPolicy(scorer);
  // Spoil a few states so the policy loops somewhere and the comparison is not trivial.
  for (int s = 0; s < scorer.model().num_states; s += 7) policy[s] = kPickup;
  const PolicyScore deterministic = scorer.ScoreDeterministic(policy);
  const PolicyScore stochastic = scorer.ScoreStochastic(PolicyProbabilities(policy));
  // Two dynamic programmes (one action per state, a sum over probabilities) round apart by
  // a few ulps per step over 200 steps: 1e-9 relative is far below any score difference.
  EXPECT_NEAR(deterministic.score, stochastic.score, 1e-9 * std::abs(deterministic.score));
  EXPECT_DOUBLE_EQ(deterministic.optimal_action_share, stochastic.optimal_action_share);
  EXPECT_LT(deterministic.optimal_action_share, 1.0);
  EXPECT_GT(deterministic.gap, 1.0);
}

TEST(ExactScorerTest, ReachableStatesExcludeThoseOnlyEnteredAtTermination) {
  const ExactScorer scorer(Classic());
  // Passenger at a stand other than the destination, or aboard: 25 cells x 16.
  EXPECT_EQ(scorer.reachable_states().size(), 400u);
  for (int s : scorer.reachable_states()) {
    const TaxiState t = DecodeState(s);
    EXPECT_NE(t.passenger, t.destination) << s;
  }
}

// The exact score is the expectation a simulation estimates: they agree within 4 standard
// errors (a false alarm once in ~16,000 runs, and the seeds are fixed).
TEST(ExactScorerTest, AgreesWithMonteCarloSimulation) {
  struct Case {
    GameConfig config;
    const char* name;
  };
  GameConfig rainy_three = Three();
  rainy_three.move_success_probability = 0.8;
  GameConfig short_classic = Classic();
  short_classic.time_limit = 30;
  for (const Case& c : {Case{Classic(), "classic"}, Case{rainy_three, "rainy three"},
                        Case{short_classic, "classic, time limit 30"}}) {
    const ExactScorer scorer(c.config);
    // A policy that is optimal with probability 0.7 and uniform otherwise, so that both
    // deliveries and truncations happen.
    const std::vector<int> optimal = OptimalPolicy(scorer);
    std::vector<double> policy(UniformRandom(scorer.model().num_states));
    for (int s = 0; s < scorer.model().num_states; ++s) {
      for (int a = 0; a < kNumActions; ++a) {
        policy[s * kNumActions + a] = 0.3 / kNumActions + (a == optimal[s] ? 0.7 : 0.0);
      }
    }
    const double exact = scorer.ScoreStochastic(policy).score;
    const SampleMean sampled = Simulate(c.config, policy, 20000, 42);
    EXPECT_NEAR(sampled.mean, exact, 4.0 * sampled.standard_error)
        << c.name << ": standard error " << sampled.standard_error;
    EXPECT_LT(sampled.standard_error, 0.5) << c.name;
  }
}

TEST(ExactScorerTest, TimeLimitBoundsTheScoreOfALoopingPolicy) {
  GameConfig config = Classic();
  config.time_limit = 50;
  const ExactScorer scorer(config);
  // Illegal pickups forever: -10 per step until truncation.
  const std::vector<int> policy(kClassicStates, kPickup);
  const PolicyScore score = scorer.ScoreDeterministic(policy);
  // Pickup is legal on the passenger's stand (1 state in 25 cells), so not exactly -500.
  EXPECT_LT(score.score, -400.0);
  EXPECT_GE(score.score, -500.0);
}

// With a step reward of 1e308 the values overflow; value iteration must say so at once, not
// after its cap of 1,000,000 sweeps (1.8 s on classic).
TEST(ExactScorerTest, RewardsThatOverflowGiveANonFiniteOptimumAtOnce) {
  GameConfig config;
  config.game = Game::kClassic;
  config.rewards.step = 1e308;
  const ExactScorer scorer(config);
  EXPECT_FALSE(std::isfinite(scorer.optimal_score()));
}

TEST(ExactScorerTest, OptimalQSatisfiesTheBellmanEquation) {
  GameConfig config = Three();
  config.move_success_probability = 0.8;
  const ExactScorer scorer(config);
  const BellmanModel bellman = BellmanModel::Build(scorer.model());
  std::vector<double> values(bellman.num_states);
  for (int s = 0; s < bellman.num_states; ++s) {
    const double* row = &scorer.optimal_q()[s * kNumActions];
    values[s] = *std::max_element(row, row + kNumActions);
  }
  EXPECT_LT(BellmanResidual(bellman, scorer.gamma(), values), 1e-10);
}

}  // namespace
}  // namespace taxirl
