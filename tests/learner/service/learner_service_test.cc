// The learner's logic through the fake transport: registration, weights, accepted, stale,
// wrong-size and non-finite gradients, malformed frames, liveness, a2c's synchronous step
// (its deadline, a worker forgotten mid-step), the batch of pushes that arrived together,
// when weights are sent and the stop. The service is driven one Serve() at a time from the
// test's thread, so nothing here races, and its time is a ManualClock the test advances:
// a deadline or a liveness window passes at the line that says so, never by the machine's
// load. (Loops on the real clock are only a bound on how long a broken service is waited
// for.)

#include "learner/service/learner_service.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <thread>
#include <utility>
#include <vector>

#include "common/wire/wire_codec.h"
#include "learner/service/stats_wire.h"
#include "learner/training/training_report.h"
#include "tests/testing/fake_network.h"
#include "tests/testing/manual_clock.h"
#include "tests/testing/plausible_gradient.h"

namespace taxirl {
namespace {

using std::chrono::milliseconds;
using ::testing::HasSubstr;
using ::testing::Not;
constexpr milliseconds kDeadline{3000};

TrainOptions SmallClassic() {
  TrainOptions options;
  options.game.game = Game::kClassic;
  options.hidden = {16};
  options.eval_interval = 1000;
  options.max_steps = 0;
  options.seed = 5;
  return options;
}

// The learner of an a2c step with this deadline, whose workers stay alive for the whole
// test, however silent.
LearnerOptions WithStepDeadline(milliseconds step_deadline) {
  LearnerOptions learner;
  learner.a2c_step_deadline = step_deadline;
  learner.heartbeat_liveness = 1000;
  return learner;
}

class LearnerServiceTest : public ::testing::Test {
 protected:
  void Start(const TrainOptions& options, LearnerOptions learner = {}) {
    options_ = options;
    learner.bind = "fake://learner";
    learner.clock = &clock_;
    auto service = LearnerService::Create(options, learner, network_.Bind());
    ASSERT_TRUE(service.ok()) << service.status().message();
    service_ = std::move(*service);
  }

  // Serves until `client` has a message other than a heartbeat, or the deadline passes.
  std::optional<wire::Envelope> Next(ClientTransport* client, milliseconds deadline = kDeadline) {
    const auto end = std::chrono::steady_clock::now() + deadline;
    while (std::chrono::steady_clock::now() < end) {
      auto served = service_->Serve(milliseconds(0));
      EXPECT_TRUE(served.ok());
      auto frame = client->Receive(milliseconds(1));
      EXPECT_TRUE(frame.ok());
      if (!frame.ok() || !frame->has_value()) continue;
      wire::Envelope envelope;
      EXPECT_TRUE(DecodeEnvelope(**frame, &envelope).ok());
      if (envelope.has_heartbeat()) continue;
      return envelope;
    }
    return std::nullopt;
  }

  // Serves until the service has published `checks` exact checks (they are scored on a
  // thread of their own, and a due one is handed over between frames), false if the
  // deadline passes first.
  bool ServeUntilChecks(int64_t checks, milliseconds deadline = kDeadline) {
    const auto end = std::chrono::steady_clock::now() + deadline;
    while (service_->stats().evaluations < checks) {
      if (std::chrono::steady_clock::now() >= end) return false;
      EXPECT_TRUE(service_->Serve(milliseconds(1)).ok());
    }
    return true;
  }

  void Send(ClientTransport* client, wire::Envelope envelope) {
    ASSERT_TRUE(client->Send(EncodeEnvelope(&envelope)).ok());
  }

  // Registers `id` and pulls the weights; returns their version.
  uint64_t Register(ClientTransport* client, const std::string& id) {
    wire::Envelope request;
    request.mutable_register_()->set_worker_id(id);
    Send(client, request);
    auto reply = Next(client);
    EXPECT_TRUE(reply && reply->has_register_reply());
    wire::Envelope pull;
    pull.mutable_weights_request()->set_worker_id(id);
    Send(client, pull);
    auto weights = Next(client);
    EXPECT_TRUE(weights && weights->has_weights_reply());
    return weights ? weights->weights_reply().version() : 0;
  }

  // An a2c service with `learner`'s options and workers "a" and "b" registered.
  std::pair<std::unique_ptr<ClientTransport>, std::unique_ptr<ClientTransport>> StartA2cPair(
      const LearnerOptions& learner) {
    TrainOptions options = SmallClassic();
    options.algorithm = Algorithm::kA2c;
    Start(options, learner);
    auto a = network_.Connect();
    auto b = network_.Connect();
    Register(a.get(), "a");
    Register(b.get(), "b");
    return {std::move(a), std::move(b)};
  }

  // A push computed from `version` by a worker that holds the same version.
  wire::Envelope Push(const std::string& id, uint64_t version, const Eigen::VectorXf& gradient,
                      int64_t steps = 20) {
    wire::Envelope envelope;
    wire::GradientPush* push = envelope.mutable_gradient_push();
    push->set_worker_id(id);
    push->set_version(version);
    push->set_held_version(version);
    push->set_want_weights(true);
    EncodeGradient(options_.network_shape(), gradient, GradientEncoding::kDense, push);
    push->mutable_counters()->set_env_steps(steps);
    push->mutable_counters()->set_episodes(1);
    push->mutable_counters()->set_sum_of_returns(-20.0);
    return envelope;
  }

  // Made-up gradients, with a policy head a softmax policy's could have (the learner
  // refuses others: learner/service/push_admission.h).
  Eigen::VectorXf SomeGradient() const {
    return testutil::WithZeroSumPolicyHead(
        options_.network_shape(),
        Eigen::VectorXf::Constant(options_.network_shape().num_parameters(), 0.01f));
  }

  // A gradient of its own for each k, so that order and means show in the weights.
  Eigen::VectorXf GradientNumber(int k) const {
    const int64_t n = options_.network_shape().num_parameters();
    Eigen::VectorXf gradient(n);
    for (int64_t i = 0; i < n; ++i) gradient[i] = 0.01f * static_cast<float>((i * (k + 3)) % 7 - 3);
    return testutil::WithZeroSumPolicyHead(options_.network_shape(), gradient);
  }

  // Serves until `client` has a frame other than a heartbeat; its bytes, undecoded.
  std::optional<std::string> NextFrame(ClientTransport* client) {
    const auto end = std::chrono::steady_clock::now() + kDeadline;
    while (std::chrono::steady_clock::now() < end) {
      EXPECT_TRUE(service_->Serve(milliseconds(0)).ok());
      auto frame = client->Receive(milliseconds(1));
      EXPECT_TRUE(frame.ok());
      if (!frame.ok() || !frame->has_value()) continue;
      wire::Envelope envelope;
      EXPECT_TRUE(DecodeEnvelope(**frame, &envelope).ok());
      if (envelope.has_heartbeat()) continue;
      return std::string((*frame)->view());
    }
    return std::nullopt;
  }

  // The weights a ParameterServer of the same options has after applying `gradients`
  // one by one, each computed from `version`: the reference the service must match.
  Eigen::VectorXf AppliedOneByOne(const std::vector<RolloutGradient>& gradients, int64_t version) {
    ParameterServer reference(ParameterServerOptions::From(options_));
    for (const RolloutGradient& gradient : gradients) {
      EXPECT_TRUE(reference.Apply(gradient, version).accepted());
    }
    Eigen::VectorXf weights;
    reference.CopyWeights(&weights);
    return weights;
  }

