// Tabular solvers: value iteration against a bare loop over the same arrays,
// policy iteration, Q-learning until solved (exact checks included), and exact scoring.
// Numbers and the command that made them: bench/RESULTS.md, "Tabular solvers".
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "learner/tabular/bellman_model.h"
#include "learner/tabular/exact_score.h"
#include "learner/tabular/policy_iteration.h"
#include "learner/tabular/td_control.h"
#include "learner/tabular/value_iteration.h"

namespace taxirl {
namespace {

GameConfig Game(int64_t index) {
  GameConfig config;
  config.game = index == 0 ? Game::kClassic : Game::kThreePassengers;
  return config;
}

// Transition updates (one outcome's term of one backup) per sweep over the model.
double UpdatesPerSweep(const TabularModel& model) { return model.num_outcomes(); }

// Value iteration as `taxi solve` runs it: gamma 0.99, tolerance 1e-10, from V = 0, the
// greedy policy and the residual included; the kernel this CPU prefers.
void BM_ValueIteration(benchmark::State& state) {
  const TabularModel model = TabularModel::Build(Game(state.range(0)));
  const BellmanModel bellman = BellmanModel::Build(model);
  int iterations = 0;
  state.SetLabel(std::string(GatherKernelName(PreferredGatherKernel())));
  for (auto _ : state) {
    Result<ValueIterationResult> result = RunValueIteration(bellman, {});
    iterations = result->iterations;
    benchmark::DoNotOptimize(result->values.data());
  }
  state.counters["sweeps"] = iterations;
  state.counters["time_per_update"] = benchmark::Counter(
      iterations * UpdatesPerSweep(model),
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_ValueIteration)->Arg(0)->Arg(1)->ArgName("three")->Unit(benchmark::kMicrosecond);

// The same with each gather kernel forced (range(1): 0 scalar, 1 AVX-512), to see which one
// this CPU runs faster; PreferredGatherKernel() should name the winner.
void BM_ValueIterationKernel(benchmark::State& state) {
  const TabularModel model = TabularModel::Build(Game(state.range(0)));
  const BellmanModel bellman = BellmanModel::Build(model);
  ValueIterationOptions options;
  options.gather = state.range(1) == 0 ? GatherKernel::kScalar : GatherKernel::kAvx512;
  if (!GatherKernelAvailable(options.gather)) {
    state.SkipWithError("this build has no AVX-512 kernel");
    return;
  }
  state.SetLabel(std::string(GatherKernelName(options.gather)));
  for (auto _ : state) {
    Result<ValueIterationResult> result = RunValueIteration(bellman, options);
    benchmark::DoNotOptimize(result->values.data());
  }
}
BENCHMARK(BM_ValueIterationKernel)
    ->ArgsProduct({{0, 1}, {0, 1}})
    ->ArgNames({"three", "avx512"})
    ->Unit(benchmark::kMicrosecond);

// The floor: the same Jacobi sweeps over the raw TabularModel arrays (probability, reward,
// terminal, next state per outcome), the same number of them, nothing else.
void BM_BareLoopSameSweeps(benchmark::State& state) {
  const TabularModel model = TabularModel::Build(Game(state.range(0)));
  const Result<ValueIterationResult> reference = RunValueIteration(BellmanModel::Build(model), {});
  const int sweeps = reference->iterations;
  const int n = model.num_states;
  std::vector<double> v(n), next(n);
  for (auto _ : state) {
    std::fill(v.begin(), v.end(), 0.0);
    for (int k = 0; k < sweeps; ++k) {
      for (int s = 0; s < n; ++s) {
        double best = -std::numeric_limits<double>::infinity();
        for (int sa = s * kNumActions; sa < (s + 1) * kNumActions; ++sa) {
          double q = 0.0;
          for (int i = model.first_outcome[sa]; i < model.first_outcome[sa + 1]; ++i) {
            q += model.probability[i] *
                 (model.reward[i] + (model.terminal[i] ? 0.0 : 0.99 * v[model.next_state[i]]));
          }
          best = std::max(best, q);
        }
        next[s] = best;
      }
      v.swap(next);
    }
    benchmark::DoNotOptimize(v.data());
  }
  state.counters["sweeps"] = sweeps;
  state.counters["time_per_update"] = benchmark::Counter(
      sweeps * UpdatesPerSweep(model),
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_BareLoopSameSweeps)->Arg(0)->Arg(1)->ArgName("three")->Unit(benchmark::kMicrosecond);

void BM_PolicyIteration(benchmark::State& state) {
  const BellmanModel bellman = BellmanModel::Build(TabularModel::Build(Game(state.range(0))));
  PolicyIterationOptions options;
  options.evaluation =
      state.range(1) == 0 ? PolicyEvaluationMethod::kExact : PolicyEvaluationMethod::kIterative;
  int iterations = 0;
  for (auto _ : state) {
    Result<PolicyIterationResult> result = RunPolicyIteration(bellman, options);
    iterations = result->iterations;
    benchmark::DoNotOptimize(result->values.data());
  }
  state.counters["iterations"] = iterations;
}
BENCHMARK(BM_PolicyIteration)
    ->ArgsProduct({{0, 1}, {0, 1}})
    ->ArgNames({"three", "iterative"})
    ->Unit(benchmark::kMicrosecond);

// Q-learning until the greedy policy is solved on classic: alpha 0.1, gamma 0.99, epsilon
// 0.1, the greedy policy scored exactly every 5,000 steps (the scorer is built once, outside).
void BM_QLearningUntilSolved(benchmark::State& state) {
  const ExactScorer scorer(Game(0));
  TdControlOptions options;
  options.seed = static_cast<uint64_t>(state.range(0));
  int64_t steps = 0;
  int64_t checks = 0;
  bool solved = false;
  for (auto _ : state) {
    Result<TdControlResult> result = RunQLearning(scorer, options);
    steps = result->steps_to_solve;
    checks = result->checks;
    solved = result->solved;
  }
  state.counters["steps"] = static_cast<double>(steps);
  state.counters["checks"] = static_cast<double>(checks);
  state.counters["solved"] = solved;
  state.counters["time_per_step"] =
      benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsIterationInvariantRate |
                                                         benchmark::Counter::kInvert);
}
BENCHMARK(BM_QLearningUntilSolved)
    ->DenseRange(1, 3)
    ->ArgName("seed")
    ->Unit(benchmark::kMillisecond);

// One exact scoring, as the learners call it while they train: a deterministic policy that
// is partly wrong (every third state spoiled), and the uniform stochastic policy.
void BM_ScoreDeterministic(benchmark::State& state) {
  const ExactScorer scorer(Game(state.range(0)));
  const Result<ValueIterationResult> vi =
      RunValueIteration(BellmanModel::Build(scorer.model()), {});
  std::vector<int> policy = vi->policy;
  for (size_t s = 0; s < policy.size(); s += 3) policy[s] = static_cast<int>(s % kNumActions);
  for (auto _ : state) benchmark::DoNotOptimize(scorer.ScoreDeterministic(policy));
}
BENCHMARK(BM_ScoreDeterministic)->Arg(0)->Arg(1)->ArgName("three")->Unit(benchmark::kMicrosecond);

void BM_ScoreStochastic(benchmark::State& state) {
  const ExactScorer scorer(Game(state.range(0)));
  const std::vector<double> uniform(scorer.model().num_states * kNumActions, 1.0 / kNumActions);
  for (auto _ : state) benchmark::DoNotOptimize(scorer.ScoreStochastic(uniform));
}
BENCHMARK(BM_ScoreStochastic)->Arg(0)->Arg(1)->ArgName("three")->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace taxirl

BENCHMARK_MAIN();
