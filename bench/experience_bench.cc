// The parts of one experience push, measured alone: the inputs of the scaling model
// (bench/scaling_model.py --set) for IMPALA's experience push beside the gradient push's.
//
//   BM_Collect:        a worker's acting, ExperienceActor::Collect of one batch (16
//                      environments x 20 steps, the defaults): the model's c;
//   BM_Encode:         the worker's codec, EncodeExperience and the envelope: part of o;
//   BM_DecodeAndCheck: the learner's codec, the envelope and DecodeExperience's check of
//                      every step against the game's model;
//   BM_LearnerUpdate:  the learner's update of the batch, ImpalaLearner's gradient, the clip
//                      and the RMSProp step (Trainer::ApplyExperience without the locks).
// The learner's demand per push S is the last two plus its transport work.
// Arguments: the network (0: the default, 1: the heavy onehot 128x128).

#include <benchmark/benchmark.h>

#include <string>

#include "common/net/optimizer.h"
#include "common/training/train_options.h"
#include "common/wire/experience_codec.h"
#include "common/wire/wire_codec.h"
#include "learner/experience/impala.h"
#include "worker/rules/experience_actor.h"

namespace taxirl {
namespace {

TrainOptions Options(int64_t network) {
  TrainOptions options;
  options.algorithm = Algorithm::kImpala;
  options.game.game = Game::kClassic;
  if (network == 1) {
    options.encoding = Encoding::kOneHot;
    options.hidden = {128, 128};
  }
  return options;
}

// An actor that has collected a first batch with the initial weights.
struct Acting {
  explicit Acting(const TrainOptions& options) : actor(options, 3) {
    ActorCriticNet net(options.network_shape(), 1);
    net.Initialize(1);
    *actor.weights_buffer() = net.parameters();
    actor.Collect(&batch);
  }
  ExperienceActor actor;
  ExperienceBatch batch;
};

std::string Frame(const ExperienceBatch& batch) {
  wire::Envelope envelope;
  EncodeExperience(batch, envelope.mutable_experience_push());
  envelope.mutable_experience_push()->set_worker_id("worker-0");
  return EncodeEnvelope(&envelope);
}

// The batch's env steps (the CPU time per step is the time over them) and the network.
void Label(benchmark::State& state, const TrainOptions& options, int64_t steps) {
  state.counters["env_steps"] = static_cast<double>(steps);
  state.SetLabel(options.network_shape().Describe());
}

void BM_Collect(benchmark::State& state) {
  const TrainOptions options = Options(state.range(0));
  Acting acting(options);
  for (auto _ : state) {
    acting.actor.Collect(&acting.batch);
    benchmark::DoNotOptimize(acting.batch.actions.data());
  }
  Label(state, options, acting.batch.env_steps());
}
BENCHMARK(BM_Collect)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

void BM_Encode(benchmark::State& state) {
  const TrainOptions options = Options(state.range(0));
  Acting acting(options);
  wire::Envelope envelope;
  std::string frame;
  for (auto _ : state) {
    envelope.Clear();
    EncodeExperience(acting.batch, envelope.mutable_experience_push());
    EncodeEnvelope(&envelope, &frame);
    benchmark::DoNotOptimize(frame.data());
  }
  state.counters["frame_bytes"] = static_cast<double>(frame.size());
  Label(state, options, acting.batch.env_steps());
}
BENCHMARK(BM_Encode)->Arg(0)->Unit(benchmark::kMicrosecond);

void BM_DecodeAndCheck(benchmark::State& state) {
  const TrainOptions options = Options(state.range(0));
  Acting acting(options);
  const std::string frame = Frame(acting.batch);
  wire::Envelope envelope;
  ExperienceBatch decoded;
  for (auto _ : state) {
    if (!DecodeEnvelope(frame, &envelope).ok() ||
        !DecodeExperience(envelope.experience_push(), options, &decoded).ok()) {
      state.SkipWithError("a real batch was refused");
      break;
    }
    benchmark::DoNotOptimize(decoded.states.data());
  }
  Label(state, options, acting.batch.env_steps());
}
BENCHMARK(BM_DecodeAndCheck)->Arg(0)->Unit(benchmark::kMicrosecond);

void BM_LearnerUpdate(benchmark::State& state) {
  const TrainOptions options = Options(state.range(0));
  Acting acting(options);
  ActorCriticNet net(options.network_shape(), 1);
  net.Initialize(1);
  Eigen::VectorXf weights = net.parameters();
  Optimizer optimizer(options.optimizer_options(), net.num_parameters());
  ImpalaLearner learner(options);
  RolloutGradient update;
  for (auto _ : state) {
    learner.ComputeGradient(std::span<const float>(weights.data(), weights.size()), acting.batch,
                            &update);
    ClipGlobalNorm(&update.gradient, options.grad_clip);
    optimizer.Step(1e-7f, update.gradient, &weights);
    benchmark::DoNotOptimize(weights.data());
  }
  Label(state, options, acting.batch.env_steps());
}
BENCHMARK(BM_LearnerUpdate)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace taxirl

BENCHMARK_MAIN();