  static RolloutGradient Rollout(const Eigen::VectorXf& gradient, int64_t steps = 20) {
    RolloutGradient rollout;
    rollout.gradient = gradient;
    rollout.env_steps = steps;
    rollout.episodes_finished = 1;
    rollout.episode_return_sum = -20.0;
    return rollout;
  }

  // Largest |a - b| relative to max(1, |b|): one rounding path against another.
  static double MaxRelativeDifference(const Eigen::VectorXf& a, const Eigen::VectorXf& b) {
    double worst = 0.0;
    for (int64_t i = 0; i < a.size(); ++i) {
      worst = std::max(
          worst, std::abs(double{a[i]} - double{b[i]}) / std::max(1.0, std::abs(double{b[i]})));
    }
    return worst;
  }

  // Serves one pass with nothing to wait for.
  void ServeOnce() { ASSERT_TRUE(service_->Serve(milliseconds(0)).ok()); }

  // Whether `client` has a frame other than a heartbeat waiting, without serving.
  static bool HasAnswer(ClientTransport* client) {
    while (true) {
      auto frame = client->Receive(milliseconds(0));
      EXPECT_TRUE(frame.ok());
      if (!frame.ok() || !frame->has_value()) return false;
      wire::Envelope envelope;
      if (!DecodeEnvelope(**frame, &envelope).ok() || !envelope.has_heartbeat()) return true;
    }
  }

  void Heartbeat(ClientTransport* client, const std::string& id) {
    wire::Envelope heartbeat;
    heartbeat.mutable_heartbeat()->set_worker_id(id);
    Send(client, heartbeat);
  }

