// Distributed A3C end to end: real taxi-learner, taxi-worker and taxi processes on loopback
// (ipc:// in a private folder, or tcp://127.0.0.1 with a port the OS picks). Every process
// a test starts is owned by a BackgroundProcess (tests/testing/process.h) that kills and
// reaps it, also when the test fails; waits are polls of a condition with a deadline, never
// sleeps for luck.
//
// Budgets, each far above what the runs need: measured 2026-12-17 over 12-40 runs each, with
// the learner and a worker sharing a processor with a busy loop (bench/RESULTS.md, "VPG's
// push: one batch of whole episodes"):
//   a3c, classic, 2 workers, seed 1: solved within 600,000 env steps (took 216,000-324,000);
//   a2c, classic, 2 workers: solved within 1,500,000 env steps (took 187,000-313,000);
//   vpg, classic, 2 workers: gap < 0.5 within 2,000,000 env steps (solved in 273,000-988,000).
#include <fcntl.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>
#include <zmq.hpp>

#include "common/base/random.h"
#include "common/wire/transport.h"
#include "common/wire/wire_codec.h"
#include "learner/service/stats_wire.h"
#include "tests/testing/files.h"
#include "tests/testing/json.h"
#include "tests/testing/process.h"

namespace taxirl {
namespace {

using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;
using std::chrono::seconds;

const std::string kBinaryDir = TAXIRL_BINARY_DIR;
const std::string kLearner = kBinaryDir + "/learner/taxi-learner";
const std::string kWorker = kBinaryDir + "/worker/taxi-worker";
const std::string kTaxi = kBinaryDir + "/deploy/taxi";

using testutil::BackgroundProcess;
using testutil::ReadFile;
using testutil::WaitFor;

// The reports are read with the library that writes them (tests/testing/json.h).
using testutil::JsonField;
using testutil::JsonNumber;

// Asks the learner at `endpoint` for its stats; nullopt when it does not answer in time.
std::optional<wire::StatsReply> QueryStats(const std::string& endpoint) {
  auto client = ConnectZmqClient(endpoint);
  if (!client.ok()) return std::nullopt;
  wire::Envelope envelope;
  envelope.mutable_stats_request();
  if (!(*client)->Send(EncodeEnvelope(&envelope)).ok()) return std::nullopt;
  const auto deadline = Clock::now() + seconds(2);
  while (Clock::now() < deadline) {
    auto frame = (*client)->Receive(milliseconds(100));
    if (!frame.ok()) return std::nullopt;
    if (!frame->has_value()) continue;
    if (DecodeEnvelope(**frame, &envelope).ok() && envelope.has_stats_reply()) {
      return envelope.stats_reply();
    }
  }
  return std::nullopt;
}

// Binds a stand-in learner at `endpoint` that answers nothing, until worker `worker_id`
// asks it to register (true) or `timeout` passes; the endpoint is free again on return.
bool RegisterArrivesAt(const std::string& endpoint, const std::string& worker_id,
                       Clock::duration timeout) {
  auto server = BindZmqServer(endpoint);
  if (!server.ok()) {
    ADD_FAILURE() << "cannot bind the stand-in at " << endpoint << ": "
                  << server.status().message();
    return false;
  }
  const auto deadline = Clock::now() + timeout;
  wire::Envelope envelope;
  while (Clock::now() < deadline) {
    auto message = (*server)->Receive(milliseconds(100));
    if (!message.ok()) return false;
    if (!message->has_value()) continue;
    // Heartbeats come first, while the worker still waits for the Ack of its last push.
    if (DecodeEnvelope((*message)->payload, &envelope).ok() && envelope.has_register_() &&
        envelope.register_().worker_id() == worker_id) {
      return true;
    }
  }
  return false;
}

class DistributedTest : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_FALSE(folder_.empty()); }

