// Value iteration, policy iteration (both evaluations) and modified policy iteration agree
// with each other and with the Bellman equation on every variant of the game.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "common/base/random.h"
#include "learner/tabular/bellman_model.h"
#include "learner/tabular/modified_policy_iteration.h"
#include "learner/tabular/policy_evaluation.h"
#include "learner/tabular/policy_iteration.h"
#include "learner/tabular/value_iteration.h"

namespace taxirl {
namespace {

struct Variant {
  std::string name;
  GameConfig config;
  double gamma;
};

std::vector<Variant> Variants() {
  GameConfig classic;
  classic.game = Game::kClassic;
  GameConfig three;
  GameConfig rainy_classic = classic;
  rainy_classic.move_success_probability = 0.8;
  GameConfig rainy_three = three;
  rainy_three.move_success_probability = 0.7;
  GameConfig other_rewards = three;
  other_rewards.rewards = {-0.5, 50.0, -3.0};
  GameConfig other_rewards_rainy = classic;
  other_rewards_rainy.rewards = {-2.0, 10.0, -20.0};
  other_rewards_rainy.move_success_probability = 0.9;
  return {{"classic", classic, 0.99},
          {"three", three, 0.99},
          {"rainy classic", rainy_classic, 0.99},
          {"rainy three", rainy_three, 0.99},
          {"three, rewards -0.5/+50/-3", other_rewards, 0.99},
          {"rainy classic, rewards -2/+10/-20", other_rewards_rainy, 0.9},
          {"classic, undiscounted", classic, 1.0},
          {"rainy three, undiscounted", rainy_three, 1.0}};
}

// With a stopping change of tol, |V - V*| <= tol * gamma / (1 - gamma) (VI); for gamma = 1 the
// solvers are compared at a fixed absolute tolerance.
double ValueBound(double tolerance, double gamma) {
  return gamma < 1.0 ? 2.0 * tolerance * gamma / (1.0 - gamma) + 1e-11 : 1e-6;
}

double MaxDifference(const std::vector<double>& a, const std::vector<double>& b) {
  double d = 0.0;
  for (size_t i = 0; i < a.size(); ++i) d = std::max(d, std::abs(a[i] - b[i]));
  return d;
}

TEST(ModelBasedSolversTest, ValueAndPolicyIterationAgreeOnEveryVariant) {
  for (const Variant& v : Variants()) {
    SCOPED_TRACE(v.name);
    const BellmanModel model = BellmanModel::Build(TabularModel::Build(v.config));
    ValueIterationOptions vi_options;
    vi_options.gamma = v.gamma;
    const Result<ValueIterationResult> vi = RunValueIteration(model, vi_options);
    ASSERT_TRUE(vi.ok()) << vi.status().ToString();
    EXPECT_LT(vi->bellman_residual, vi_options.tolerance);
    // The solver's fused extraction gives what the plain functions give.
    EXPECT_EQ(vi->policy, ExtractPolicy(model, v.gamma, vi->values));
    // The fused sweep and the plain BellmanResidual sum in different orders (and -march=native
    // may contract them into FMAs on one CPU and not another), so they agree to rounding, not
    // to the bit: 1e-12 is ~100 ulps of the largest |V| (~100) these games reach.
    EXPECT_NEAR(vi->bellman_residual, BellmanResidual(model, v.gamma, vi->values), 1e-12);

    for (PolicyEvaluationMethod method :
         {PolicyEvaluationMethod::kExact, PolicyEvaluationMethod::kIterative}) {
      PolicyIterationOptions pi_options;
      pi_options.gamma = v.gamma;
      pi_options.evaluation = method;
      const Result<PolicyIterationResult> pi = RunPolicyIteration(model, pi_options);
      ASSERT_TRUE(pi.ok()) << pi.status().ToString();
      EXPECT_EQ(pi->policy, vi->policy);
      EXPECT_LT(MaxDifference(pi->values, vi->values), ValueBound(vi_options.tolerance, v.gamma));
      EXPECT_LT(pi->bellman_residual, 1e-8);
      // Undiscounted, the start (the shortest way to an end) can already be optimal.
      if (v.gamma < 1.0) {
        EXPECT_GT(pi->iterations, 1);
      }
    }

    ModifiedPolicyIterationOptions mpi_options;
    mpi_options.gamma = v.gamma;
    const Result<ModifiedPolicyIterationResult> mpi =
        RunModifiedPolicyIteration(model, mpi_options);
    ASSERT_TRUE(mpi.ok()) << mpi.status().ToString();
    EXPECT_EQ(mpi->policy, vi->policy);
    EXPECT_LT(mpi->bellman_residual, mpi_options.tolerance);
    EXPECT_LT(MaxDifference(mpi->values, vi->values), ValueBound(vi_options.tolerance, v.gamma));
  }
}

// The naive reference: V* satisfies V(s) = max_a sum_s' T [R + gamma V(s')], computed here
// straight from the TabularModel's outcome lists, not from the Bellman arrays.
TEST(ModelBasedSolversTest, ValueIterationSatisfiesTheBellmanEquationOnTheRawModel) {
  for (const Variant& v : Variants()) {
    SCOPED_TRACE(v.name);
    const TabularModel raw = TabularModel::Build(v.config);
    ValueIterationOptions options;
    options.gamma = v.gamma;
    const Result<ValueIterationResult> vi = RunValueIteration(BellmanModel::Build(raw), options);
    ASSERT_TRUE(vi.ok());
    double residual = 0.0;
    for (int s = 0; s < raw.num_states; ++s) {
      double best = -1e300;
      int best_action = -1;
      for (int a = 0; a < kNumActions; ++a) {
        double q = 0.0;
        for (int i = raw.begin(s, a); i < raw.end(s, a); ++i) {
          q += raw.probability[i] *
               (raw.reward[i] + (raw.terminal[i] ? 0.0 : v.gamma * vi->values[raw.next_state[i]]));
        }
        if (q > best + 1e-9 * std::max(1.0, std::abs(best))) {
          best = q;
          best_action = a;
        }
      }
      residual = std::max(residual, std::abs(best - vi->values[s]));
      EXPECT_EQ(vi->policy[s], best_action) << "state " << s;
    }
    EXPECT_LT(residual, options.tolerance);
  }
}

TEST(ModelBasedSolversTest, ClassicDryValueIterationConvergesExactlyIn19Sweeps) {
  GameConfig classic;
  classic.game = Game::kClassic;
  const Result<ValueIterationResult> vi =
      RunValueIteration(BellmanModel::Build(TabularModel::Build(classic)), {});
  ASSERT_TRUE(vi.ok());
  // Deterministic moves: after as many sweeps as the longest optimal episode, V is exact.
  EXPECT_EQ(vi->iterations, 19);
  EXPECT_EQ(vi->bellman_residual, 0.0);
}

// Deterministic exact evaluation solves component by component (dense blocks, or one sparse
// LU when a component is large); both must match sweeps and the stochastic sparse LU. Random
// moves on rainy roads give large components, the patterned policy small ones.
TEST(ModelBasedSolversTest, ExactAndIterativeEvaluationAgree) {
  GameConfig config;
  config.move_success_probability = 0.8;
  const BellmanModel model = BellmanModel::Build(TabularModel::Build(config));
  std::vector<int> patterned(model.num_states);
  std::vector<int> random_moves(model.num_states);
  Rng rng(5);
  for (int s = 0; s < model.num_states; ++s) {
    patterned[s] = (s * 7) % kNumActions;
    random_moves[s] = static_cast<int>(rng.UniformInt(4));
  }
  for (const std::vector<int>& policy : {patterned, random_moves}) {
    const Result<std::vector<double>> exact =
        EvaluateDeterministicPolicyExactly(model, policy, 0.95);
    ASSERT_TRUE(exact.ok());
    std::vector<double> iterative(model.num_states, 0.0);
    double change = 0.0;
    EvaluateDeterministicPolicyIteratively(model, policy, 0.95, 1e-12, 100000, &iterative, &change);
    EXPECT_LT(MaxDifference(*exact, iterative), 1e-9);
    const Result<std::vector<double>> stochastic =
        EvaluatePolicyExactly(model, PolicyProbabilities(policy), 0.95);
    ASSERT_TRUE(stochastic.ok());
    EXPECT_LT(MaxDifference(*exact, *stochastic), 1e-9);
  }
}

TEST(ModelBasedSolversTest, UndiscountedEvaluationOfANonTerminatingPolicyFails) {
  GameConfig classic;
  classic.game = Game::kClassic;
  const TabularModel raw = TabularModel::Build(classic);
  const BellmanModel model = BellmanModel::Build(raw);
  const std::vector<int> always_pickup(model.num_states, kPickup);
  EXPECT_FALSE(EvaluateDeterministicPolicyExactly(model, always_pickup, 1.0).ok());
  const Status check = CheckPolicyTerminates(raw, PolicyProbabilities(always_pickup));
  EXPECT_FALSE(check.ok());
  EXPECT_NE(check.message().find("never ends"), std::string::npos) << check.message();
  // The uniform random policy ends every episode with probability 1.
  EXPECT_TRUE(CheckPolicyTerminates(
                  raw, std::vector<double>(model.num_states * kNumActions, 1.0 / kNumActions))
                  .ok());
}

TEST(ModelBasedSolversTest, UndiscountedValueIterationFailsWhenValuesDiverge) {
  GameConfig classic;
  classic.game = Game::kClassic;
  classic.rewards.step = 1.0;  // wandering forever pays: no finite V*
  ValueIterationOptions options;
  options.gamma = 1.0;
  options.max_iterations = 2000;
  const Result<ValueIterationResult> vi =
      RunValueIteration(BellmanModel::Build(TabularModel::Build(classic)), options);
  ASSERT_FALSE(vi.ok());
  EXPECT_NE(vi.status().message().find("gamma = 1"), std::string::npos);
}

TEST(ModelBasedSolversTest, OptionsRejectBadValuesNamingThem) {
  ValueIterationOptions vi;
  vi.gamma = 1.5;
  EXPECT_NE(vi.Validate().message().find("gamma: required a number in (0, 1], got 1.5"),
            std::string::npos)
      << vi.Validate().message();
  vi.gamma = 0.99;
  vi.tolerance = -1.0;
  EXPECT_NE(vi.Validate().message().find("tolerance"), std::string::npos);
  PolicyIterationOptions pi;
  pi.gamma = 0.0;
  EXPECT_FALSE(pi.Validate().ok());
  ModifiedPolicyIterationOptions mpi;
  mpi.evaluation_sweeps = -1;
  EXPECT_NE(mpi.Validate().message().find("evaluation sweeps"), std::string::npos);
}

TEST(ModelBasedSolversTest, EveryGatherKernelGivesTheSameValueIteration) {
  ASSERT_TRUE(GatherKernelAvailable(PreferredGatherKernel()));
  for (const Variant& v : Variants()) {
    SCOPED_TRACE(v.name);
    const BellmanModel model = BellmanModel::Build(TabularModel::Build(v.config));
    ValueIterationOptions scalar_options;
    scalar_options.gamma = v.gamma;
    scalar_options.gather = GatherKernel::kScalar;
    const Result<ValueIterationResult> scalar = RunValueIteration(model, scalar_options);
    ASSERT_TRUE(scalar.ok()) << scalar.status().ToString();
    ValueIterationOptions vector_options = scalar_options;
    vector_options.gather = GatherKernel::kAvx512;
    if (!GatherKernelAvailable(GatherKernel::kAvx512)) {
      EXPECT_FALSE(vector_options.Validate().ok()) << "a build without AVX-512 refuses it";
      continue;
    }
    const Result<ValueIterationResult> vectorised = RunValueIteration(model, vector_options);
    ASSERT_TRUE(vectorised.ok()) << vectorised.status().ToString();
    EXPECT_EQ(vectorised->policy, scalar->policy);
    // Two code paths, compared to rounding as any two are: 1e-12 is ~100 ulps of |V| <= ~100.
    EXPECT_LT(MaxDifference(vectorised->values, scalar->values), 1e-12);
  }
}

}  // namespace
}  // namespace taxirl
