// What the learner's push checks (learner/service/push_admission.h) cost per push, next to what a
// push costs anyway (decoding it): the counters, the norm and outlier rule, and the
// policy head's structure, on a real a3c push of the default network
// (16 rollouts summed) and of a wide one.
#include <benchmark/benchmark.h>

#include <span>

#include "common/wire/wire_codec.h"
#include "learner/service/push_admission.h"
#include "worker/rules/learning_rules.h"

namespace taxirl {
namespace {

struct Push {
  TrainOptions options;
  Eigen::VectorXf gradient;
  wire::GradientPush wire;
};

// hidden = 0: the default network (one layer of 256), else two layers of that width.
Push MakePush(int hidden) {
  Push push;
  if (hidden > 0) push.options.hidden = {hidden, hidden};
  std::unique_ptr<LearningRule> rule = MakeLearningRule(push.options, push.options.seed);
  ActorCriticNet net(push.options.network_shape(), 1);
  net.Initialize(1);
  *rule->weights_buffer() = net.parameters();
  RolloutGradient sum;
  rule->ComputePush(&sum);
  push.gradient = sum.gradient;
  EncodeGradient(push.options.network_shape(), push.gradient, GradientEncoding::kDense, &push.wire);
  return push;
}

void BM_DecodeGradient(benchmark::State& state) {
  const Push push = MakePush(static_cast<int>(state.range(0)));
  Eigen::VectorXf gradient;
  for (auto _ : state) {
    benchmark::DoNotOptimize(DecodeGradient(push.options.network_shape(), push.wire, &gradient));
  }
  state.counters["parameters"] = static_cast<double>(push.gradient.size());
}
BENCHMARK(BM_DecodeGradient)->Arg(0)->Arg(512);

void BM_CheckGradient(benchmark::State& state) {
  const Push push = MakePush(static_cast<int>(state.range(0)));
  PushAdmission admission(PushLimits::For(push.options, push.options.rollouts_per_push), {},
                          push.options.network_shape());
  const std::span<const float> values(push.gradient.data(), push.gradient.size());
  for (auto _ : state) {
    double norm = 0.0;
    benchmark::DoNotOptimize(admission.CheckGradient(values, &norm));
    benchmark::DoNotOptimize(norm);
  }
}
BENCHMARK(BM_CheckGradient)->Arg(0)->Arg(512);

void BM_CheckPolicyHead(benchmark::State& state) {
  const Push push = MakePush(static_cast<int>(state.range(0)));
  PushAdmission admission(PushLimits::For(push.options, push.options.rollouts_per_push), {},
                          push.options.network_shape());
  const std::span<const float> values(push.gradient.data(), push.gradient.size());
  const double norm = StableNorm(values);
  for (auto _ : state) {
    const Status status = admission.CheckPolicyHead(values, norm);
    if (!status.ok()) return state.SkipWithError(status.message().c_str());
    benchmark::DoNotOptimize(status);
  }
}
BENCHMARK(BM_CheckPolicyHead)->Arg(0)->Arg(512);

}  // namespace
}  // namespace taxirl

BENCHMARK_MAIN();