  BackgroundProcess* Start(const std::string& program, const std::vector<std::string>& args) {
    std::vector<std::string> argv = {program};
    argv.insert(argv.end(), args.begin(), args.end());
    return processes_.Start(argv);
  }
  BackgroundProcess* StartLearner(std::vector<std::string> args) {
    args.insert(args.end(), {"--bind", endpoint_, "--quiet", "--json", "--progress-interval", "0"});
    return Start(kLearner, args);
  }
  BackgroundProcess* StartWorker(int seed, std::vector<std::string> args = {}) {
    args.insert(args.end(),
                {"--connect", endpoint_, "--seed", std::to_string(seed), "--id",
                 "worker-" + std::to_string(seed), "--quiet", "--json", "--give-up-after", "30"});
    return Start(kWorker, args);
  }
  // Waits until the learner answers and `condition` holds on its stats.
  bool WaitForStats(const std::function<bool(const wire::StatsReply&)>& condition,
                    Clock::duration timeout) {
    return WaitFor(
        [&] {
          auto stats = QueryStats(endpoint_);
          return stats && condition(*stats);
        },
        timeout);
  }

  // A worker that comes after the learner has stopped never hears the stop, so a test
  // that wants every worker to exit by itself first sees them all registered; its limit
  // leaves a run far longer than the workers' start.
  ::testing::AssertionResult EveryWorkerRegistersBeforeTheEnd(int workers) {
    wire::StatsReply last;
    const bool answered = WaitForStats(
        [&](const wire::StatsReply& stats) {
          last = stats;
          return StatsFromWire(stats).workers_seen >= workers || stats.finished();
        },
        seconds(60));
    const int64_t seen = StatsFromWire(last).workers_seen;
    if (answered && seen >= workers) return ::testing::AssertionSuccess();
    return ::testing::AssertionFailure()
           << seen << " of " << workers << " workers registered before the run "
           << (answered ? "ended" : "stopped answering") << "; give it a higher --max-steps";
  }

  testutil::TestProcesses processes_{"distributed"};  // killed and reaped at the end
  const std::filesystem::path folder_ = processes_.folder();
  std::string endpoint_ = "ipc://" + (folder_ / "learner.sock").string();
};

TEST_F(DistributedTest, LearnerAndTwoWorkersSolveClassic) {
  BackgroundProcess* learner =
      StartLearner({"--game", "classic", "--seed", "1", "--max-steps", "600000"});
  BackgroundProcess* a = StartWorker(1);
  BackgroundProcess* b = StartWorker(2);
  ASSERT_TRUE(learner->ExitsCleanly(seconds(120))) << learner->Stderr();
  const std::string report = learner->Stdout();
  EXPECT_EQ(JsonField(report, "solved"), "true") << report;
  EXPECT_EQ(JsonField(report, "stop_reason"), "solved") << report;
  EXPECT_LT(JsonNumber(report, "gap"), 0.01);
  EXPECT_LE(JsonNumber(report, "env_steps"), 600000 + 1000);
  EXPECT_EQ(JsonNumber(report, "workers"), 2);
  // Both workers hear the stop and exit by themselves.
  EXPECT_TRUE(a->ExitsCleanly(seconds(10))) << a->Stderr();
  EXPECT_TRUE(b->ExitsCleanly(seconds(10))) << b->Stderr();
  EXPECT_EQ(JsonField(a->Stdout(), "stop_reason"), "solved");
  EXPECT_GT(JsonNumber(a->Stdout(), "applied"), 0);
}

