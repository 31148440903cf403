// The actor-critic network and in-process training, measured.
//
//   BM_Update:        forward, loss gradient, backward, clip and RMSProp step for a batch of
//                     20 states, with the FLOP rate of the matrix work against the peak;
//   BM_Forward1:      one state forward (what acting costs per step);
//   BM_PeakGemm:      Eigen's float matrix product on this core: the peak the others are
//                     measured against (the FLOP rate a dense product reaches here);
//   BM_BatchedUpdate: the learner's update of one experience batch of 256 steps (16
//                     segments of 16), IMPALA's and PPO's, with its FLOP rate against
//                     that peak;
//   BM_TrainSolve:    the loop of `taxi train --in-process` with the default TrainOptions
//                     until solved, per algorithm, game and seed: env steps per second and
//                     seconds until solved, exact checks included.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <string>
#include <vector>

#include "common/net/actor_critic_net.h"
#include "common/net/optimizer.h"
#include "common/training/train_options.h"
#include "learner/experience/impala.h"
#include "learner/experience/ppo.h"
#include "learner/training/parameter_server.h"
#include "worker/rules/actor_critic.h"
#include "worker/rules/experience_actor.h"

namespace taxirl {
namespace {

constexpr int kBatch = 20;
constexpr int kGemmSize = 512;

// FLOP per second of one kGemmSize^2 float product, the best of a few timed runs.
double MeasuredPeakFlops() {
  static const double peak = [] {
    const Eigen::MatrixXf a = Eigen::MatrixXf::Random(kGemmSize, kGemmSize);
    const Eigen::MatrixXf b = Eigen::MatrixXf::Random(kGemmSize, kGemmSize);
    Eigen::MatrixXf c(kGemmSize, kGemmSize);
    double best = 0.0;
    for (int run = 0; run < 20; ++run) {
      const auto start = std::chrono::steady_clock::now();
      c.noalias() = a * b;
      benchmark::DoNotOptimize(c.data());
      const double seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      best = std::max(best, 2.0 * kGemmSize * kGemmSize * kGemmSize / seconds);
    }
    return best;
  }();
  return peak;
}

// Body 0: 128x128, the shape the update targets are set for; body 1: TrainOptions' default.
NetworkShape ClassicShape(Encoding encoding, int body = 0) {
  NetworkShape shape;
  shape.game = Game::kClassic;
  shape.encoding = encoding;
  shape.hidden = body == 0 ? std::vector<int>{128, 128} : TrainOptions().hidden;
  return shape;
}

// Multiply-adds of the dense products of one forward + backward over `batch` states: every
// layer but the first costs in*out per state forward and twice that backward (weights and
// inputs); the first layer is a gather and a scatter, counted as its active units * width.
double UpdateFlops(const NetworkShape& shape, int batch) {
  double flops = 0.0;
  for (int layer = 1; layer < shape.num_layers(); ++layer) {
    flops += 3.0 * 2.0 * shape.layer_inputs(layer) * shape.layer_outputs(layer) * batch;
  }
  const int active =
      shape.encoding == Encoding::kOneHot ? 1 : (shape.game == Game::kClassic ? 4 : 5);
  flops += 2.0 * active * shape.hidden[0] * batch;
  return flops;
}

void BM_Update(benchmark::State& state) {
  const NetworkShape shape =
      ClassicShape(static_cast<Encoding>(state.range(0)), static_cast<int>(state.range(1)));
  ActorCriticNet net(shape, kBatch);
  net.Initialize(1);
  Optimizer optimizer(OptimizerOptions{}, net.num_parameters());
  Eigen::VectorXf gradient(net.num_parameters());
  Rng rng(2);
  std::array<int, kBatch> states, actions;
  for (int b = 0; b < kBatch; ++b) {
    states[b] = static_cast<int>(rng.UniformInt(kClassicStates));
    const ActionMask mask = PolicyMask(states[b], Masking::kOn);
    do actions[b] = static_cast<int>(rng.UniformInt(kNumActions));
    while (!mask.allows(actions[b]));
  }
  for (auto _ : state) {
    net.Forward(states);
    for (int b = 0; b < kBatch; ++b) {
      float* g = net.output_gradient(b);
      const float advantage = 0.1f - net.value(b);
      PolicyLossGradient(net.output(b), PolicyMask(states[b], Masking::kOn), actions[b], advantage,
                         0.01f, g);
      g[kValueOutput] = -0.5f * advantage;
    }
    gradient.setZero();
    net.Backward(kBatch, &gradient);
    ClipGlobalNorm(&gradient, 40.0);
    optimizer.Step(1e-7f, gradient, &net.mutable_parameters());
    benchmark::DoNotOptimize(net.mutable_parameters().data());
  }
  const double flops = UpdateFlops(shape, kBatch);
  state.counters["GFLOP/s"] =
      benchmark::Counter(flops, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["peak_share"] = benchmark::Counter(flops / MeasuredPeakFlops(),
                                                    benchmark::Counter::kIsIterationInvariantRate);
  state.SetLabel(shape.Describe());
}
BENCHMARK(BM_Update)
    ->Args({static_cast<int>(Encoding::kOneHot), 0})
    ->Args({static_cast<int>(Encoding::kFeatures), 0})
    ->Args({static_cast<int>(Encoding::kFeatures), 1})
    ->Unit(benchmark::kMicrosecond);

void BM_Forward1(benchmark::State& state) {
  const NetworkShape shape =
      ClassicShape(static_cast<Encoding>(state.range(0)), static_cast<int>(state.range(1)));
  ActorCriticNet net(shape, 1);
  net.Initialize(1);
  int s = 0;
  for (auto _ : state) {
    net.ForwardAt(0, s);
    benchmark::DoNotOptimize(net.output(0)[0]);
    s = (s + 37) % kClassicStates;
  }
  state.SetLabel(shape.Describe());
}
BENCHMARK(BM_Forward1)
    ->Args({static_cast<int>(Encoding::kOneHot), 0})
    ->Args({static_cast<int>(Encoding::kFeatures), 0})
    ->Args({static_cast<int>(Encoding::kFeatures), 1})
    ->Unit(benchmark::kNanosecond);

void BM_PeakGemm(benchmark::State& state) {
  const Eigen::MatrixXf a = Eigen::MatrixXf::Random(kGemmSize, kGemmSize);
  const Eigen::MatrixXf b = Eigen::MatrixXf::Random(kGemmSize, kGemmSize);
  Eigen::MatrixXf c(kGemmSize, kGemmSize);
  for (auto _ : state) {
    c.noalias() = a * b;
    benchmark::DoNotOptimize(c.data());
  }
  state.counters["GFLOP/s"] = benchmark::Counter(2.0 * kGemmSize * kGemmSize * kGemmSize,
                                                 benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_PeakGemm)->Unit(benchmark::kMicrosecond);

// The learner's whole update of one batch an actor collected with the initial weights:
// IMPALA's gradient, clip and RMSProp step; PPO's forward pass for GAE and its 4 epochs of
// 4 minibatch steps (each a gradient, clip and step). Arguments: encoding, body (as
// ClassicShape), algorithm.
void BM_BatchedUpdate(benchmark::State& state) {
  TrainOptions options;
  options.algorithm = static_cast<Algorithm>(state.range(2));
  options.game.game = Game::kClassic;
  options.encoding = static_cast<Encoding>(state.range(0));
  options.hidden = ClassicShape(options.encoding, static_cast<int>(state.range(1))).hidden;
  options.actor_envs = 16;
  options.unroll = 16;
  const NetworkShape shape = options.network_shape();
  ExperienceActor actor(options, 3);
  ActorCriticNet initial(shape, 1);
  initial.Initialize(1);
  *actor.weights_buffer() = initial.parameters();
  ExperienceBatch batch;
  actor.Collect(&batch);
  Eigen::VectorXf weights = initial.parameters();
  Optimizer optimizer(OptimizerOptions{}, initial.num_parameters());
  ImpalaLearner impala(options);
  PpoLearner ppo(options);
  RolloutGradient update;
  const int n = static_cast<int>(batch.env_steps());
  for (auto _ : state) {
    if (options.algorithm == Algorithm::kImpala) {
      impala.ComputeGradient(std::span<const float>(weights.data(), weights.size()), batch,
                             &update);
      ClipGlobalNorm(&update.gradient, 40.0);
      optimizer.Step(1e-7f, update.gradient, &weights);
    } else {
      ppo.Prepare(std::span<const float>(weights.data(), weights.size()), batch, 5);
      for (int step = 0; step < ppo.num_steps(); ++step) {
        ppo.NextStepGradient(weights, &update.gradient);
        ClipGlobalNorm(&update.gradient, 40.0);
        optimizer.Step(1e-7f, update.gradient, &weights);
      }
    }
    benchmark::DoNotOptimize(weights.data());
  }
  // A forward pass is a third of UpdateFlops; PPO's Prepare() is one over the batch.
  const double flops = options.algorithm == Algorithm::kImpala
                           ? UpdateFlops(shape, n)
                           : UpdateFlops(shape, n) * (options.ppo_epochs + 1.0 / 3.0);
  state.counters["steps/s"] = benchmark::Counter(n, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["GFLOP/s"] =
      benchmark::Counter(flops, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["peak_share"] = benchmark::Counter(flops / MeasuredPeakFlops(),
                                                    benchmark::Counter::kIsIterationInvariantRate);
  state.SetLabel(std::string(AlgorithmName(options.algorithm)) + " " + shape.Describe());
}
BENCHMARK(BM_BatchedUpdate)
    ->ArgsProduct({{static_cast<int>(Encoding::kFeatures)},
                   {1},
                   {static_cast<int>(Algorithm::kImpala), static_cast<int>(Algorithm::kPpo)}})
    ->ArgsProduct({{static_cast<int>(Encoding::kOneHot)},
                   {0},
                   {static_cast<int>(Algorithm::kImpala), static_cast<int>(Algorithm::kPpo)}})
    ->Unit(benchmark::kMicrosecond);

// One training run per iteration: copy, compute, apply; an exact check every eval_interval
// updates; stop when solved (or at max_steps). The time is the run's wall time, as the
// `seconds` of `taxi train`.
void BM_TrainSolve(benchmark::State& state) {
  TrainOptions options;
  options.algorithm = static_cast<Algorithm>(state.range(0));
  options.game.game = static_cast<Game>(state.range(1));
  options.seed = static_cast<uint64_t>(state.range(2));
  options.max_steps = 3'000'000;
  double steps = 0, seconds = 0, solved = 0, gap = 0;
  for (auto _ : state) {
    state.PauseTiming();  // the exact scorer's model and Q* are built before the first step
    ParameterServer server(ParameterServerOptions::From(options));
    ActorCritic rule(ActorCriticOptionsFrom(options), options.network_shape(), options.game,
                     options.seed);
    RolloutGradient update;
    state.ResumeTiming();
    const auto start = std::chrono::steady_clock::now();
    PolicyScore score;
    while (true) {
      const int64_t version = server.CopyWeights(rule.weights_buffer());
      rule.ComputeGradient(*rule.weights_buffer(), &update);
      (void)server.Apply(update, version);
      const TrainingCounters counters = server.counters();
      const bool limit = counters.env_steps >= options.max_steps;
      if (counters.updates % options.eval_interval != 0 && !limit) continue;
      score = server.Evaluate();
      if (score.solved || limit) break;
    }
    seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    steps = static_cast<double>(server.counters().env_steps);
    solved = score.solved ? 1 : 0;
    gap = score.gap;
  }
  state.counters["env_steps"] = steps;
  state.counters["steps_per_s"] = steps / seconds;
  state.counters["seconds"] = seconds;
  state.counters["solved"] = solved;
  state.counters["gap"] = gap;
  state.SetLabel(std::string(AlgorithmName(options.algorithm)) + " " +
                 std::string(GameName(options.game.game)) + " seed " +
                 std::to_string(options.seed));
}
BENCHMARK(BM_TrainSolve)
    ->ArgsProduct({{static_cast<int>(Algorithm::kA3c), static_cast<int>(Algorithm::kA2c)},
                   {static_cast<int>(Game::kClassic), static_cast<int>(Game::kThreePassengers)},
                   {1, 2, 3, 4, 5}})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace taxirl

BENCHMARK_MAIN();
