// IMPALA and PPO over the service, in this process over the fake transport: a real worker
// that only acts pushes experience and the learner learns from it, one worker without
// pushes in flight makes the updates of the in-process run, and a forger's experience is
// refused and counted while the run still solves.

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <functional>
#include <optional>
#include <thread>

#include "common/base/random.h"
#include "common/wire/experience_codec.h"
#include "common/wire/wire_codec.h"
#include "learner/service/learner_service.h"
#include "learner/training/trainer.h"
#include "tests/testing/fake_network.h"
#include "worker/rules/experience_actor.h"
#include "worker/worker_service.h"

namespace taxirl {
namespace {

using std::chrono::milliseconds;
constexpr auto kDeadline = std::chrono::seconds(60);

TrainOptions Learning(Algorithm algorithm) {
  TrainOptions options;
  options.algorithm = algorithm;
  options.game.game = Game::kClassic;
  return options;
}

// A worker on its own thread, joined (after an interrupt) however the test ends.
class WorkerThread {
 public:
  WorkerThread(FakeNetwork* network, uint64_t seed, std::string id) {
    WorkerOptions options;
    options.id = std::move(id);
    options.seed = seed;
    auto service = WorkerService::Create(options, network->Connect());
    EXPECT_TRUE(service.ok()) << service.status().message();
    if (!service.ok()) return;
    service_ = std::move(*service);
    thread_ = std::thread([this] {
      auto stats = service_->Run(&interrupted_);
      if (stats.ok()) stats_ = *stats;
    });
  }
  ~WorkerThread() {
    interrupted_.store(true);
    if (thread_.joinable()) thread_.join();
  }