// With CURVE on, as the deployments run it, a worker trains to
// solved, the health check (taxi status with the status key on the list) answers, and a
// client with a key of its own is refused.
TEST_F(DistributedTest, WithCurveOnAWorkerSolvesTheHealthCheckPassesAndStrangersAreRefused) {
  const std::string keys = (folder_ / "keys").string();
  for (const char* name : {"learner", "worker", "status", "stranger"}) {
    ASSERT_TRUE(Start(kTaxi, {"keygen", "--quiet", "--out", keys, "--name", name})
                    ->ExitsCleanly(seconds(30)));
  }
  const std::string allowed = keys + "/allowed.pub";
  {
    std::ofstream list(allowed);
    for (const char* name : {"worker", "status"}) {
      std::ifstream pub(keys + "/" + name + ".pub");
      list << pub.rdbuf();
    }
  }
  BackgroundProcess* learner =
      StartLearner({"--game", "classic", "--seed", "1", "--max-steps", "600000", "--curve-key",
                    keys + "/learner.key", "--curve-allowed", allowed});
  // The checks first: the learner waits for a worker, so it is still there to be asked.
  const auto status = [&](const std::string& key) {
    return Start(kTaxi, {"status", "--quiet", "--json", "--timeout-ms", "1500", "--connect",
                         endpoint_, "--curve-key", keys + "/" + key + ".key", "--curve-server-key",
                         keys + "/learner.pub"});
  };
  BackgroundProcess* health = status("status");
  ASSERT_TRUE(health->ExitsCleanly(seconds(30))) << health->Stderr();
  EXPECT_EQ(JsonField(health->Stdout(), "game"), "classic") << health->Stdout();
  BackgroundProcess* stranger = status("stranger");
  const std::optional<int> refused = stranger->Wait(seconds(30));
  ASSERT_TRUE(refused.has_value());
  EXPECT_TRUE(WIFEXITED(*refused) && WEXITSTATUS(*refused) == 1) << stranger->Stderr();
  EXPECT_EQ(stranger->Stdout(), "") << "a key not on the list got an answer";
  // The health check counts the stranger's refused handshake, as JSON and as text.
  ASSERT_TRUE(WaitFor(
      [&] {
        BackgroundProcess* again = status("status");
        return again->ExitsCleanly(seconds(30)) &&
               JsonNumber(again->Stdout(), "refused_handshakes") >= 1;
      },
      seconds(30)));
  BackgroundProcess* text = Start(
      kTaxi, {"status", "--quiet", "--timeout-ms", "1500", "--connect", endpoint_, "--curve-key",
              keys + "/status.key", "--curve-server-key", keys + "/learner.pub"});
  ASSERT_TRUE(text->ExitsCleanly(seconds(30))) << text->Stderr();
  EXPECT_THAT(text->Stdout(), ::testing::ContainsRegex("refused [0-9]+ registrations, [1-9][0-9]* "
                                                       "handshakes"))
      << text->Stdout();
  BackgroundProcess* worker = StartWorker(
      1, {"--curve-key", keys + "/worker.key", "--curve-server-key", keys + "/learner.pub"});
  ASSERT_TRUE(learner->ExitsCleanly(seconds(120))) << learner->Stderr();
  const std::string report = learner->Stdout();
  EXPECT_EQ(JsonField(report, "solved"), "true") << report;
  EXPECT_TRUE(worker->ExitsCleanly(seconds(10))) << worker->Stderr();
}

TEST_F(DistributedTest, LateJoinerAndAKilledWorkerStillSolveAndTheCountFollows) {
  // Three passengers, one rollout per push: long enough (~9,000 updates) for the kill and the
  // join to happen mid-run (the default 16 rollouts per push can solve before the join).
  BackgroundProcess* learner =
      StartLearner({"--game", "three", "--seed", "2", "--max-steps", "3000000", "--heartbeat-ms",
                    "100", "--heartbeat-liveness", "3", "--rollouts-per-push", "1"});
  StartWorker(1);
  BackgroundProcess* doomed = StartWorker(2);
  ASSERT_TRUE(WaitForStats([](const auto& s) { return s.workers_alive() == 2; }, seconds(20)));
  ASSERT_TRUE(WaitForStats([](const auto& s) { return s.version() >= 100; }, seconds(60)));
  doomed->Signal(SIGKILL);
  ASSERT_TRUE(doomed->Wait(seconds(10)));
  // Forgotten after heartbeat * liveness of silence, while training goes on.
  ASSERT_TRUE(WaitForStats([](const auto& s) { return s.workers_alive() == 1 && !s.finished(); },
                           seconds(20)));
  StartWorker(3);  // joins late
  ASSERT_TRUE(WaitForStats(
      [](const auto& s) { return s.workers_alive() == 2 && StatsFromWire(s).workers_seen == 3; },
      seconds(20)));
  ASSERT_TRUE(learner->ExitsCleanly(seconds(120))) << learner->Stderr();
  const std::string report = learner->Stdout();
  EXPECT_EQ(JsonField(report, "solved"), "true") << report;
  EXPECT_NE(learner->Stderr().find("worker 'worker-2' silent"), std::string::npos)
      << learner->Stderr();
  EXPECT_NE(learner->Stderr().find("worker 'worker-3' registered"), std::string::npos);
}

