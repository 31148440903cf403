// The model-free learners, run from the simulator with fixed seeds, reach what the model says:
// the evaluators V^pi, the control learners a solved greedy policy.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "learner/tabular/exact_score.h"
#include "learner/tabular/policy_evaluation.h"
#include "learner/tabular/sampled_evaluation.h"
#include "learner/tabular/td_control.h"
#include "learner/tabular/value_iteration.h"

namespace taxirl {
namespace {

GameConfig Classic() {
  GameConfig config;
  config.game = Game::kClassic;
  return config;
}

// The optimal action with probability 0.9, uniform otherwise: every action is tried, and
// episodes both end and get truncated.
std::vector<double> SoftOptimalPolicy(const BellmanModel& model) {
  const Result<ValueIterationResult> vi = RunValueIteration(model, {});
  EXPECT_TRUE(vi.ok());
  std::vector<double> policy(static_cast<size_t>(model.num_states) * kNumActions);
  for (int s = 0; s < model.num_states; ++s) {
    for (int a = 0; a < kNumActions; ++a) {
      policy[s * kNumActions + a] = 0.1 / kNumActions + (a == vi->policy[s] ? 0.9 : 0.0);
    }
  }
  return policy;
}

struct EvaluationCase {
  GameConfig config;
  std::vector<double> policy;
  std::vector<double> exact;
  std::vector<int> reachable;
};
EvaluationCase MakeCase(const GameConfig& config) {
  const TabularModel raw = TabularModel::Build(config);
  const BellmanModel model = BellmanModel::Build(raw);
  EvaluationCase c{config, SoftOptimalPolicy(model), {}, ReachableStates(raw)};
  Result<std::vector<double>> exact = EvaluatePolicyExactly(model, c.policy, 0.99);
  EXPECT_TRUE(exact.ok());
  c.exact = std::move(exact).value();
  return c;
}

// Tolerances stated here: over all 400 reachable classic states (values between about -30
// and +20), TD(0) with 3M steps and direct evaluation with 100k episodes (about 1.3M steps)
// are within 0.3 on average, and at worst within 1.5 (TD) and 2.5 (direct evaluation, whose
// every-visit returns are noisier); a budget 10x smaller is clearly worse.
TEST(SampledEvaluationTest, TdZeroConvergesToTheExactValuesOfAFixedPolicy) {
  for (GameConfig config : {Classic(), [] {
                              GameConfig rainy = Classic();
                              rainy.move_success_probability = 0.8;
                              return rainy;
                            }()}) {
    SCOPED_TRACE(config.Describe());
    const EvaluationCase c = MakeCase(config);
    TdEvaluationOptions options;
    options.max_steps = 3'000'000;
    options.seed = 7;
    const Result<SampledEvaluationResult> td =
        RunTdEvaluation(config, c.policy, c.reachable, options);
    ASSERT_TRUE(td.ok()) << td.status().ToString();
    const EvaluationError error = ErrorAgainst(*td, c.exact);
    EXPECT_EQ(error.visited_states, 400);
    EXPECT_LT(error.mean_abs, 0.3);
    EXPECT_LT(error.max_abs, 1.5);
    options.max_steps = 300'000;
    const EvaluationError short_error =
        ErrorAgainst(*RunTdEvaluation(config, c.policy, c.reachable, options), c.exact);
    EXPECT_GT(short_error.mean_abs, error.mean_abs * 1.5);
  }
}

TEST(SampledEvaluationTest, DirectEvaluationConvergesToTheExactValuesOfAFixedPolicy) {
  GameConfig rainy = Classic();
  rainy.move_success_probability = 0.8;
  for (const GameConfig& config : {Classic(), rainy}) {
    SCOPED_TRACE(config.Describe());
    const EvaluationCase c = MakeCase(config);
    DirectEvaluationOptions options;
    options.episodes = 100'000;
    options.seed = 7;
    const Result<SampledEvaluationResult> de =
        RunDirectEvaluation(config, c.policy, c.reachable, options);
    ASSERT_TRUE(de.ok()) << de.status().ToString();
    const EvaluationError error = ErrorAgainst(*de, c.exact);
    EXPECT_EQ(error.visited_states, 400);
    EXPECT_LT(error.mean_abs, 0.3);
    EXPECT_LT(error.max_abs, 2.5);
    options.episodes = 10'000;
    const EvaluationError short_error =
        ErrorAgainst(*RunDirectEvaluation(config, c.policy, c.reachable, options), c.exact);
    EXPECT_GT(short_error.mean_abs, error.mean_abs * 1.5);
  }
}

TEST(SampledEvaluationTest, TdZeroOnADeterministicPolicyAndGameIsExact) {
  const TabularModel raw = TabularModel::Build(Classic());
  const BellmanModel model = BellmanModel::Build(raw);
  const Result<ValueIterationResult> vi = RunValueIteration(model, {});
  ASSERT_TRUE(vi.ok());
  TdEvaluationOptions options;
  options.max_steps = 1'000'000;
  const Result<SampledEvaluationResult> td =
      RunTdEvaluation(Classic(), PolicyProbabilities(vi->policy), ReachableStates(raw), options);
  ASSERT_TRUE(td.ok());
  EXPECT_LT(ErrorAgainst(*td, vi->values).max_abs, 1e-6);
}

// Truncation is not termination: with a time limit of 1 every episode is cut after one step,
// so an estimate that treated the cut as an end would be the one-step reward (-1 or -10).
TEST(SampledEvaluationTest, TruncatedEpisodesBootstrapFromTheirLastState) {
  GameConfig config = Classic();
  config.time_limit = 1;
  const TabularModel raw = TabularModel::Build(config);
  const BellmanModel model = BellmanModel::Build(raw);
  const std::vector<double> uniform(static_cast<size_t>(model.num_states) * kNumActions,
                                    1.0 / kNumActions);
  const Result<std::vector<double>> exact = EvaluatePolicyExactly(model, uniform, 0.9);
  ASSERT_TRUE(exact.ok());
  TdEvaluationOptions td_options;
  td_options.gamma = 0.9;
  td_options.max_steps = 3'000'000;
  const Result<SampledEvaluationResult> td =
      RunTdEvaluation(config, uniform, ReachableStates(raw), td_options);
  ASSERT_TRUE(td.ok());
  const EvaluationError td_error = ErrorAgainst(*td, *exact);
  EXPECT_LT(td_error.mean_abs, 1.0);
  // V^pi of the uniform policy at gamma 0.9 is far below one step's reward.
  EXPECT_LT((*exact)[StartState(0)], -20.0);
}

struct ControlCase {
  const char* name;
  Result<TdControlResult> (*run)(const ExactScorer&, const TdControlOptions&);
};
const ControlCase kControlLearners[] = {
    {"q-learning", RunQLearning},
    {"sarsa", RunSarsa},
    {"expected-sarsa", RunExpectedSarsa},
};

// Stated budgets (seed 1, alpha 0.1, epsilon 0.1, gamma 0.99, checks every 5,000 steps):
// 400,000 steps on classic, 1,500,000 on three passengers; each solves well inside.
TEST(TdControlTest, EveryLearnerSolvesClassicAndThreeWithinItsBudget) {
  for (const auto& [game, budget] : {std::pair{Game::kClassic, int64_t{400'000}},
                                     std::pair{Game::kThreePassengers, int64_t{1'500'000}}}) {
    GameConfig config;
    config.game = game;
    const ExactScorer scorer(config);
    for (const ControlCase& learner : kControlLearners) {
      SCOPED_TRACE(std::string(learner.name) + " on " + std::string(GameName(game)));
      TdControlOptions options;
      options.max_steps = budget;
      const Result<TdControlResult> result = learner.run(scorer, options);
      ASSERT_TRUE(result.ok()) << result.status().ToString();
      EXPECT_TRUE(result->solved);
      EXPECT_TRUE(result->final_score.solved);
      EXPECT_LT(result->best_gap, kSolvedGap);
      EXPECT_GT(result->steps_to_solve, 0);
      EXPECT_LE(result->steps_to_solve, budget);
      EXPECT_EQ(result->steps_to_solve % options.check_interval, 0);
      EXPECT_EQ(result->env_steps, result->steps_to_solve);  // stops when solved
      EXPECT_EQ(result->checks, result->steps_to_solve / options.check_interval);
    }
  }
}

TEST(TdControlTest, ATooSmallBudgetReportsTheBestGapUnsolved) {
  const ExactScorer scorer(Classic());
  TdControlOptions options;
  options.max_steps = 20'000;
  const Result<TdControlResult> result = RunQLearning(scorer, options);
  ASSERT_TRUE(result.ok());
  EXPECT_FALSE(result->solved);
  EXPECT_EQ(result->steps_to_solve, -1);
  EXPECT_EQ(result->env_steps, 20'000);
  EXPECT_EQ(result->checks, 4);
  EXPECT_GT(result->best_gap, kSolvedGap);
  EXPECT_LE(result->best_gap, result->final_score.gap);
}

TEST(TdControlTest, TheSameSeedGivesTheSameRun) {
  const ExactScorer scorer(Classic());
  TdControlOptions options;
  options.max_steps = 30'000;
  options.stop_when_solved = false;
  const Result<TdControlResult> a = RunSarsa(scorer, options);
  const Result<TdControlResult> b = RunSarsa(scorer, options);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->q, b->q);
  options.seed = 2;
  EXPECT_NE(RunSarsa(scorer, options)->q, a->q);
}

TEST(TdControlTest, OptionsRejectBadValuesNamingThem) {
  TdControlOptions options;
  options.alpha.initial = 1.5;
  EXPECT_NE(options.Validate().message().find("alpha: required a number in [0, 1], got 1.5"),
            std::string::npos)
      << options.Validate().message();
  options = {};
  options.epsilon = {Schedule::Kind::kLinear, 1.0, -0.1, 1.0};
  EXPECT_NE(options.Validate().message().find("epsilon"), std::string::npos);
  options = {};
  options.check_interval = 0;
  EXPECT_FALSE(options.Validate().ok());
  TdEvaluationOptions td;
  td.gamma = 1.01;
  EXPECT_NE(td.Validate().message().find("gamma"), std::string::npos);
  DirectEvaluationOptions de;
  de.episodes = 0;
  EXPECT_NE(de.Validate().message().find("episodes: required at least 1, got 0"),
            std::string::npos);
}

}  // namespace
}  // namespace taxirl