  testutil::ManualClock clock_;
  FakeNetwork network_{&clock_};
  TrainOptions options_;
  std::unique_ptr<LearnerService> service_;
};

TEST_F(LearnerServiceTest, RegisterReplyCarriesGameShapeAndRule) {
  TrainOptions options = SmallClassic();
  options.t_max = 9;
  Start(options);
  auto client = network_.Connect();
  wire::Envelope request;
  request.mutable_register_()->set_worker_id("w1");
  Send(client.get(), request);
  auto reply = Next(client.get());
  ASSERT_TRUE(reply && reply->has_register_reply());
  const wire::RegisterReply& r = reply->register_reply();
  EXPECT_EQ(r.game().game(), shared::GameConfig::GAME_CLASSIC);
  EXPECT_EQ(r.shape().num_parameters(), options.network_shape().num_parameters());
  EXPECT_EQ(r.train_options().t_max(), 9);
  EXPECT_EQ(r.train_options().algorithm(), "a3c");
  EXPECT_EQ(r.heartbeat_interval_ms(), kDefaultHeartbeatInterval.count());
  EXPECT_EQ(service_->stats().workers_alive, 1);
}

TEST_F(LearnerServiceTest, WorkerExpectingAnotherShapeIsRefused) {
  Start(SmallClassic());
  auto client = network_.Connect();
  wire::Envelope request;
  request.mutable_register_()->set_worker_id("w1");
  NetworkShape other = SmallClassic().network_shape();
  other.hidden = {32};
  ShapeToProto(other, request.mutable_register_()->mutable_expected_shape());
  Send(client.get(), request);
  auto reply = Next(client.get());
  ASSERT_TRUE(reply && reply->has_error());
  EXPECT_EQ(reply->error().code(), wire::Error::ERROR_INCOMPATIBLE);
  EXPECT_EQ(service_->stats().workers_alive, 0);
}

TEST_F(LearnerServiceTest, AcceptedGradientIsAppliedAtOnceAndFreshWeightsComeBack) {
  Start(SmallClassic());
  auto client = network_.Connect();
  const uint64_t version = Register(client.get(), "w1");
  EXPECT_EQ(version, 0u);
  Send(client.get(), Push("w1", version, SomeGradient()));
  auto ack = Next(client.get());
  ASSERT_TRUE(ack && ack->has_ack());
  EXPECT_EQ(ack->ack().verdict(), wire::Ack::VERDICT_APPLIED);
  EXPECT_EQ(ack->ack().version(), 1u);
  EXPECT_TRUE(ack->ack().weights_follow());
  auto fresh = Next(client.get());
  ASSERT_TRUE(fresh && fresh->has_weights_reply());
  EXPECT_EQ(fresh->weights_reply().version(), 1u);
  Eigen::VectorXf weights;
  ASSERT_TRUE(
      DecodeWeights(fresh->weights_reply(), options_.network_shape().num_parameters(), &weights)
          .ok());
  Eigen::VectorXf global;
  service_->server().CopyWeights(&global);
  EXPECT_EQ(weights, global);
  const LearnerStats stats = service_->stats();
  EXPECT_EQ(stats.updates, 1);
  EXPECT_EQ(stats.env_steps, 20);
  EXPECT_EQ(stats.episodes, 1);
}

TEST_F(LearnerServiceTest, StaleGradientIsRejectedAndCounted) {
  TrainOptions options = SmallClassic();
  options.max_staleness = 0;
  Start(options);
  auto a = network_.Connect();
  auto b = network_.Connect();
  const uint64_t version_a = Register(a.get(), "a");
  const uint64_t version_b = Register(b.get(), "b");
  Send(a.get(), Push("a", version_a, SomeGradient()));
  ASSERT_EQ(Next(a.get())->ack().verdict(), wire::Ack::VERDICT_APPLIED);
  ASSERT_TRUE(Next(a.get())->has_weights_reply());
  // b computed from version 0; the global model is at 1: one update too old.
  Send(b.get(), Push("b", version_b, SomeGradient()));
  auto ack = Next(b.get());
  ASSERT_TRUE(ack && ack->has_ack());
  EXPECT_EQ(ack->ack().verdict(), wire::Ack::VERDICT_STALE);
  EXPECT_FALSE(ack->ack().reason().empty());
  EXPECT_EQ(ack->ack().version(), 1u);
  EXPECT_TRUE(ack->ack().weights_follow());  // b gets fresh weights to go on with
  auto fresh = Next(b.get());
  ASSERT_TRUE(fresh && fresh->has_weights_reply());
  EXPECT_EQ(fresh->weights_reply().version(), 1u);
  const LearnerStats stats = service_->stats();
  EXPECT_EQ(stats.rejected_stale, 1);
  EXPECT_EQ(stats.version, 1);
}

TEST_F(LearnerServiceTest, WrongSizeGradientIsRejectedAndTheModelUntouched) {
  Start(SmallClassic());
  auto client = network_.Connect();
  Register(client.get(), "w1");
  Eigen::VectorXf before;
  service_->server().CopyWeights(&before);
  wire::Envelope push = Push("w1", 0, SomeGradient());
  push.mutable_gradient_push()->mutable_dense()->Truncate(10);
  Send(client.get(), push);
  auto ack = Next(client.get());
  ASSERT_TRUE(ack && ack->has_ack());
  EXPECT_EQ(ack->ack().verdict(), wire::Ack::VERDICT_INVALID);
  EXPECT_NE(ack->ack().reason().find("got 10"), std::string::npos) << ack->ack().reason();
  Eigen::VectorXf after;
  service_->server().CopyWeights(&after);
  EXPECT_EQ(before, after);
  EXPECT_EQ(service_->stats().rejected_invalid, 1);
  EXPECT_EQ(service_->stats().version, 0);
}

TEST_F(LearnerServiceTest, NonFiniteGradientIsRejectedAndCounted) {
  Start(SmallClassic());
  auto client = network_.Connect();
  Register(client.get(), "w1");
  Eigen::VectorXf gradient = SomeGradient();
  gradient[3] = NAN;
  Send(client.get(), Push("w1", 0, gradient));
  auto ack = Next(client.get());
  ASSERT_TRUE(ack && ack->has_ack());
  EXPECT_EQ(ack->ack().verdict(), wire::Ack::VERDICT_INVALID);
  EXPECT_EQ(service_->stats().rejected_invalid, 1);
  EXPECT_EQ(service_->stats().version, 0);
}

TEST_F(LearnerServiceTest, GradientFromAnUnregisteredPeerIsAnError) {
  Start(SmallClassic());
  auto client = network_.Connect();
  Send(client.get(), Push("ghost", 0, SomeGradient()));
  auto reply = Next(client.get());
  ASSERT_TRUE(reply && reply->has_error());
  EXPECT_EQ(reply->error().code(), wire::Error::ERROR_NOT_REGISTERED);
  EXPECT_EQ(service_->stats().version, 0);
  EXPECT_EQ(service_->stats().malformed_frames, 1);
}

TEST_F(LearnerServiceTest, GarbageEmptyAndOtherProtocolFramesAreAnsweredWithErrors) {
  Start(SmallClassic());
  auto client = network_.Connect();
  ASSERT_TRUE(client->Send(std::string("\xff\x01garbage\x00\x17", 12)).ok());
  auto garbage = Next(client.get());
  ASSERT_TRUE(garbage && garbage->has_error());
  EXPECT_EQ(garbage->error().code(), wire::Error::ERROR_MALFORMED);

  ASSERT_TRUE(client->Send("").ok());
  auto empty = Next(client.get());
  ASSERT_TRUE(empty && empty->has_error());
  EXPECT_EQ(empty->error().code(), wire::Error::ERROR_MALFORMED);

  wire::Envelope future;
  future.mutable_stats_request();
  future.set_protocol_version(kProtocolVersion + 1);
  std::string bytes;
  future.SerializeToString(&bytes);
  ASSERT_TRUE(client->Send(bytes).ok());
  auto version = Next(client.get());
  ASSERT_TRUE(version && version->has_error());
  EXPECT_EQ(version->error().code(), wire::Error::ERROR_PROTOCOL_VERSION);
  EXPECT_EQ(version->error().supported_protocol_version(), kProtocolVersion);

  EXPECT_EQ(service_->stats().malformed_frames, 3);
  // And it still serves.
  wire::Envelope stats;
  stats.mutable_stats_request();
  Send(client.get(), stats);
  auto reply = Next(client.get());
  ASSERT_TRUE(reply && reply->has_stats_reply());
  EXPECT_EQ(StatsFromWire(reply->stats_reply()).malformed_frames, 3);
}

TEST_F(LearnerServiceTest, CorruptedFramesFromTheNetworkNeverBreakTheService) {
  Start(SmallClassic());
  auto client = network_.Connect();
  Register(client.get(), "w1");
  network_.set_faults({.corrupt_probability = 1.0, .seed = 11});
  // Without weights asked for, each push is answered by exactly one frame.
  wire::Envelope push = Push("w1", 0, SomeGradient());
  push.mutable_gradient_push()->set_want_weights(false);
  for (int i = 0; i < 50; ++i) Send(client.get(), push);
  for (int i = 0; i < 200; ++i) ASSERT_TRUE(service_->Serve(milliseconds(0)).ok());
  network_.set_faults({});
  const LearnerStats stats = service_->stats();
  EXPECT_EQ(network_.corrupted_frames(), 100);  // the 50 pushes and the 50 answers
  // Each corrupted push was refused (malformed, invalid, stale) or, with a flipped float
  // bit, applied: every one is accounted for once.
  EXPECT_EQ(stats.malformed_frames + stats.rejected_invalid + stats.updates + stats.rejected_stale,
            50);
  wire::Envelope request;
  request.mutable_stats_request();
  auto other = network_.Connect();
  Send(other.get(), request);
  auto reply = Next(other.get());
  ASSERT_TRUE(reply && reply->has_stats_reply());
}

// The service's counters are published by the serving thread alone: read from other
// threads (the dashboard's) while frames are served, no counter ever steps back, and at the
// end they are what was served.
TEST_F(LearnerServiceTest, CountersReadFromOtherThreadsNeverStepBack) {
  Start(SmallClassic());
  auto client = network_.Connect();
  Register(client.get(), "w1");
  std::atomic<bool> serving{true};
  std::atomic<int64_t> steps_back{0};
  const auto read_while_serving = [&] {
    RunCounts last;
    do {
      const LearnerStats now = service_->stats();
      for (const RunCounter& counter : kRunCounters) {
        steps_back += now.*counter.member < last.*counter.member ? 1 : 0;
      }
      last = now;
    } while (serving.load());
  };
  std::thread first(read_while_serving), second(read_while_serving);
  constexpr int kRounds = 200;
  for (int i = 0; i < kRounds; ++i) {
    EXPECT_TRUE(client->Send(std::string("\xff\x01garbage", 9)).ok());
    wire::Envelope push = Push("w1", static_cast<uint64_t>(i), SomeGradient());
    push.mutable_gradient_push()->set_want_weights(false);
    Send(client.get(), push);
    EXPECT_TRUE(service_->Serve(milliseconds(0)).ok());
  }
  serving = false;
  first.join();
  second.join();
  EXPECT_EQ(steps_back.load(), 0);
  const LearnerStats stats = service_->stats();
  EXPECT_EQ(stats.malformed_frames, kRounds);
  EXPECT_EQ(stats.pushes, kRounds);
  EXPECT_EQ(stats.updates, kRounds);
}

TEST_F(LearnerServiceTest, SilentWorkerIsForgotten) {
  LearnerOptions learner;
  learner.heartbeat_interval = milliseconds(10);
  learner.heartbeat_liveness = 3;
  Start(SmallClassic(), learner);
  auto client = network_.Connect();
  Register(client.get(), "w1");
  ASSERT_EQ(service_->stats().workers_alive, 1);
  // Silent for the whole liveness time (3 heartbeats of 10 ms): still alive at its end.
  for (int k = 0; k < 3; ++k) {
    clock_.Advance(milliseconds(10));
    ServeOnce();
  }
  EXPECT_EQ(service_->stats().workers_alive, 1);
  clock_.Advance(milliseconds(1));
  ServeOnce();
  EXPECT_EQ(service_->stats().workers_alive, 0);
  // The learner heartbeated it meanwhile (Paranoid Pirate: both ways).
  auto frame = client->Receive(milliseconds(0));
  ASSERT_TRUE(frame.ok() && frame->has_value());
  wire::Envelope envelope;
  ASSERT_TRUE(DecodeEnvelope(**frame, &envelope).ok());
  EXPECT_TRUE(envelope.has_heartbeat());
}

TEST_F(LearnerServiceTest, A2cAppliesTheMeanOnceEveryWorkerHasSentOne) {
  TrainOptions options = SmallClassic();
  options.algorithm = Algorithm::kA2c;
  options.grad_clip = 0;
  Start(options);
  auto a = network_.Connect();
  auto b = network_.Connect();
  Register(a.get(), "a");
  Register(b.get(), "b");
  Send(a.get(), Push("a", 0, SomeGradient(), 10));
  // a waits for b, up to just before the step's deadline: no answer yet, the version stands.
  ServeOnce();
  clock_.Advance(LearnerOptions{}.a2c_step_deadline - milliseconds(1));
  ServeOnce();
  EXPECT_FALSE(HasAnswer(a.get()));
  EXPECT_EQ(service_->stats().version, 0);
  Send(b.get(), Push("b", 0, SomeGradient() * 3.0f, 30));
  auto ack_b = Next(b.get());
  auto ack_a = Next(a.get());
  ASSERT_TRUE(ack_a && ack_b && ack_a->has_ack() && ack_b->has_ack());
  EXPECT_EQ(ack_a->ack().verdict(), wire::Ack::VERDICT_APPLIED);
  EXPECT_EQ(ack_b->ack().version(), 1u);
  const LearnerStats stats = service_->stats();
  EXPECT_EQ(stats.version, 1);
  EXPECT_EQ(stats.updates, 1);
  EXPECT_EQ(stats.env_steps, 40);
}

TEST_F(LearnerServiceTest, A2cDoesNotWaitForAWorkerThatWasForgotten) {
  LearnerOptions learner;
  learner.heartbeat_interval = milliseconds(10);
  learner.heartbeat_liveness = 3;
  auto [a, b] = StartA2cPair(learner);
  // a keeps talking; b falls silent; a's step goes through once b is forgotten, when it
  // has been silent for longer than the liveness time (30 ms), well before the step's
  // deadline.
  Send(a.get(), Push("a", 0, SomeGradient()));
  ServeOnce();
  for (int k = 0; k < 3; ++k) {
    clock_.Advance(milliseconds(10));
    Heartbeat(a.get(), "a");
    ServeOnce();
  }
  EXPECT_FALSE(HasAnswer(a.get())) << "b is alive: the step waits for it";
  clock_.Advance(milliseconds(10));
  Heartbeat(a.get(), "a");
  ServeOnce();
  auto ack = Next(a.get());
  ASSERT_TRUE(ack && ack->has_ack());
  EXPECT_EQ(ack->ack().verdict(), wire::Ack::VERDICT_APPLIED);
  EXPECT_EQ(service_->stats().workers_alive, 1);
}

TEST_F(LearnerServiceTest, StopsAtMaxStepsAndTellsEveryWorker) {
  TrainOptions options = SmallClassic();
  options.max_steps = 30;
  LearnerOptions learner;
  learner.drain = milliseconds(0);
  Start(options, learner);
  auto a = network_.Connect();
  auto b = network_.Connect();
  Register(a.get(), "a");
  Register(b.get(), "b");
  Send(a.get(), Push("a", 0, SomeGradient(), 40));
  bool done = false;
  const auto end = std::chrono::steady_clock::now() + kDeadline;
  while (!done && std::chrono::steady_clock::now() < end) {
    auto served = service_->Serve(milliseconds(1));
    ASSERT_TRUE(served.ok());
    done = *served;
  }
  ASSERT_TRUE(done);
  ASSERT_TRUE(service_->Finish("unused").ok());
  const LearnerStats stats = service_->stats();
  EXPECT_TRUE(stats.finished);
  EXPECT_EQ(stats.stop_reason, "max-steps");
  EXPECT_EQ(stats.evaluations, 1);  // the final exact check
  EXPECT_TRUE(std::isfinite(stats.score.gap));
  for (ClientTransport* client : {a.get(), b.get()}) {
    bool told = false;
    while (true) {
      auto frame = client->Receive(milliseconds(0));
      ASSERT_TRUE(frame.ok());
      if (!frame->has_value()) break;
      wire::Envelope envelope;
      ASSERT_TRUE(DecodeEnvelope(**frame, &envelope).ok());
      told = told || envelope.has_stop();
    }
    EXPECT_TRUE(told);
  }
}

TEST_F(LearnerServiceTest, CheckpointOnFinishAndResumeRestoreTheRun) {
  const auto folder =
      std::filesystem::temp_directory_path() / ("taxirl-learner-test-" + std::to_string(getpid()));
  std::filesystem::create_directories(folder);
  TrainOptions options = SmallClassic();
  options.eval_interval = 1;
  LearnerOptions learner;
  learner.drain = milliseconds(0);
  learner.run_dir = (folder / "run").string();
  learner.resume = true;  // no file yet: a fresh start
  // A check after every update, however slow (a sanitizer build makes checks slow enough
  // for the time budget to skip one).
  learner.max_check_share = 0;
  Start(options, learner);
  auto client = network_.Connect();
  Register(client.get(), "w1");
  for (uint64_t version = 0; version < 3; ++version) {
    Send(client.get(), Push("w1", version, SomeGradient()));
    auto ack = Next(client.get());
    ASSERT_TRUE(ack && ack->has_ack());
    ASSERT_EQ(ack->ack().verdict(), wire::Ack::VERDICT_APPLIED);
    ASSERT_TRUE(ack->ack().weights_follow());
    ASSERT_TRUE(Next(client.get())->has_weights_reply());
    // The check of this update is published before the next update comes.
    ASSERT_TRUE(ServeUntilChecks(static_cast<int64_t>(version) + 1));
  }
  ASSERT_TRUE(service_->Finish("test").ok());
  ASSERT_TRUE(service_->stats().checkpoint_error.empty());
  EXPECT_EQ(service_->stats().checkpoint, (folder / "run" / "checkpoint").string());
  EXPECT_TRUE(std::filesystem::exists(folder / "run" / "checkpoint"));
  EXPECT_TRUE(std::filesystem::exists(folder / "run" / "report.json"));
  Eigen::VectorXf saved;
  service_->server().CopyWeights(&saved);
  service_.reset();
  // The run's metrics: a header, then one line per exact check.
  std::ifstream metrics(folder / "run" / "metrics.jsonl");
  std::string line;
  std::vector<nlohmann::json> lines;
  while (std::getline(metrics, line)) lines.push_back(nlohmann::json::parse(line));
  ASSERT_EQ(lines.size(), 4u);
  EXPECT_EQ(lines[0]["event"], "start");
  for (size_t k = 1; k < lines.size(); ++k) {
    EXPECT_EQ(lines[k]["event"], "check");
    EXPECT_TRUE(lines[k]["gap"].is_number());
    EXPECT_EQ(lines[k]["updates"], static_cast<int>(k));
  }

  FakeNetwork other;
  auto resumed = LearnerService::Create(options, learner, other.Bind());
  ASSERT_TRUE(resumed.ok()) << resumed.status().message();
  Eigen::VectorXf restored;
  EXPECT_EQ((*resumed)->server().CopyWeights(&restored), 3);
  EXPECT_EQ(restored, saved);
  EXPECT_EQ((*resumed)->stats().env_steps, 60);

  // A checkpoint of another network is refused, not loaded.
  TrainOptions wider = options;
  wider.hidden = {32};
  FakeNetwork third;
  auto refused = LearnerService::Create(wider, learner, third.Bind());
  EXPECT_FALSE(refused.ok());
  std::filesystem::remove_all(folder);
}

// Same-precision float arithmetic in the same order gives the same bits; the tolerance
// covers a compiler fusing or reordering the two paths differently (a few ulps of ~1).
constexpr double kSamePathTolerance = 1e-6;

TEST_F(LearnerServiceTest, PushesThatArrivedTogetherAreAppliedInOnePassInArrivalOrder) {
  Start(SmallClassic());
  std::vector<std::unique_ptr<ClientTransport>> clients;
  for (int k = 0; k < 3; ++k) {
    clients.push_back(network_.Connect());
    Register(clients.back().get(), "w" + std::to_string(k));
  }
  for (int k = 0; k < 3; ++k) {
    Send(clients[k].get(), Push("w" + std::to_string(k), 0, GradientNumber(k)));
  }
  // One Serve() takes the three queued pushes as one batch.
  ASSERT_TRUE(service_->Serve(milliseconds(0)).ok());
  EXPECT_EQ(service_->stats().updates, 3);
  Eigen::VectorXf served;
  service_->server().CopyWeights(&served);
  const Eigen::VectorXf reference = AppliedOneByOne(
      {Rollout(GradientNumber(0)), Rollout(GradientNumber(1)), Rollout(GradientNumber(2))}, 0);
  EXPECT_LT(MaxRelativeDifference(served, reference), kSamePathTolerance);
  // Every push of the batch is answered at the batch's version, weights behind each Ack.
  for (int k = 0; k < 3; ++k) {
    auto ack = Next(clients[k].get());
    ASSERT_TRUE(ack && ack->has_ack());
    EXPECT_EQ(ack->ack().verdict(), wire::Ack::VERDICT_APPLIED);
    EXPECT_EQ(ack->ack().version(), 3u);
    EXPECT_TRUE(ack->ack().weights_follow());
    auto weights = Next(clients[k].get());
    ASSERT_TRUE(weights && weights->has_weights_reply());
    EXPECT_EQ(weights->weights_reply().version(), 3u);
  }
}

TEST_F(LearnerServiceTest, SharedWeightFrameIsTheSameBytesAsAFreshEncoding) {
  Start(SmallClassic());
  auto a = network_.Connect();
  auto b = network_.Connect();
  Register(a.get(), "a");
  Register(b.get(), "b");
  Send(a.get(), Push("a", 0, SomeGradient()));
  Send(b.get(), Push("b", 0, SomeGradient()));
  ASSERT_TRUE(service_->Serve(milliseconds(0)).ok());
  Eigen::VectorXf global;
  const int64_t version = service_->server().CopyWeights(&global);
  ASSERT_EQ(version, 2);
  wire::Envelope fresh;
  EncodeWeights(global, static_cast<uint64_t>(version), fresh.mutable_weights_reply());
  const std::string expected = EncodeEnvelope(&fresh);
  for (ClientTransport* client : {a.get(), b.get()}) {
    auto ack = NextFrame(client);
    ASSERT_TRUE(ack);
    auto weights = NextFrame(client);
    ASSERT_TRUE(weights);
    EXPECT_EQ(*weights, expected);
  }
  EXPECT_EQ(*EncodeWeightsFrame(global, static_cast<uint64_t>(version)), expected);
}

TEST_F(LearnerServiceTest, WeightsAreSentWhenAndOnlyWhenTheWorkersCopyIsOlderThanAllowed) {
  TrainOptions options = SmallClassic();
  options.max_weights_lag = 2;
  Start(options);
  auto client = network_.Connect();
  Register(client.get(), "w1");
  // The worker holds version 0 throughout; after push k the learner is at version k.
  for (uint64_t k = 1; k <= 4; ++k) {
    wire::Envelope push = Push("w1", k - 1, SomeGradient());
    push.mutable_gradient_push()->set_held_version(0);
    Send(client.get(), push);
    auto ack = Next(client.get());
    ASSERT_TRUE(ack && ack->has_ack());
    ASSERT_EQ(ack->ack().version(), k);
    const bool older_than_allowed = k > 2;
    EXPECT_EQ(ack->ack().weights_follow(), older_than_allowed) << "push " << k;
    if (older_than_allowed) {
      auto weights = Next(client.get());
      ASSERT_TRUE(weights && weights->has_weights_reply());
      EXPECT_EQ(weights->weights_reply().version(), k);
    }
  }
  // A worker that does not want them gets none, however old its copy.
  wire::Envelope push = Push("w1", 4, SomeGradient());
  push.mutable_gradient_push()->set_held_version(0);
  push.mutable_gradient_push()->set_want_weights(false);
  Send(client.get(), push);
  auto ack = Next(client.get());
  ASSERT_TRUE(ack && ack->has_ack());
  EXPECT_FALSE(ack->ack().weights_follow());
  // Nothing else came: the next frame is the answer to a stats request.
  wire::Envelope request;
  request.mutable_stats_request();
  Send(client.get(), request);
  auto reply = Next(client.get());
  ASSERT_TRUE(reply);
  EXPECT_TRUE(reply->has_stats_reply());
}

TEST_F(LearnerServiceTest, A2cStepIsTheMeanOfTheWorkersThatRemainAfterOneIsForgotten) {
  TrainOptions options = SmallClassic();
  options.algorithm = Algorithm::kA2c;
  LearnerOptions learner;
  learner.heartbeat_interval = milliseconds(50);
  learner.heartbeat_liveness = 4;
  learner.a2c_step_deadline = std::chrono::hours(1);  // only the forgetting ends this step
  Start(options, learner);
  auto a = network_.Connect();
  auto b = network_.Connect();
  auto c = network_.Connect();
  Register(a.get(), "a");
  Register(b.get(), "b");
  Register(c.get(), "c");
  // c pushes, then a; then c falls silent while a and b heartbeat, until c is forgotten:
  // once silent for longer than 4 heartbeats of 50 ms.
  Send(c.get(), Push("c", 0, GradientNumber(2), 10));
  Send(a.get(), Push("a", 0, GradientNumber(0), 10));
  ServeOnce();
  for (int k = 0; k < 5; ++k) {
    clock_.Advance(milliseconds(50));
    Heartbeat(a.get(), "a");
    Heartbeat(b.get(), "b");
    ServeOnce();
    EXPECT_EQ(service_->stats().workers_alive, k < 4 ? 3 : 2) << "after " << 50 * (k + 1) << " ms";
  }
  ASSERT_EQ(service_->stats().workers_alive, 2);
  EXPECT_EQ(service_->stats().version, 0);  // still waiting for b
  Send(b.get(), Push("b", 0, GradientNumber(1), 10));
  auto ack = Next(b.get());
  ASSERT_TRUE(ack && ack->has_ack());
  EXPECT_EQ(ack->ack().verdict(), wire::Ack::VERDICT_APPLIED);
  EXPECT_EQ(service_->stats().version, 1);
  // Naive: the mean of a's and b's gradients, applied once.
  const Eigen::VectorXf mean = (GradientNumber(0) + GradientNumber(1)) / 2.0f;
  Eigen::VectorXf served;
  service_->server().CopyWeights(&served);
  EXPECT_LT(MaxRelativeDifference(served, AppliedOneByOne({Rollout(mean, 30)}, 0)),
            kSamePathTolerance);
  EXPECT_EQ(service_->stats().env_steps, 30);  // c's steps were received: still counted
}

TEST_F(LearnerServiceTest, A2cStepLeavesOutALiveWorkerThatMissesTheDeadline) {
  auto [a, b] = StartA2cPair(WithStepDeadline(milliseconds(30)));
  Send(a.get(), Push("a", 0, GradientNumber(0)));
  ServeOnce();
  clock_.Advance(milliseconds(29));
  ServeOnce();
  EXPECT_FALSE(HasAnswer(a.get())) << "applied before the deadline";
  EXPECT_EQ(service_->stats().version, 0);
  clock_.Advance(milliseconds(1));
  auto ack = Next(a.get());
  ASSERT_TRUE(ack && ack->has_ack());
  EXPECT_EQ(ack->ack().verdict(), wire::Ack::VERDICT_APPLIED);
  const LearnerStats stats = service_->stats();
  EXPECT_EQ(stats.workers_alive, 2);
  EXPECT_EQ(stats.version, 1);
  EXPECT_EQ(stats.a2c_left_out, 1);
  Eigen::VectorXf served;
  service_->server().CopyWeights(&served);
  EXPECT_LT(MaxRelativeDifference(served, AppliedOneByOne({Rollout(GradientNumber(0))}, 0)),
            kSamePathTolerance);
}

TEST_F(LearnerServiceTest, A2cWorkerLeftOutIsNotWaitedForAgainUntilItPushes) {
  auto [a, b] = StartA2cPair(WithStepDeadline(milliseconds(500)));
  // Step 1 waits the deadline for b, then leaves it out.
  Send(a.get(), Push("a", 0, GradientNumber(0)));
  ServeOnce();
  clock_.Advance(milliseconds(500));
  auto ack = Next(a.get());
  ASSERT_TRUE(ack && ack->has_ack());
  EXPECT_EQ(service_->stats().version, 1);
  // Step 2 does not wait for b again: the one Serve() that takes a's push applies it, and
  // no time passes from here on.
  Send(a.get(), Push("a", 1, GradientNumber(1)));
  ServeOnce();
  EXPECT_EQ(service_->stats().version, 2);
  ASSERT_TRUE(Next(a.get()).has_value());
  // b pushes: it is waited for again, and the step now waits for a.
  Send(b.get(), Push("b", 2, GradientNumber(2)));
  ASSERT_TRUE(service_->Serve(milliseconds(0)).ok());
  EXPECT_EQ(service_->stats().version, 2);
  Send(a.get(), Push("a", 2, GradientNumber(0)));
  ASSERT_TRUE(service_->Serve(milliseconds(0)).ok());
  EXPECT_EQ(service_->stats().version, 3);
  EXPECT_EQ(service_->stats().a2c_left_out, 1);
}

TEST_F(LearnerServiceTest, ReportHasTheSpecKeys) {
  Start(SmallClassic());
  std::ostringstream out;
  WriteReport(options_, RunDescription{}, service_->stats(), ReportFormat::kJson, out);
  const nlohmann::json report = nlohmann::json::parse(out.str());
  for (const char* key : {"algorithm", "game", "gamma", "seed", "env_steps", "updates", "seconds",
                          "score", "optimal_score", "gap", "optimal_action_share", "solved",
                          "workers", "steps_per_second", "rejected_stale", "checkpoint"}) {
    EXPECT_TRUE(report.contains(key)) << key;
  }
  EXPECT_TRUE(report["score"].is_null()) << "no exact check has run yet";
}

TEST(TrainingReportTest, OverflowedScoresAreWrittenShortAndNeverAsNan) {
  // A step reward of 1e308: the score overflows, the gap is inf - inf.
  TrainingStats stats;
  stats.evaluations = 1;
  stats.score.score = std::numeric_limits<double>::infinity();
  stats.score.optimal_score = std::numeric_limits<double>::infinity();
  stats.score.gap = std::numeric_limits<double>::quiet_NaN();
  stats.steps_per_second = 1e308;
  const std::string line = ProgressLine(stats);
  EXPECT_THAT(line, HasSubstr("score inf | gap undefined")) << line;
  EXPECT_THAT(line, HasSubstr("1e+308 steps/s")) << line;
  EXPECT_THAT(line, Not(HasSubstr("nan"))) << line;
  std::ostringstream text;
  WriteReport(TrainOptions{}, RunDescription{}, stats, ReportFormat::kText, text);
  EXPECT_THAT(text.str(), Not(HasSubstr("nan"))) << text.str();
  EXPECT_LT(text.str().size(), 2000u) << text.str();
}

// --- Hostile peers: each attack next to a real worker, through the fake network.

class HostilePeerTest : public LearnerServiceTest {
 protected:
  // Sends `push` from `client` and serves until its Ack; drains the weights that follow.
  wire::Ack PushAndAck(ClientTransport* client, wire::Envelope push) {
    push.mutable_gradient_push()->set_want_weights(false);
    Send(client, push);
    auto ack = Next(client);
    EXPECT_TRUE(ack && ack->has_ack());
    return ack && ack->has_ack() ? ack->ack() : wire::Ack{};
  }
  uint64_t Version() const { return static_cast<uint64_t>(service_->server().version()); }
  // `count` real pushes from `id`, each from the current version: all must be applied.
  void RealPushes(ClientTransport* client, const std::string& id, int count) {
    for (int i = 0; i < count; ++i) {
      ASSERT_EQ(PushAndAck(client, Push(id, Version(), GradientNumber(i))).verdict(),
                wire::Ack::VERDICT_APPLIED)
          << i;
    }
  }
  static wire::Envelope WithCounters(wire::Envelope push, int64_t steps, int64_t episodes,
                                     double returns) {
    wire::RolloutCounters* counters = push.mutable_gradient_push()->mutable_counters();
    counters->set_env_steps(steps);
    counters->set_episodes(episodes);
    counters->set_sum_of_returns(returns);
    return push;
  }
  Eigen::VectorXf Weights() const {
    Eigen::VectorXf weights;
    service_->server().CopyWeights(&weights);
    return weights;
  }
};

// One push claiming 20,000,000 env steps would stop the run as "max-steps".
TEST_F(HostilePeerTest, APushClaimingMoreStepsThanItsRolloutsHoldIsRefusedWhole) {
  TrainOptions options = SmallClassic();
  options.max_steps = 1'000'000;
  Start(options);
  auto real = network_.Connect();
  auto hostile = network_.Connect();
  Register(real.get(), "real");
  Register(hostile.get(), "hostile");
  const Eigen::VectorXf before = Weights();
  const wire::Ack ack = PushAndAck(
      hostile.get(), WithCounters(Push("hostile", 0, SomeGradient()), 20'000'000, 0, 0.0));
  EXPECT_EQ(ack.verdict(), wire::Ack::VERDICT_INVALID);
  EXPECT_NE(ack.reason().find("env steps: required 1 to 320"), std::string::npos) << ack.reason();
  EXPECT_EQ(Weights(), before);
  ASSERT_TRUE(service_->Serve(milliseconds(0)).ok());
  EXPECT_EQ(service_->stats().env_steps, 0);
  EXPECT_EQ(service_->stats().stop_reason, "");
  RealPushes(real.get(), "real", 1);
  EXPECT_EQ(service_->stats().env_steps, 20);
  EXPECT_EQ(service_->stats().rejected_invalid, 1);
}

// Stale pushes with a 1e308 return must add nothing: counted, their sum would be infinite
// and every later checkpoint would fail on it.
TEST_F(HostilePeerTest, ImpossibleReturnsAndStalePushesAddNoCounters) {
  TrainOptions options = SmallClassic();
  options.max_staleness = 0;
  const auto folder =
      std::filesystem::temp_directory_path() / ("taxirl-hostile-test-" + std::to_string(getpid()));
  std::filesystem::remove_all(folder);
  LearnerOptions learner;
  learner.run_dir = folder.string();
  learner.drain = milliseconds(0);
  Start(options, learner);
  auto real = network_.Connect();
  auto hostile = network_.Connect();
  Register(real.get(), "real");
  Register(hostile.get(), "hostile");
  RealPushes(real.get(), "real", 1);
  for (int i = 0; i < 2; ++i) {
    const wire::Ack ack =
        PushAndAck(hostile.get(), WithCounters(Push("hostile", 0, SomeGradient()), 20, 1, 1e308));
    EXPECT_EQ(ack.verdict(), wire::Ack::VERDICT_INVALID);
    EXPECT_NE(ack.reason().find("sum of returns"), std::string::npos) << ack.reason();
  }
  // A stale push with believable counters: refused as stale, its counters not added.
  EXPECT_EQ(PushAndAck(hostile.get(), Push("hostile", 0, SomeGradient(), 300)).verdict(),
            wire::Ack::VERDICT_STALE);
  const LearnerStats stats = service_->stats();
  EXPECT_EQ(stats.env_steps, 20);
  EXPECT_EQ(stats.episodes, 1);
  EXPECT_EQ(stats.rejected_stale, 1);
  EXPECT_EQ(stats.rejected_invalid, 2);
  ASSERT_TRUE(service_->Finish("test").ok());
  EXPECT_EQ(service_->stats().checkpoint_error, "");
  std::filesystem::remove_all(folder);
}

// Gradients of 1e17 would be clipped and applied; 1e30 overflows the float norm, and a
// zeroed gradient must not count as applied. (The all-ones gradient has a real gradient's
// norm early in training: a norm rule cannot refuse it; the next test's rule does.)
TEST_F(HostilePeerTest, GradientsFarAboveTheRecentNormsAreRefusedAndCounted) {
  Start(SmallClassic());
  auto real = network_.Connect();
  auto hostile = network_.Connect();
  Register(real.get(), "real");
  Register(hostile.get(), "hostile");
  RealPushes(real.get(), "real", GradientRule{}.warmup + 4);
  const int64_t n = options_.network_shape().num_parameters();
  const Eigen::VectorXf before = Weights();
  // SomeGradient() has 0.01 per value: 1e3 is 1e5 times its norm, beyond the rule's 1000x.
  for (float value : {1e3f, 1e17f, 1e30f}) {
    const wire::Ack ack =
        PushAndAck(hostile.get(), Push("hostile", Version(), Eigen::VectorXf::Constant(n, value)));
    EXPECT_EQ(ack.verdict(), wire::Ack::VERDICT_INVALID) << value;
    EXPECT_NE(ack.reason().find("x the median"), std::string::npos) << ack.reason();
  }
  EXPECT_EQ(Weights(), before);
  RealPushes(real.get(), "real", 2);  // the real worker goes on
  const LearnerStats stats = service_->stats();
  EXPECT_EQ(stats.rejected_outlier, 3);
  EXPECT_EQ(stats.rejected_invalid, 3);
  EXPECT_EQ(stats.updates, GradientRule{}.warmup + 6);
  wire::Envelope request;
  request.mutable_stats_request();
  Send(hostile.get(), request);
  auto reply = Next(hostile.get());
  ASSERT_TRUE(reply && reply->has_stats_reply());
  EXPECT_EQ(StatsFromWire(reply->stats_reply()).rejected_outlier, 3);
}

// 2,000 all-ones gradients would destroy a solved model. Their norm is a real
// gradient's (no outlier), but no softmax policy has such a gradient: its policy head's
// rows sum to 6, not 0. Refused, counted apart, the weights untouched, never "applied".
TEST_F(HostilePeerTest, AllOnesGradientsAreRefusedAsNotOfASoftmaxPolicyAndCounted) {
  Start(SmallClassic());
  auto real = network_.Connect();
  auto hostile = network_.Connect();
  Register(real.get(), "real");
  Register(hostile.get(), "hostile");
  const int64_t n = options_.network_shape().num_parameters();
  // Before the outlier rule's warmup and after it: the structure needs no history.
  for (int round = 0; round < 2; ++round) {
    const Eigen::VectorXf before = Weights();
    for (int i = 0; i < 50; ++i) {
      const wire::Ack ack =
          PushAndAck(hostile.get(), Push("hostile", Version(), Eigen::VectorXf::Ones(n)));
      ASSERT_EQ(ack.verdict(), wire::Ack::VERDICT_INVALID) << i;
      EXPECT_NE(ack.reason().find("not of a softmax policy"), std::string::npos) << ack.reason();
    }
    EXPECT_EQ(Weights(), before);
    RealPushes(real.get(), "real", GradientRule{}.warmup + 4);  // the real worker goes on
  }
  const LearnerStats stats = service_->stats();
  EXPECT_EQ(stats.rejected_implausible, 100);
  EXPECT_EQ(stats.rejected_outlier, 0);
  EXPECT_EQ(stats.rejected_invalid, 100);
  EXPECT_EQ(stats.updates, 2 * (GradientRule{}.warmup + 4));
  wire::Envelope request;
  request.mutable_stats_request();
  Send(hostile.get(), request);
  auto reply = Next(hostile.get());
  ASSERT_TRUE(reply && reply->has_stats_reply());
  EXPECT_EQ(StatsFromWire(reply->stats_reply()).rejected_implausible, 100);
}

TEST_F(HostilePeerTest, AHugeGradientBeforeTheWarmupIsClippedNotZeroed) {
  TrainOptions options = SmallClassic();
  options.grad_clip = 40;
  Start(options);
  auto client = network_.Connect();
  Register(client.get(), "w");
  const Eigen::VectorXf before = Weights();
  const int64_t n = options_.network_shape().num_parameters();
  const wire::Ack ack = PushAndAck(
      client.get(), Push("w", 0,
                         testutil::WithZeroSumPolicyHead(options_.network_shape(),
                                                         Eigen::VectorXf::Constant(n, 1e30f))));
  ASSERT_EQ(ack.verdict(), wire::Ack::VERDICT_APPLIED) << ack.reason();
  const Eigen::VectorXf after = Weights();
  EXPECT_TRUE(after.allFinite());
  EXPECT_GT((after - before).norm(), 0.0f) << "an applied update moved the weights";
}

// A peer re-registering another worker's id every 2 ms must not take it from the live one.
TEST_F(HostilePeerTest, ALiveWorkersIdCannotBeTakenByAnotherConnection) {
  LearnerOptions learner;
  learner.heartbeat_interval = milliseconds(20);
  learner.heartbeat_liveness = 3;
  Start(SmallClassic(), learner);
  auto real = network_.Connect();
  auto hostile = network_.Connect();
  Register(real.get(), "worker-0");
  for (int i = 0; i < 20; ++i) {
    wire::Envelope request;
    request.mutable_register_()->set_worker_id("worker-0");
    Send(hostile.get(), request);
    auto reply = Next(hostile.get());
    ASSERT_TRUE(reply && reply->has_error());
    EXPECT_EQ(reply->error().code(), wire::Error::ERROR_BUSY);
    EXPECT_NE(reply->error().message().find("in use by a live connection"), std::string::npos);
    RealPushes(real.get(), "worker-0", 1);  // the real one keeps its id and its pushes
  }
  EXPECT_EQ(service_->stats().workers_seen, 1);
  EXPECT_EQ(service_->stats().registrations_refused, 20);
  // The same connection registering again is fine.
  wire::Envelope again;
  again.mutable_register_()->set_worker_id("worker-0");
  Send(real.get(), again);
  auto reply = Next(real.get());
  ASSERT_TRUE(reply && reply->has_register_reply());
  // Once the real worker is silent for longer than the liveness time (3 heartbeats of
  // 20 ms) and forgotten, its id is free.
  clock_.Advance(milliseconds(61));
  ServeOnce();
  ASSERT_EQ(service_->stats().workers_alive, 0);
  wire::Envelope request;
  request.mutable_register_()->set_worker_id("worker-0");
  Send(hostile.get(), request);
  reply = Next(hostile.get());
  ASSERT_TRUE(reply && reply->has_register_reply());
}

// Fake registrations are capped, so that a flood of them cannot slow the real worker.
TEST_F(HostilePeerTest, RegistrationsBeyondMaxWorkersAreRefused) {
  LearnerOptions learner;
  learner.max_workers = 3;
  Start(SmallClassic(), learner);
  auto real = network_.Connect();
  auto hostile = network_.Connect();
  Register(real.get(), "real");
  int refused = 0;
  for (int i = 0; i < 5; ++i) {
    wire::Envelope request;
    request.mutable_register_()->set_worker_id("fake-" + std::to_string(i));
    Send(hostile.get(), request);
    auto reply = Next(hostile.get());
    ASSERT_TRUE(reply);
    if (reply->has_error()) {
      EXPECT_EQ(reply->error().code(), wire::Error::ERROR_BUSY);
      EXPECT_NE(reply->error().message().find("--max-workers 3"), std::string::npos);
      ++refused;
    }
  }
  EXPECT_EQ(refused, 3);
  EXPECT_EQ(service_->stats().workers_alive, 3);
  RealPushes(real.get(), "real", 1);
}

TEST_F(HostilePeerTest, ABurstOfNewIdsIsRefusedBeyondTheRegistrationRate) {
  LearnerOptions learner;
  learner.max_workers = LearnerOptions::kMaxWorkersLimit;
  Start(SmallClassic(), learner);
  auto hostile = network_.Connect();
  // Registers fake-<first> to fake-<first + count - 1> at once; how many got in.
  const auto register_ids = [&](int first, int count) {
    for (int i = first; i < first + count; ++i) {
      wire::Envelope request;
      request.mutable_register_()->set_worker_id("fake-" + std::to_string(i));
      Send(hostile.get(), request);
    }
    int registered = 0, refused = 0;
    while (registered + refused < count) {
      auto reply = Next(hostile.get());
      EXPECT_TRUE(reply);
      if (!reply) break;
      registered += reply->has_register_reply();
      refused += reply->has_error();
    }
    return registered;
  };
  const int burst = static_cast<int>(WorkerRegistry::kRegistrationBurst);
  // The burst at once, no more.
  EXPECT_EQ(register_ids(0, 3 * burst), burst);
  EXPECT_EQ(service_->stats().registrations_refused, 2 * burst);
  // A second later, what the rate refilled in it.
  clock_.Advance(std::chrono::seconds(1));
  const int per_second = static_cast<int>(WorkerRegistry::kRegistrationsPerSecond);
  EXPECT_EQ(register_ids(3 * burst, per_second + 1), per_second);
  EXPECT_EQ(service_->stats().registrations_refused, 2 * burst + 1);
  // A registration from an id already held by the same peer costs no token (none is left).
  wire::Envelope again;
  again.mutable_register_()->set_worker_id("fake-0");
  Send(hostile.get(), again);
  auto reply = Next(hostile.get());
  ASSERT_TRUE(reply && reply->has_register_reply());
}

TEST_F(HostilePeerTest, A2cPushesAreCheckedBeforeTheyJoinTheStep) {
  TrainOptions options = SmallClassic();
  options.algorithm = Algorithm::kA2c;
  LearnerOptions learner;
  learner.a2c_step_deadline = milliseconds(100);  // well inside the liveness time
  Start(options, learner);
  auto real = network_.Connect();
  auto hostile = network_.Connect();
  Register(real.get(), "real");
  Register(hostile.get(), "hostile");
  const wire::Ack ack = PushAndAck(
      hostile.get(), WithCounters(Push("hostile", 0, SomeGradient()), 20'000'000, 0, 0.0));
  EXPECT_EQ(ack.verdict(), wire::Ack::VERDICT_INVALID);
  // The step holds the real gradient alone, and the hostile worker is left out at the
  // deadline.
  wire::Envelope real_push = Push("real", 0, SomeGradient(), 10);
  real_push.mutable_gradient_push()->set_want_weights(false);
  Send(real.get(), real_push);
  ServeOnce();
  clock_.Advance(learner.a2c_step_deadline);
  auto real_ack = Next(real.get());
  ASSERT_TRUE(real_ack && real_ack->has_ack());
  EXPECT_EQ(real_ack->ack().verdict(), wire::Ack::VERDICT_APPLIED) << real_ack->ack().reason();
  EXPECT_EQ(real_ack->ack().version(), 1u);
  EXPECT_EQ(service_->stats().env_steps, 10);
}

// Every gradient refused: the run stops as cannot-learn and says so.
TEST_F(HostilePeerTest, ARunWhosePushesAreAllRefusedStopsAsCannotLearn) {
  LearnerOptions learner;
  learner.cannot_learn_seconds = 0.05;
  learner.drain = milliseconds(0);
  Start(SmallClassic(), learner);
  auto client = network_.Connect();
  Register(client.get(), "w");
  Eigen::VectorXf nan = SomeGradient();
  nan[0] = NAN;
  // The refusals in a row, with no time passing: the count alone does not stop it.
  for (int64_t i = 0; i < TrainerOptions{}.cannot_learn_refusals; ++i) {
    Send(client.get(), Push("w", 0, nan));
    auto served = service_->Serve(milliseconds(0));
    ASSERT_TRUE(served.ok());
    ASSERT_FALSE(*served) << "stopped after " << i + 1 << " refusals";
  }
  // Nothing applied for cannot_learn_seconds: now it stops.
  clock_.Advance(milliseconds(50));
  auto served = service_->Serve(milliseconds(0));
  ASSERT_TRUE(served.ok());
  ASSERT_TRUE(*served);
  const LearnerStats stats = service_->stats();
  EXPECT_EQ(stats.stop_reason, kCannotLearn);
  EXPECT_NE(stats.stop_detail.find("Likely causes"), std::string::npos) << stats.stop_detail;
  EXPECT_EQ(stats.updates, 0);
}

// Over ZeroMQ the learner counts its connections: its drain ends once the workers it told
// have gone, and lasts its whole time while one is still connected. The sockets are real;
// the service's time is a clock that moves 5 ms at every reading (about what a wait of the
// drain takes), so that the drain's length is counted in the service's own time, whatever
// the sockets take.
TEST(LearnerServiceDrainTest, EndsOnceNoConnectionIsLeftAndNotBefore) {
  for (const bool worker_leaves : {true, false}) {
    SCOPED_TRACE(worker_leaves ? "the worker leaves" : "the worker stays");
    ZmqServerOptions transport_options;
    transport_options.max_connections = 8;
    auto transport = BindZmqServer("tcp://127.0.0.1:*", transport_options);
    ASSERT_TRUE(transport.ok()) << transport.status().message();
    testutil::ManualClock clock;
    LearnerOptions learner;
    learner.bind = (*transport)->endpoint();
    learner.drain = worker_leaves ? milliseconds(10000) : milliseconds(200);
    learner.clock = &clock;
    auto service = LearnerService::Create(SmallClassic(), learner, std::move(*transport));
    ASSERT_TRUE(service.ok()) << service.status().message();
    auto client = ConnectZmqClient(learner.bind);
    ASSERT_TRUE(client.ok()) << client.status().message();
    wire::Envelope request;
    request.mutable_register_()->set_worker_id("w1");
    ASSERT_TRUE((*client)->Send(EncodeEnvelope(&request)).ok());
    bool registered = false;
    const auto deadline = std::chrono::steady_clock::now() + kDeadline;
    while (!registered && std::chrono::steady_clock::now() < deadline) {
      ASSERT_TRUE((*service)->Serve(milliseconds(1)).ok());
      auto frame = (*client)->Receive(milliseconds(1));
      ASSERT_TRUE(frame.ok());
      wire::Envelope reply;
      registered =
          frame->has_value() && DecodeEnvelope(**frame, &reply).ok() && reply.has_register_reply();
    }
    ASSERT_TRUE(registered);
    if (worker_leaves) client->reset();
    clock.set_tick(milliseconds(5));
    const Clock::TimePoint begin = clock.Now();
    ASSERT_TRUE((*service)->Finish("test").ok());
    const Clock::Duration took = clock.Now() - begin;
    if (worker_leaves) {
      EXPECT_LT(took, learner.drain);
    } else {
      EXPECT_GE(took, learner.drain);
    }
  }
}

}  // namespace
}  // namespace taxirl