// Workers that only act, killed mid-run: the learner forgets the dead one and learns on
// from the other's experience to the end of the run. The run is bounded in seconds, not
// steps: under the sanitizers PPO's learner moves a tenth of its steps.
TEST_F(DistributedTest, AKilledExperienceWorkerIsForgottenAndTheRunGoesOnToItsEnd) {
  for (const char* algorithm : {"impala", "ppo"}) {
    SCOPED_TRACE(algorithm);
    BackgroundProcess* learner = StartLearner(
        {"--algo", algorithm, "--game", "three", "--seed", "2", "--max-steps", "0", "--max-seconds",
         "6", "--stop-when-solved", "no", "--heartbeat-ms", "100", "--heartbeat-liveness", "3"});
    StartWorker(1);
    BackgroundProcess* doomed = StartWorker(2);
    ASSERT_TRUE(WaitForStats([](const auto& s) { return s.workers_alive() == 2; }, seconds(20)));
    ASSERT_TRUE(WaitForStats([](const auto& s) { return s.version() >= 20; }, seconds(60)));
    doomed->Signal(SIGKILL);
    ASSERT_TRUE(doomed->Wait(seconds(10)));
    ASSERT_TRUE(WaitForStats([](const auto& s) { return s.workers_alive() == 1 && !s.finished(); },
                             seconds(20)))
        << "the run ended before the dead worker was forgotten: give it a higher --max-seconds";
    ASSERT_TRUE(learner->ExitsCleanly(seconds(120))) << learner->Stderr();
    const std::string report = learner->Stdout();
    EXPECT_EQ(JsonField(report, "stop_reason"), "max-seconds") << report;
    EXPECT_GT(JsonNumber(report, "updates"), 20) << report;
    EXPECT_NE(learner->Stderr().find("worker 'worker-2' silent"), std::string::npos)
        << learner->Stderr();
  }
}

// The learner killed mid-run: the experience worker reconnects and acts for the next one.
TEST_F(DistributedTest, AnExperienceWorkerRegistersAgainWhenTheLearnerIsKilledAndRestarts) {
  for (const char* algorithm : {"impala", "ppo"}) {
    SCOPED_TRACE(algorithm);
    BackgroundProcess* first = StartLearner(
        {"--algo", algorithm, "--game", "classic", "--max-steps", "0", "--stop-when-solved", "no"});
    BackgroundProcess* worker = StartWorker(1);
    ASSERT_TRUE(WaitForStats([](const auto& s) { return s.version() >= 20; }, seconds(30)));
    first->Signal(SIGKILL);
    ASSERT_TRUE(first->Wait(seconds(10)));
    ASSERT_TRUE(RegisterArrivesAt(endpoint_, "worker-1", seconds(20)));
    BackgroundProcess* second =
        StartLearner({"--algo", algorithm, "--game", "classic", "--max-steps", "50000"});
    ASSERT_TRUE(second->ExitsCleanly(seconds(60))) << second->Stderr();
    EXPECT_GE(JsonNumber(second->Stdout(), "env_steps"), 50000) << second->Stdout();
    EXPECT_EQ(JsonField(second->Stdout(), "algorithm"), algorithm);
    ASSERT_TRUE(worker->ExitsCleanly(seconds(10))) << worker->Stderr();
    EXPECT_EQ(JsonNumber(worker->Stdout(), "registrations"), 2) << worker->Stdout();
  }
}

