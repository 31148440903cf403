// WorkerService in this process over the fake transport: a scripted learner in the test's
// thread answers it frame by frame (what the worker sends, and when), and a real
// LearnerService in the test's thread trains with it. The worker runs on a thread of its
// own; every wait has a deadline and the thread is always joined.

#include "worker/worker_service.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <functional>
#include <optional>
#include <ostream>
#include <string>
#include <thread>

#include "common/base/random.h"
#include "common/wire/wire_codec.h"
#include "learner/service/learner_service.h"
#include "learner/training/trainer.h"
#include "tests/testing/fake_network.h"
#include "worker/rules/learning_rules.h"

namespace taxirl {
namespace {

using std::chrono::milliseconds;
using ::testing::HasSubstr;
constexpr milliseconds kDeadline{5000};

WorkerOptions Worker() {
  WorkerOptions options;
  options.id = "w";
  return options;
}

// The run's options, which the learner sends the worker: its pushes in flight among them.
TrainOptions SmallClassic(int pushes_in_flight = 0) {
  TrainOptions options;
  options.game.game = Game::kClassic;
  options.hidden = {16};
  options.max_steps = 0;
  options.pushes_in_flight = pushes_in_flight;
  return options;
}

// Runs a WorkerService on its own thread; joined (after an interrupt) however the test ends.
class WorkerThread {
 public:
  WorkerThread(FakeNetwork* network, WorkerOptions options) {
    auto service = WorkerService::Create(options, network->Connect());
    EXPECT_TRUE(service.ok()) << service.status().message();
    if (!service.ok()) return;
    service_ = std::move(*service);
    thread_ = std::thread([this] {
      auto stats = service_->Run(&interrupted_);
      if (stats.ok()) stats_ = *stats;
      status_ = stats.status();
      done_.store(true);
    });
  }
  ~WorkerThread() { Join(); }

  // Waits for the worker to return by itself (up to the deadline), then joins it.
  std::optional<WorkerStats> Join() {
    const auto end = std::chrono::steady_clock::now() + kDeadline;
    while (!done_.load() && std::chrono::steady_clock::now() < end) {
      std::this_thread::sleep_for(milliseconds(1));
    }
    EXPECT_TRUE(done_.load()) << "the worker did not return in time";
    interrupted_.store(true);
    if (thread_.joinable()) thread_.join();
    return stats_;
  }

  // What Run() returned, once Join() has.
  const Status& status() const { return status_; }

 private:
  std::unique_ptr<WorkerService> service_;
  std::atomic<bool> interrupted_{false};
  std::atomic<bool> done_{false};
  std::optional<WorkerStats> stats_;
  Status status_;
  std::thread thread_;
};

// The learner's side, played by the test.
class ScriptedLearner {
 public:
  explicit ScriptedLearner(FakeNetwork* network) : server_(network->Bind()) {}

  // The next message other than a heartbeat, within `wait`.
  std::optional<wire::Envelope> Next(milliseconds wait = kDeadline) {
    const auto end = std::chrono::steady_clock::now() + wait;
    while (std::chrono::steady_clock::now() < end) {
      auto received = server_->Receive(milliseconds(1));
      EXPECT_TRUE(received.ok());
      if (!received.ok() || !received->has_value()) continue;
      peer_ = (*received)->peer;
      wire::Envelope envelope;
      EXPECT_TRUE(DecodeEnvelope((*received)->payload, &envelope).ok());
      if (envelope.has_heartbeat()) continue;
      return envelope;
    }
    return std::nullopt;
  }

  void Send(wire::Envelope envelope) {
    ASSERT_TRUE(server_->Send(peer_, EncodeEnvelope(&envelope)).ok());
  }

  // Answers Register and WeightsRequest with the options and version-0 weights.
  void Welcome(const TrainOptions& options) {
    AnswerRegister(options);
    auto pull = Next();
    ASSERT_TRUE(pull && pull->has_weights_request());
    SendWeights(options, 0);
  }