 private:
  std::unique_ptr<WorkerService> service_;
  std::atomic<bool> interrupted_{false};
  std::optional<WorkerStats> stats_;
  std::thread thread_;
};

// Serves until the run stops (or the deadline); `between` runs after every Serve.
void ServeUntilDone(LearnerService* learner, const std::function<void()>& between = {}) {
  const auto end = std::chrono::steady_clock::now() + kDeadline;
  bool done = false;
  while (!done && std::chrono::steady_clock::now() < end) {
    auto served = learner->Serve(milliseconds(1));
    ASSERT_TRUE(served.ok()) << served.status().message();
    done = *served;
    if (between) between();
  }
  ASSERT_TRUE(done) << "the run did not stop in time";
}

void ExpectOneWorkerMakesTheInProcessUpdates(Algorithm algorithm) {
  SCOPED_TRACE(AlgorithmName(algorithm));
  TrainOptions options = Learning(algorithm);
  options.hidden = {16};
  options.actor_envs = 4;
  options.pushes_in_flight = 0;
  options.max_staleness = 0;
  options.max_steps = 4000;
  options.stop_when_solved = StopWhenSolved::kNo;
  options.seed = 3;

  FakeNetwork network;
  LearnerOptions learner_options;
  learner_options.bind = "fake://learner";
  learner_options.drain = milliseconds(50);
  auto learner = LearnerService::Create(options, learner_options, network.Bind());
  ASSERT_TRUE(learner.ok()) << learner.status().message();
  {
    WorkerThread worker(&network, Rng::DeriveSeed(options.seed, 0), "worker-0");
    ServeUntilDone(learner->get());
    ASSERT_TRUE((*learner)->Finish("test").ok());
  }
  const TrainingCounters distributed = (*learner)->server().counters();
  Eigen::VectorXf distributed_weights;
  (*learner)->server().CopyWeights(&distributed_weights);

  TrainerOptions trainer_options;
  trainer_options.progress_seconds = 0;
  auto trainer = Trainer::Create(options, trainer_options);
  ASSERT_TRUE(trainer.ok()) << trainer.status().message();
  ExperienceActor actor(options, Rng::DeriveSeed(options.seed, 0));
  ExperienceSource* const actors[] = {&actor};
  auto stats = (*trainer)->RunInProcess(std::span<ExperienceSource* const>(actors), nullptr);
  ASSERT_TRUE(stats.ok()) << stats.status().message();
  Eigen::VectorXf in_process_weights;
  (*trainer)->server().CopyWeights(&in_process_weights);

  EXPECT_GT(distributed.updates, 2);
  EXPECT_EQ(distributed.rejected_stale, 0);
  EXPECT_EQ(stats->updates, distributed.updates);
  EXPECT_EQ(stats->env_steps, distributed.env_steps);
  ASSERT_EQ(in_process_weights.size(), distributed_weights.size());
  for (int64_t i = 0; i < in_process_weights.size(); ++i) {
    ASSERT_NEAR(in_process_weights[i], distributed_weights[i],
                1e-5f * std::max(1.0f, std::abs(distributed_weights[i])))
        << "parameter " << i;
  }
}

TEST(ExperienceServiceTest, OneWorkerWithoutPushesInFlightMakesTheUpdatesOfTheInProcessRun) {
  for (Algorithm algorithm : {Algorithm::kImpala, Algorithm::kPpo}) {
    ExpectOneWorkerMakesTheInProcessUpdates(algorithm);
  }
}

// A peer that registers and pushes forged experience: every forgery is refused before it is
// used, counted as invalid, and the run with a real worker beside it still solves.
TEST(ExperienceServiceTest, ForgedExperienceIsRefusedAndCountedAndTheRunStillSolves) {
  TrainOptions options = Learning(Algorithm::kImpala);
  options.max_steps = 5'000'000;
  FakeNetwork network;
  LearnerOptions learner_options;
  learner_options.bind = "fake://learner";
  learner_options.drain = milliseconds(50);
  auto learner = LearnerService::Create(options, learner_options, network.Bind());
  ASSERT_TRUE(learner.ok()) << learner.status().message();

  // The forger's pushes: a real batch (from its own actor), then forged.
  std::unique_ptr<ClientTransport> forger = network.Connect();
  wire::Envelope envelope;
  envelope.mutable_register_()->set_worker_id("forger");
  ASSERT_TRUE(forger->Send(EncodeEnvelope(&envelope)).ok());
  ExperienceActor actor(options, 99);
  ActorCriticNet net(options.network_shape(), 1);
  net.Initialize(options.seed);
  *actor.weights_buffer() = net.parameters();
  ExperienceBatch batch;
  actor.Collect(&batch);
  const std::vector<std::function<void(wire::ExperiencePush*)>> forgeries = {
      [](wire::ExperiencePush* p) { p->mutable_rewards()->RemoveLast(); },  // wrong length
      [](wire::ExperiencePush* p) { p->set_rewards(5, 1e30f); },            // a reward of 1e30
      [](wire::ExperiencePush* p) { p->set_version(1'000'000); },           // from the future
      [&](wire::ExperiencePush* p) {                                        // outside the mask
        for (int i = 0; i < p->states_size(); ++i) {
          const ActionMask mask = PolicyMask(static_cast<int>(p->states(i)), Masking::kOn);
          for (int a = 0; a < kNumActions; ++a) {
            if (!mask.allows(a)) {
              (*p->mutable_actions())[i] = static_cast<char>(a);
              return;
            }
          }
        }
      },
  };
  size_t sent = 0;
  bool registered = false;
  WorkerThread worker(&network, 7, "worker-0");
  ServeUntilDone(learner->get(), [&] {
    auto frame = forger->Receive(milliseconds(0));
    if (frame.ok() && frame->has_value()) registered = true;
    if (!registered || sent >= 4 * forgeries.size()) return;
    wire::Envelope push;
    wire::ExperiencePush* experience = push.mutable_experience_push();
    EncodeExperience(batch, experience);
    experience->set_worker_id("forger");
    forgeries[sent % forgeries.size()](experience);
    ASSERT_TRUE(forger->Send(EncodeEnvelope(&push)).ok());
    ++sent;
  });
  ASSERT_TRUE((*learner)->Finish("test").ok());
  const LearnerStats stats = (*learner)->stats();
  EXPECT_EQ(sent, 4 * forgeries.size()) << "every forgery reached the learner";
  EXPECT_EQ(stats.rejected_invalid, static_cast<int64_t>(sent));
  EXPECT_EQ(stats.stop_reason, "solved");
}

}  // namespace
}  // namespace taxirl