TEST_F(DistributedTest, MalformedFramesFromAnUnknownPeerAreCountedAndTrainingStillSolves) {
  // The garbage comes first and the workers after it: a run solves classic in well under a
  // second, so garbage sent beside the workers could find the run already over.
  BackgroundProcess* learner =
      StartLearner({"--game", "classic", "--seed", "3", "--max-steps", "800000"});
  ASSERT_TRUE(WaitForStats([](const auto&) { return true; }, seconds(20)));

  zmq::context_t context;
  zmq::socket_t intruder(context, zmq::socket_type::dealer);
  intruder.set(zmq::sockopt::linger, 0);
  intruder.connect(endpoint_);
  auto send = [&](const std::string& bytes) {
    intruder.send(zmq::buffer(bytes), zmq::send_flags::none);
  };
  // Waits for the next answer that is not a heartbeat.
  auto answer = [&]() -> std::optional<wire::Envelope> {
    const auto deadline = Clock::now() + seconds(10);
    while (Clock::now() < deadline) {
      zmq::message_t message;
      intruder.set(zmq::sockopt::rcvtimeo, 100);
      if (!intruder.recv(message)) continue;
      wire::Envelope envelope;
      if (DecodeEnvelope(message.to_string_view(), &envelope).ok() && !envelope.has_heartbeat()) {
        return envelope;
      }
    }
    return std::nullopt;
  };
  int malformed = 0;
  Rng rng(99);
  for (int i = 0; i < 20; ++i) {  // random bytes
    std::string bytes(1 + rng.UniformInt(500), '\0');
    for (char& c : bytes) c = static_cast<char>(rng.UniformInt(256));
    send(bytes);
    auto reply = answer();
    ASSERT_TRUE(reply && reply->has_error()) << "random frame " << i;
    ++malformed;
  }
  for (int i = 0; i < 3; ++i) {  // empty frames
    send("");
    auto reply = answer();
    ASSERT_TRUE(reply && reply->has_error());
    EXPECT_EQ(reply->error().code(), wire::Error::ERROR_MALFORMED);
    ++malformed;
  }
  {  // a large frame within the learner's frame limit (at least 64 KiB): 60 KB of noise
    std::string large(60000, '\0');
    for (char& c : large) c = static_cast<char>(rng.UniformInt(256));
    send(large);
    auto reply = answer();
    ASSERT_TRUE(reply && reply->has_error());
    ++malformed;
  }
  {  // 8 MiB of noise, far over the limit: dropped unread, never answered
    zmq::socket_t flooder(context, zmq::socket_type::dealer);
    flooder.set(zmq::sockopt::linger, 0);
    flooder.set(zmq::sockopt::rcvtimeo, 500);
    flooder.connect(endpoint_);
    std::string huge(8 << 20, '\0');
    for (char& c : huge) c = static_cast<char>(rng.UniformInt(256));
    flooder.send(zmq::buffer(huge), zmq::send_flags::none);
    zmq::message_t message;
    EXPECT_FALSE(flooder.recv(message)) << "an oversized frame was read and answered";
  }
  {  // another protocol version
    wire::Envelope future;
    future.mutable_stats_request();
    future.set_protocol_version(kProtocolVersion + 7);
    std::string bytes;
    future.SerializeToString(&bytes);
    send(bytes);
    auto reply = answer();
    ASSERT_TRUE(reply && reply->has_error());
    EXPECT_EQ(reply->error().code(), wire::Error::ERROR_PROTOCOL_VERSION);
    ++malformed;
  }
  // Registered, then wrong-size and NaN gradients: answered INVALID, counted, not applied.
  wire::Envelope envelope;
  envelope.mutable_register_()->set_worker_id("intruder");
  send(EncodeEnvelope(&envelope));
  auto registered = answer();
  ASSERT_TRUE(registered && registered->has_register_reply());
  const int64_t num_parameters = registered->register_reply().shape().num_parameters();
  for (int64_t size : {num_parameters - 1, num_parameters + 5, num_parameters}) {
    envelope.Clear();
    wire::GradientPush* push = envelope.mutable_gradient_push();
    push->set_worker_id("intruder");
    for (int64_t i = 0; i < size; ++i) push->add_dense(size == num_parameters ? NAN : 0.0f);
    send(EncodeEnvelope(&envelope));
    auto reply = answer();
    ASSERT_TRUE(reply && reply->has_ack());
    EXPECT_EQ(reply->ack().verdict(), wire::Ack::VERDICT_INVALID) << reply->ack().reason();
  }
  auto stats = QueryStats(endpoint_);
  ASSERT_TRUE(stats);  // still serving
  const TrainingStats counted = StatsFromWire(*stats);
  EXPECT_GE(counted.malformed_frames, malformed);
  EXPECT_GE(counted.rejected_invalid, 3);
  EXPECT_EQ(counted.updates, 0);
  intruder.close();

  StartWorker(1);
  StartWorker(2);

  ASSERT_TRUE(learner->ExitsCleanly(seconds(120))) << learner->Stderr();
  const std::string report = learner->Stdout();
  EXPECT_EQ(JsonField(report, "solved"), "true") << report;
  EXPECT_GE(JsonNumber(report, "malformed_frames"), malformed);
  EXPECT_GE(JsonNumber(report, "rejected_invalid"), 3);
}