  // Answers Register with the options.
  void AnswerRegister(const TrainOptions& options) {
    auto request = Next();
    ASSERT_TRUE(request && request->has_register_());
    wire::Envelope reply;
    wire::RegisterReply* r = reply.mutable_register_reply();
    GameToProto(options.game, r->mutable_game());
    ShapeToProto(options.network_shape(), r->mutable_shape());
    TrainOptionsToWire(options, r->mutable_train_options());
    r->set_heartbeat_interval_ms(250);
    r->set_heartbeat_liveness(4);
    r->set_max_staleness(static_cast<uint32_t>(options.max_staleness));
    Send(reply);
  }

  void SendWeights(const TrainOptions& options, uint64_t version) {
    ActorCriticNet net(options.network_shape(), 1);
    net.Initialize(3);
    wire::Envelope weights;
    EncodeWeights(net.parameters(), version, weights.mutable_weights_reply());
    Send(weights);
  }

  void SendAck(wire::Ack::Verdict verdict, uint64_t version, bool weights_follow) {
    wire::Envelope ack;
    ack.mutable_ack()->set_verdict(verdict);
    ack.mutable_ack()->set_version(version);
    ack.mutable_ack()->set_weights_follow(weights_follow);
    Send(ack);
  }

 private:
  std::unique_ptr<ServerTransport> server_;
  PeerId peer_;
};

TEST(WorkerServiceTest, OverlappedPushCarriesTheVersionItWasComputedFromAndOneIsInFlight) {
  FakeNetwork network;
  ScriptedLearner learner(&network);
  const TrainOptions options = SmallClassic(1);
  WorkerThread worker(&network, Worker());
  learner.Welcome(options);

  auto first = learner.Next();
  ASSERT_TRUE(first && first->has_gradient_push());
  EXPECT_EQ(first->gradient_push().version(), 0u);
  EXPECT_EQ(first->gradient_push().held_version(), 0u);
  EXPECT_TRUE(first->gradient_push().want_weights());
  // One push in flight: no second push before its Ack, however long the learner takes.
  EXPECT_EQ(learner.Next(milliseconds(100)), std::nullopt);

  learner.SendAck(wire::Ack::VERDICT_APPLIED, 7, /*weights_follow=*/true);
  learner.SendWeights(options, 7);
  // The second push was computed while the first was in flight, from version 0; the
  // worker holds version 7 by the time it sends it.
  auto second = learner.Next();
  ASSERT_TRUE(second && second->has_gradient_push());
  EXPECT_EQ(second->gradient_push().version(), 0u);
  EXPECT_EQ(second->gradient_push().held_version(), 7u);

  learner.SendAck(wire::Ack::VERDICT_STALE, 9, /*weights_follow=*/false);
  // The third was computed after the second left, from the weights of version 7.
  auto third = learner.Next();
  ASSERT_TRUE(third && third->has_gradient_push());
  EXPECT_EQ(third->gradient_push().version(), 7u);
  EXPECT_EQ(third->gradient_push().held_version(), 7u);

  wire::Envelope stop;
  stop.mutable_stop()->set_reason("solved");
  learner.Send(stop);
  const std::optional<WorkerStats> stats = worker.Join();
  ASSERT_TRUE(stats);
  EXPECT_EQ(stats->stop_reason, "solved");
  EXPECT_EQ(stats->pushes, 3);
  EXPECT_EQ(stats->applied, 1);
  EXPECT_EQ(stats->rejected_stale, 1);
  EXPECT_EQ(stats->weights_received, 2);  // the first pull and the one after the first Ack
  EXPECT_EQ(stats->staleness_sum, (7 - 0) + (9 - 0));
}

// Two pushes in flight: the second leaves before the first is answered, a third waits for
// an answer, and the answers are matched to the pushes in order.
TEST(WorkerServiceTest, TwoPushesInFlightCarryTheVersionsTheyWereComputedFrom) {
  FakeNetwork network;
  ScriptedLearner learner(&network);
  const TrainOptions options = SmallClassic(2);
  WorkerThread worker(&network, Worker());
  learner.Welcome(options);

  for (int k = 0; k < 2; ++k) {
    auto push = learner.Next();
    ASSERT_TRUE(push && push->has_gradient_push()) << "push " << k;
    EXPECT_EQ(push->gradient_push().version(), 0u);
    EXPECT_EQ(push->gradient_push().held_version(), 0u);
  }
  // Two in flight: no third before an answer, however long the learner takes.
  EXPECT_EQ(learner.Next(milliseconds(100)), std::nullopt);

  learner.SendAck(wire::Ack::VERDICT_APPLIED, 7, /*weights_follow=*/true);
  learner.SendWeights(options, 7);
  // The third was computed while two were in flight, from version 0.
  auto third = learner.Next();
  ASSERT_TRUE(third && third->has_gradient_push());
  EXPECT_EQ(third->gradient_push().version(), 0u);
  EXPECT_EQ(third->gradient_push().held_version(), 7u);
  EXPECT_EQ(learner.Next(milliseconds(100)), std::nullopt);

  learner.SendAck(wire::Ack::VERDICT_STALE, 9, /*weights_follow=*/false);
  // The fourth was computed after the third left, from the weights of version 7.
  auto fourth = learner.Next();
  ASSERT_TRUE(fourth && fourth->has_gradient_push());
  EXPECT_EQ(fourth->gradient_push().version(), 7u);
  EXPECT_EQ(fourth->gradient_push().held_version(), 7u);

  wire::Envelope stop;
  stop.mutable_stop()->set_reason("solved");
  learner.Send(stop);
  const std::optional<WorkerStats> stats = worker.Join();
  ASSERT_TRUE(stats);
  EXPECT_EQ(stats->pushes, 4);
  EXPECT_EQ(stats->applied, 1);
  EXPECT_EQ(stats->rejected_stale, 1);
  EXPECT_EQ(stats->weights_received, 2);
  // The first two answers, to pushes computed from version 0.
  EXPECT_EQ(stats->staleness_sum, (7 - 0) + (9 - 0));
}

TEST(WorkerServiceTest, WithoutOverlapEachPushIsComputedFromTheWeightsItHolds) {
  FakeNetwork network;
  ScriptedLearner learner(&network);
  const TrainOptions options = SmallClassic();
  WorkerThread worker(&network, Worker());
  learner.Welcome(options);
  ASSERT_TRUE(learner.Next());
  learner.SendAck(wire::Ack::VERDICT_APPLIED, 4, /*weights_follow=*/true);
  learner.SendWeights(options, 4);
  auto second = learner.Next();
  ASSERT_TRUE(second && second->has_gradient_push());
  EXPECT_EQ(second->gradient_push().version(), 4u);
  EXPECT_EQ(second->gradient_push().held_version(), 4u);
  wire::Envelope stop;
  stop.mutable_stop()->set_reason("solved");
  learner.Send(stop);
  ASSERT_TRUE(worker.Join());
}

// An a3c push sums rollouts_per_push rollouts; a vpg push is one batch of vpg_episodes
// whole episodes, whatever rollouts_per_push says (summing batches cost 3x the env steps).
TEST(WorkerServiceTest, APushSumsA3cRolloutsAndHoldsOneVpgBatch) {
  struct Case {
    Algorithm algorithm;
    int64_t env_steps;  // of the first push; 0: not checked
    int64_t episodes;   // of the first push
  };
  // From the first state a fresh policy takes far more than 60 steps to deliver.
  for (const Case c : {Case{Algorithm::kA3c, 3 * 20, 0}, Case{Algorithm::kVpg, 0, 4}}) {
    SCOPED_TRACE(AlgorithmName(c.algorithm));
    FakeNetwork network;
    ScriptedLearner learner(&network);
    TrainOptions options = SmallClassic();
    options.algorithm = c.algorithm;
    options.rollouts_per_push = c.algorithm == Algorithm::kA3c ? 3 : 16;
    options.vpg_episodes = 4;
    WorkerThread worker(&network, Worker());
    learner.Welcome(options);
    auto push = learner.Next();
    ASSERT_TRUE(push && push->has_gradient_push());
    const wire::RolloutCounters& counters = push->gradient_push().counters();
    if (c.env_steps > 0) {
      EXPECT_EQ(counters.env_steps(), c.env_steps);
    }
    EXPECT_EQ(counters.episodes(), c.episodes);
    wire::Envelope stop;
    stop.mutable_stop()->set_reason("solved");
    learner.Send(stop);
    ASSERT_TRUE(worker.Join());
  }
}

// A real learner with max_staleness 0, behind a network whose round trip is far longer than
// a rollout: with one push in flight, a push is always one version behind the push before
// it, so every other push is too stale and rejected, counted the same on both sides; with
// none in flight, no push is.
TEST(WorkerServiceTest, OverlappedPushesAreRejectedWhenTooStaleAndCountedOnBothSides) {
  for (int pushes_in_flight : {1, 0}) {
    FakeNetwork network;
    network.set_faults({.delay = milliseconds(20)});
    TrainOptions options = SmallClassic(pushes_in_flight);
    options.max_staleness = 0;
    options.max_steps = 2000;
    options.stop_when_solved = StopWhenSolved::kNo;
    LearnerOptions learner_options;
    learner_options.bind = "fake://learner";
    learner_options.drain = milliseconds(50);
    auto learner = LearnerService::Create(options, learner_options, network.Bind());
    ASSERT_TRUE(learner.ok()) << learner.status().message();
    WorkerThread worker(&network, Worker());
    bool done = false;
    const auto end = std::chrono::steady_clock::now() + kDeadline;
    while (!done && std::chrono::steady_clock::now() < end) {
      auto served = (*learner)->Serve(milliseconds(1));
      ASSERT_TRUE(served.ok());
      done = *served;
    }
    ASSERT_TRUE(done);
    ASSERT_TRUE((*learner)->Finish("test").ok());
    const LearnerStats learned = (*learner)->stats();
    const std::optional<WorkerStats> stats = worker.Join();
    ASSERT_TRUE(stats);
    EXPECT_EQ(stats->rejected_stale, learned.rejected_stale);
    if (pushes_in_flight == 1) {
      // Push 1 from version 0 applied, push 2 (also from 0) stale, push 3 from 1 applied...
      EXPECT_GT(learned.rejected_stale, 0);
      EXPECT_NEAR(static_cast<double>(learned.rejected_stale), static_cast<double>(learned.updates),
                  1.0);
    } else {
      EXPECT_EQ(learned.rejected_stale, 0);
      EXPECT_GT(learned.updates, 0);
    }
  }
}

// One learning loop: over the service, one worker that waits for each answer (no push in
// flight) with staleness 0 takes the same updates from the same rollouts as the in-process
// run of the same seed with one actor: the same updates and env steps, and the same weights
// at the end, for every rule.
TEST(WorkerServiceTest, OneWorkerOverTheServiceMakesTheUpdatesOfTheInProcessRun) {
  for (Algorithm algorithm : {Algorithm::kA3c, Algorithm::kA2c, Algorithm::kVpg}) {
    SCOPED_TRACE(AlgorithmName(algorithm));
    TrainOptions options = SmallClassic(0);
    options.algorithm = algorithm;
    options.seed = 5;
    options.rollouts_per_push = 4;
    options.max_staleness = 0;
    options.max_steps = 3000;
    options.stop_when_solved = StopWhenSolved::kNo;

    FakeNetwork network;
    LearnerOptions learner_options;
    learner_options.bind = "fake://learner";
    learner_options.drain = milliseconds(50);
    auto learner = LearnerService::Create(options, learner_options, network.Bind());
    ASSERT_TRUE(learner.ok()) << learner.status().message();
    WorkerOptions worker_options = Worker();
    worker_options.seed = Rng::DeriveSeed(options.seed, 0);  // as taxi train seeds worker 0
    WorkerThread worker(&network, worker_options);
    bool done = false;
    const auto end = std::chrono::steady_clock::now() + kDeadline;
    while (!done && std::chrono::steady_clock::now() < end) {
      auto served = (*learner)->Serve(milliseconds(1));
      ASSERT_TRUE(served.ok());
      done = *served;
    }
    ASSERT_TRUE(done);
    ASSERT_TRUE((*learner)->Finish("test").ok());
    ASSERT_TRUE(worker.Join());
    const TrainingCounters distributed = (*learner)->server().counters();
    Eigen::VectorXf distributed_weights;
    (*learner)->server().CopyWeights(&distributed_weights);

    TrainerOptions in_process_options;
    in_process_options.progress_seconds = 0;
    auto trainer = Trainer::Create(options, in_process_options);
    ASSERT_TRUE(trainer.ok()) << trainer.status().message();
    const std::unique_ptr<LearningRule> actor =
        MakeLearningRule(options, Rng::DeriveSeed(options.seed, 0));
    LearningRule* const actors[] = {actor.get()};
    auto stats = (*trainer)->RunInProcess(actors, nullptr);
    ASSERT_TRUE(stats.ok()) << stats.status().message();
    Eigen::VectorXf in_process_weights;
    (*trainer)->server().CopyWeights(&in_process_weights);

    EXPECT_GT(distributed.updates, 2);
    EXPECT_EQ(distributed.rejected_stale, 0);
    EXPECT_EQ(stats->updates, distributed.updates);
    EXPECT_EQ(stats->env_steps, distributed.env_steps);
    EXPECT_EQ(stats->episodes, distributed.episodes);
    ASSERT_EQ(in_process_weights.size(), distributed_weights.size());
    for (int64_t i = 0; i < in_process_weights.size(); ++i) {
      ASSERT_NEAR(in_process_weights[i], distributed_weights[i],
                  1e-5f * std::max(1.0f, std::abs(distributed_weights[i])))
          << "parameter " << i;
    }
  }
}

// A learner's RegisterReply carrying a size no worker can hold: the worker returns an error
// naming the option instead of asking for the memory (and dying of bad_alloc) or wrapping
// an int.
struct Oversized {
  std::string name;
  std::function<void(TrainOptions*)> change;
  std::string refusal;
};

// Test names and failure messages show the case by its name.
void PrintTo(const Oversized& size, std::ostream* out) { *out << size.name; }

class WorkerServiceOversizedTest : public ::testing::TestWithParam<Oversized> {};

TEST_P(WorkerServiceOversizedTest, RegisterReplyIsRefusedWithAClearError) {
  FakeNetwork network;
  ScriptedLearner learner(&network);
  TrainOptions options = SmallClassic();
  GetParam().change(&options);
  WorkerThread worker(&network, Worker());
  learner.AnswerRegister(options);
  EXPECT_EQ(worker.Join(), std::nullopt);
  EXPECT_EQ(worker.status().code(), Status::Code::kInvalidArgument);
  EXPECT_THAT(worker.status().message(), HasSubstr(GetParam().refusal));
}

INSTANTIATE_TEST_SUITE_P(
    EveryRule, WorkerServiceOversizedTest,
    ::testing::Values(Oversized{"A3cTMax", [](TrainOptions* o) { o->t_max = 2'000'000'000; },
                                "t-max: required in [1, 100000], got 2000000000"},
                      Oversized{"A2cEnvs",
                                [](TrainOptions* o) {
                                  o->algorithm = Algorithm::kA2c;
                                  o->a2c_envs = 100'000'000;
                                },
                                "a2c-envs: required in [1, 4096], got 100000000"},
                      Oversized{"VpgEpisodes",
                                [](TrainOptions* o) {
                                  o->algorithm = Algorithm::kVpg;
                                  o->vpg_episodes = 2'000'000'000;
                                },
                                "vpg-episodes: required in [1, 4096], got 2000000000"}),
    [](const ::testing::TestParamInfo<Oversized>& info) { return info.param.name; });

}  // namespace
}  // namespace taxirl
