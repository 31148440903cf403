// Learner throughput against the bare transport, and gradient sizes on the wire.
//
//   BM_BareZmqRoundTrip/E:   a raw ZeroMQ DEALER -> ROUTER echo of one frame the size of
//                            a gradient push of the default network, between two processes;
//   BM_LearnerPushesApplied/E: a real LearnerService (taxi-learner's code, default options:
//                            three passengers, the default network) in another
//                            process; this process pushes dense gradients of that size and
//                            waits for each Ack, which carries the fresh weights back;
//   E = 0: ipc://, 1: tcp://127.0.0.1. Items per second = round trips (pushes applied) per
//   second; the target is learner >= 80% of the bare rate.
//   BM_GradientBytes/encoding/sparse: bytes of one serialized GradientPush of a real rollout
//                            (20 steps of the n-step actor-critic), one-hot and features
//                            input, dense and sparse first layer.

#include <benchmark/benchmark.h>
#include <signal.h>
#include <spdlog/spdlog.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <string>
#include <zmq.hpp>

#include "common/training/train_options.h"
#include "common/wire/transport.h"
#include "common/wire/wire_codec.h"
#include "learner/service/learner_service.h"
#include "worker/rules/actor_critic.h"

namespace taxirl {
namespace {

std::string Endpoint(int kind, const std::string& name) {
  return kind == 0 ? "ipc:///tmp/taxirl-bench-" + name + "-" + std::to_string(getpid())
                   : std::string("tcp://127.0.0.1:*");
}

// The frame size of a dense push of the default network (what the learner receives).
size_t DefaultPushBytes() {
  TrainOptions options;
  wire::Envelope envelope;
  wire::GradientPush* push = envelope.mutable_gradient_push();
  push->set_worker_id("bench");
  push->set_want_weights(true);
  EncodeGradient(options.network_shape(),
                 Eigen::VectorXf::Constant(options.network_shape().num_parameters(), 1e-4f),
                 GradientEncoding::kDense, push);
  return EncodeEnvelope(&envelope).size();
}

// Forks a child that runs `serve` and dies with the parent; returns its pid.
template <typename Serve>
pid_t Fork(Serve serve) {
  const pid_t pid = fork();
  if (pid == 0) {
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    serve();
    _exit(0);
  }
  return pid;
}

// The child tells the parent its endpoint through a pipe (port 0 is read back).
std::string ReadEndpoint(int fd) {
  std::string endpoint;
  char c;
  while (read(fd, &c, 1) == 1 && c != '\n') endpoint += c;
  close(fd);
  return endpoint;
}

void BM_BareZmqRoundTrip(benchmark::State& state) {
  const size_t bytes = DefaultPushBytes();
  int pipe_fds[2];
  if (pipe(pipe_fds) != 0) std::abort();
  const std::string bind = Endpoint(static_cast<int>(state.range(0)), "bare");
  const pid_t child = Fork([&] {
    zmq::context_t context;
    zmq::socket_t router(context, zmq::socket_type::router);
    router.bind(bind);
    const std::string endpoint = router.get(zmq::sockopt::last_endpoint) + "\n";
    if (write(pipe_fds[1], endpoint.data(), endpoint.size()) < 0) _exit(1);
    while (true) {
      zmq::message_t identity, payload;
      if (!router.recv(identity) || !router.recv(payload)) break;
      if (payload.size() == 0) break;  // the parent is done
      router.send(identity, zmq::send_flags::sndmore);
      router.send(payload, zmq::send_flags::none);
    }
  });
  close(pipe_fds[1]);
  const std::string endpoint = ReadEndpoint(pipe_fds[0]);
  zmq::context_t context;
  zmq::socket_t dealer(context, zmq::socket_type::dealer);
  dealer.set(zmq::sockopt::linger, 1000);
  dealer.connect(endpoint);
  const std::string payload(bytes, 'g');
  for (auto _ : state) {
    dealer.send(zmq::buffer(payload), zmq::send_flags::none);
    zmq::message_t reply;
    if (!dealer.recv(reply)) state.SkipWithError("no reply");
  }
  dealer.send(zmq::str_buffer(""), zmq::send_flags::none);
  waitpid(child, nullptr, 0);
  state.SetItemsProcessed(state.iterations());
  state.counters["frame_bytes"] = static_cast<double>(bytes);
}
BENCHMARK(BM_BareZmqRoundTrip)->Arg(0)->Arg(1)->UseRealTime()->MinTime(2.0);

std::atomic<bool> learner_stop{false};
void StopLearner(int) { learner_stop.store(true); }

void BM_LearnerPushesApplied(benchmark::State& state) {
  TrainOptions options;  // the defaults: three passengers, the default network
  options.stop_when_solved = StopWhenSolved::kNo;
  options.max_steps = 0;
  int pipe_fds[2];
  if (pipe(pipe_fds) != 0) std::abort();
  const std::string bind = Endpoint(static_cast<int>(state.range(0)), "learner");
  const pid_t child = Fork([&] {
    signal(SIGTERM, StopLearner);
    spdlog::set_level(spdlog::level::warn);
    LearnerOptions learner;
    learner.bind = bind;
    learner.progress_seconds = 0;
    auto transport = BindZmqServer(bind);
    if (!transport.ok()) _exit(1);
    auto service = LearnerService::Create(options, learner, std::move(*transport));
    if (!service.ok()) _exit(1);
    const std::string endpoint = (*service)->endpoint() + "\n";
    if (write(pipe_fds[1], endpoint.data(), endpoint.size()) < 0) _exit(1);
    (void)(*service)->Run(&learner_stop);
  });
  close(pipe_fds[1]);
  const std::string endpoint = ReadEndpoint(pipe_fds[0]);
  auto client = ConnectZmqClient(endpoint);
  if (!client.ok()) return state.SkipWithError("connect");
  wire::Envelope in, out;
  auto call = [&](wire::Envelope::BodyCase wanted) {
    if (!(*client)->Send(EncodeEnvelope(&out)).ok()) return false;
    while (true) {
      auto frame = (*client)->Receive(std::chrono::seconds(5));
      if (!frame.ok() || !frame->has_value()) return false;
      if (DecodeEnvelope(**frame, &in).ok() && in.body_case() == wanted) return true;
    }
  };
  out.mutable_register_()->set_worker_id("bench");
  if (!call(wire::Envelope::kRegisterReply)) return state.SkipWithError("register");
  const NetworkShape shape = options.network_shape();
  // A real rollout's gradient: the learner refuses made-up ones (learner/service/push_admission.h).
  ActorCritic rule(ActorCriticOptionsFrom(options), shape, options.game, 1);
  ActorCriticNet net(shape, 1);
  net.Initialize(1);
  RolloutGradient rollout;
  rule.ComputeGradient(std::span<const float>(net.parameters().data(), net.num_parameters()),
                       &rollout);
  const Eigen::VectorXf& gradient = rollout.gradient;
  uint64_t version = 0;
  int64_t applied = 0;
  // The gradient is encoded once, as the bare echo builds its payload once: the loop times
  // the learner, not this client's conversion of floats (only the version changes per push).
  out.Clear();
  wire::GradientPush* push = out.mutable_gradient_push();
  push->set_worker_id("bench");
  push->set_want_weights(true);
  EncodeGradient(shape, gradient, GradientEncoding::kDense, push);
  push->mutable_counters()->set_env_steps(20);
  for (auto _ : state) {
    push->set_version(version);
    if (!call(wire::Envelope::kAck)) return state.SkipWithError("no ack");
    version = in.ack().version();
    applied += in.ack().verdict() == wire::Ack::VERDICT_APPLIED;
  }
  kill(child, SIGTERM);
  waitpid(child, nullptr, 0);
  state.SetItemsProcessed(applied);
  state.counters["applied_share"] = static_cast<double>(applied) / state.iterations();
}
BENCHMARK(BM_LearnerPushesApplied)->Arg(0)->Arg(1)->UseRealTime()->MinTime(2.0);

void BM_GradientBytes(benchmark::State& state) {
  TrainOptions options;
  options.encoding = state.range(0) == 0 ? Encoding::kOneHot : Encoding::kFeatures;
  const GradientEncoding encoding =
      state.range(1) == 0 ? GradientEncoding::kDense : GradientEncoding::kSparseWhenSmaller;
  const NetworkShape shape = options.network_shape();
  ActorCritic rule(ActorCriticOptionsFrom(options), shape, options.game, 1);
  ActorCriticNet net(shape, 1);
  net.Initialize(1);
  RolloutGradient rollout;
  rule.ComputeGradient(std::span<const float>(net.parameters().data(), net.num_parameters()),
                       &rollout);
  wire::Envelope envelope;
  size_t bytes = 0;
  for (auto _ : state) {
    EncodeGradient(shape, rollout.gradient, encoding, envelope.mutable_gradient_push());
    bytes = envelope.ByteSizeLong();
    benchmark::DoNotOptimize(bytes);
  }
  state.counters["bytes"] = static_cast<double>(bytes);
  state.counters["dense_bytes"] = static_cast<double>(4 * shape.num_parameters());
  state.SetLabel(std::string(EncodingName(options.encoding)) +
                 (state.range(1) == 0 ? " dense" : " sparse-when-smaller"));
}
BENCHMARK(BM_GradientBytes)->Args({0, 0})->Args({0, 1})->Args({1, 0})->Args({1, 1});

}  // namespace
}  // namespace taxirl

BENCHMARK_MAIN();