TEST_F(DistributedTest, StaleGradientsAreRejectedAndCountedOnBothSides) {
  BackgroundProcess* learner = StartLearner({"--game", "classic", "--max-staleness", "0",
                                             "--max-steps", "400000", "--stop-when-solved", "no"});
  BackgroundProcess* a = StartWorker(1);
  BackgroundProcess* b = StartWorker(2);
  ASSERT_TRUE(EveryWorkerRegistersBeforeTheEnd(2));
  ASSERT_TRUE(learner->ExitsCleanly(seconds(120))) << learner->Stderr();
  ASSERT_TRUE(a->ExitsCleanly(seconds(10)));
  ASSERT_TRUE(b->ExitsCleanly(seconds(10)));
  const double learner_count = JsonNumber(learner->Stdout(), "rejected_stale");
  const double worker_count =
      JsonNumber(a->Stdout(), "rejected_stale") + JsonNumber(b->Stdout(), "rejected_stale");
  EXPECT_GT(learner_count, 0) << learner->Stdout();
  // A worker counts each verdict it receives; a last one may be lost to the stop.
  EXPECT_LE(worker_count, learner_count);
  EXPECT_GE(worker_count, learner_count - 2);
}

TEST_F(DistributedTest, LearnerStopsAtItsLimitAndEveryWorkerExitsByItself) {
  // Over TCP on a port the OS picks: the learner logs the endpoint it bound.
  BackgroundProcess* learner =
      Start(kLearner, {"--bind", "tcp://127.0.0.1:*", "--quiet", "--json", "--game", "three",
                       "--max-steps", "1500000", "--stop-when-solved", "no"});
  std::string endpoint;
  ASSERT_TRUE(WaitFor(
      [&] {
        std::smatch match;
        const std::string err = learner->Stderr();
        if (!std::regex_search(err, match,
                               std::regex("listening on (tcp://127\\.0\\.0\\.1:[0-9]+)"))) {
          return false;
        }
        endpoint = match[1].str();
        return true;
      },
      seconds(20)));
  std::vector<BackgroundProcess*> workers;
  for (int seed : {1, 2, 3}) {
    workers.push_back(Start(
        kWorker, {"--connect", endpoint, "--seed", std::to_string(seed), "--quiet", "--json"}));
  }
  endpoint_ = endpoint;
  ASSERT_TRUE(EveryWorkerRegistersBeforeTheEnd(3));
  ASSERT_TRUE(learner->ExitsCleanly(seconds(120))) << learner->Stderr();
  EXPECT_EQ(JsonField(learner->Stdout(), "stop_reason"), "max-steps");
  EXPECT_GE(JsonNumber(learner->Stdout(), "env_steps"), 1500000);
  for (BackgroundProcess* worker : workers) {
    EXPECT_TRUE(worker->ExitsCleanly(seconds(10))) << worker->Stderr();
    EXPECT_EQ(JsonField(worker->Stdout(), "stop_reason"), "max-steps") << worker->Stdout();
  }
}

TEST_F(DistributedTest, WorkerReconnectsAndRegistersAgainWhenTheLearnerRestarts) {
  BackgroundProcess* first =
      StartLearner({"--game", "classic", "--max-steps", "0", "--stop-when-solved", "no"});
  BackgroundProcess* worker = StartWorker(1);
  ASSERT_TRUE(WaitForStats([](const auto& s) { return s.version() >= 20; }, seconds(30)));
  first->Signal(SIGKILL);
  ASSERT_TRUE(first->Wait(seconds(10)));
  // The worker finds the learner silent for its liveness window and reconnects with
  // back-off: a stand-in on the learner's endpoint sees its Register, which a worker sends
  // only on a new connection. A new learner there then gets it registered again.
  ASSERT_TRUE(RegisterArrivesAt(endpoint_, "worker-1", seconds(20)));
  BackgroundProcess* second = StartLearner({"--game", "classic", "--max-steps", "5000"});
  ASSERT_TRUE(second->ExitsCleanly(seconds(60))) << second->Stderr();
  EXPECT_GE(JsonNumber(second->Stdout(), "env_steps"), 5000) << second->Stdout();
  ASSERT_TRUE(worker->ExitsCleanly(seconds(10))) << worker->Stderr();
  EXPECT_EQ(JsonNumber(worker->Stdout(), "registrations"), 2) << worker->Stdout();
  EXPECT_GE(JsonNumber(worker->Stdout(), "reconnects"), 1);
}

TEST_F(DistributedTest, StatusCommandAnswersWhileTheLearnerRunsAndFailsWithoutIt) {
  BackgroundProcess* learner = StartLearner({"--game", "classic", "--max-steps", "0"});
  ASSERT_TRUE(WaitForStats([](const auto&) { return true; }, seconds(20)));
  BackgroundProcess* status = Start(kTaxi, {"status", "--connect", endpoint_, "--json"});
  ASSERT_TRUE(status->ExitsCleanly(seconds(10))) << status->Stderr();
  EXPECT_EQ(JsonField(status->Stdout(), "game"), "classic") << status->Stdout();
  EXPECT_EQ(JsonNumber(status->Stdout(), "workers_alive"), 0);
  learner->Signal(SIGTERM);
  ASSERT_TRUE(learner->ExitsCleanly(seconds(10))) << learner->Stderr();
  EXPECT_EQ(JsonField(learner->Stdout(), "stop_reason"), "interrupted");
  BackgroundProcess* orphan =
      Start(kTaxi, {"status", "--connect", endpoint_, "--timeout-ms", "300"});
  auto exit = orphan->Wait(seconds(10));
  ASSERT_TRUE(exit);
  EXPECT_TRUE(WIFEXITED(*exit) && WEXITSTATUS(*exit) == 1);
}

TEST_F(DistributedTest, A2cOverTheServiceSolvesClassicWithinItsBudget) {
  BackgroundProcess* learner =
      StartLearner({"--algo", "a2c", "--game", "classic", "--seed", "1", "--max-steps", "1500000"});
  StartWorker(1);
  StartWorker(2);
  ASSERT_TRUE(learner->ExitsCleanly(seconds(120))) << learner->Stderr();
  EXPECT_EQ(JsonField(learner->Stdout(), "solved"), "true") << learner->Stdout();
  EXPECT_EQ(JsonField(learner->Stdout(), "algorithm"), "a2c");
}

TEST_F(DistributedTest, VpgOverTheServiceReachesItsGapWithinItsBudget) {
  BackgroundProcess* learner =
      StartLearner({"--algo", "vpg", "--game", "classic", "--seed", "1", "--max-steps", "2000000"});
  StartWorker(1);
  StartWorker(2);
  ASSERT_TRUE(learner->ExitsCleanly(seconds(120))) << learner->Stderr();
  EXPECT_LT(JsonNumber(learner->Stdout(), "gap"), 0.5) << learner->Stdout();
  EXPECT_EQ(JsonField(learner->Stdout(), "algorithm"), "vpg");
}

// The processes the launcher left: with this test process as the subreaper, orphans of
// `taxi` become our children, so any left behind show up here.
std::vector<pid_t> OurChildren() {
  std::vector<pid_t> children;
  for (const auto& entry : std::filesystem::directory_iterator("/proc")) {
    const std::string name = entry.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::istringstream stat(ReadFile(entry.path() / "stat"));
    std::string pid, comm, state;
    pid_t parent = 0;
    stat >> pid >> comm >> state >> parent;
    if (parent == getpid()) children.push_back(std::stoi(pid));
  }
  return children;
}

// The descendants `taxi` runs (learner and workers), while it runs.
std::vector<pid_t> ChildrenOf(pid_t parent) {
  std::vector<pid_t> children;
  for (const auto& entry : std::filesystem::directory_iterator("/proc")) {
    const std::string name = entry.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::istringstream stat(ReadFile(entry.path() / "stat"));
    std::string pid, comm, state;
    pid_t ppid = 0;
    stat >> pid >> comm >> state >> ppid;
    if (ppid == parent) children.push_back(std::stoi(pid));
  }
  return children;
}

// A process's name and niceness, from /proc/<pid>/stat ("" and 0 once it is gone).
struct ProcessPriority {
  std::string name;
  int nice = 0;
};

ProcessPriority PriorityOf(pid_t pid) {
  const std::string stat = ReadFile("/proc/" + std::to_string(pid) + "/stat");
  const size_t open = stat.find('('), close = stat.rfind(')');
  if (open == std::string::npos || close == std::string::npos) return {};
  // After the name: state, ppid, ... ; nice is the 17th of them (proc(5), field 19).
  std::istringstream rest(stat.substr(close + 1));
  std::string field;
  for (int k = 0; k < 17; ++k) rest >> field;
  return {stat.substr(open + 1, close - open - 1), std::stoi(field)};
}

// taxi train runs its workers --worker-nice steps below the learner, which keeps the
// priority taxi train was started with.
TEST_F(DistributedTest, TaxiTrainRunsItsWorkersBelowTheLearnersPriority) {
  ASSERT_EQ(prctl(PR_SET_CHILD_SUBREAPER, 1), 0);
  const int ours = PriorityOf(getpid()).nice;
  const int lowered = std::min(ours + 7, 19);
  BackgroundProcess* taxi =
      Start(kTaxi, {"train", "--workers", "2", "--worker-nice", "7", "--game", "three",
                    "--max-seconds", "100", "--stop-when-solved", "no", "--quiet"});
  // Each worker lowers itself once its options are read: wait until both have.
  ASSERT_TRUE(WaitFor(
      [&] {
        int workers = 0, learners = 0;
        for (pid_t child : ChildrenOf(taxi->pid())) {
          const ProcessPriority priority = PriorityOf(child);
          workers += priority.name == "taxi-worker" && priority.nice == lowered;
          learners += priority.name == "taxi-learner" && priority.nice == ours;
        }
        return workers == 2 && learners == 1;
      },
      seconds(20)))
      << "want 2 workers at niceness " << lowered << " and the learner at " << ours;
  taxi->Signal(SIGINT);
  ASSERT_TRUE(taxi->ExitsCleanly(seconds(30))) << taxi->Stderr();
  EXPECT_TRUE(OurChildren().empty()) << "processes left behind by taxi train after SIGINT";
  prctl(PR_SET_CHILD_SUBREAPER, 0);
}

TEST_F(DistributedTest, TaxiTrainWithWorkersLeavesNoProcessBehind) {
  ASSERT_EQ(prctl(PR_SET_CHILD_SUBREAPER, 1), 0);
  BackgroundProcess* taxi = Start(kTaxi, {"train", "--workers", "2", "--game", "classic", "--seed",
                                          "1", "--max-steps", "600000", "--json", "--quiet"});
  ASSERT_TRUE(taxi->ExitsCleanly(seconds(120))) << taxi->Stderr();
  EXPECT_EQ(JsonField(taxi->Stdout(), "solved"), "true") << taxi->Stdout();
  EXPECT_EQ(JsonNumber(taxi->Stdout(), "workers"), 2);
  EXPECT_TRUE(OurChildren().empty()) << "processes left behind by taxi train";
  prctl(PR_SET_CHILD_SUBREAPER, 0);
}

TEST_F(DistributedTest, TaxiTrainInterruptedWithSigintLeavesNoProcessBehind) {
  ASSERT_EQ(prctl(PR_SET_CHILD_SUBREAPER, 1), 0);
  BackgroundProcess* taxi =
      Start(kTaxi, {"train", "--workers", "2", "--game", "three", "--max-seconds", "100",
                    "--stop-when-solved", "no", "--quiet"});
  // The learner and both workers are running.
  ASSERT_TRUE(WaitFor([&] { return ChildrenOf(taxi->pid()).size() == 3; }, seconds(20)));
  taxi->Signal(SIGINT);
  ASSERT_TRUE(taxi->ExitsCleanly(seconds(30))) << taxi->Stderr();
  EXPECT_NE(taxi->Stdout().find("stopped:        interrupted"), std::string::npos)
      << taxi->Stdout();
  // Zombies of reaped children vanish with waitpid; anything still listed was left behind.
  EXPECT_TRUE(OurChildren().empty()) << "processes left behind by taxi train after SIGINT";
  prctl(PR_SET_CHILD_SUBREAPER, 0);
}

}  // namespace
}  // namespace taxirl
