// Attacks against the built programs: a real taxi-learner on tcp://127.0.0.1 (a port the OS
// picks) and a real taxi-worker, with a hostile client of the test's own next to them: a
// plain cppzmq DEALER that builds proto/taxirl.proto messages by hand (not the worker's
// code). It takes the real worker's id (every 2 ms), pushes a claim of 20,000,000 env steps
// and floods 1e17 gradients; the test asserts that each attack is refused, that the
// learner's counters say so, and that the real worker still trains the classic game to
// solved. A second test floods a solved run with all-ones gradients (and 1e17 ones before
// any real gradient came).
//
// Every process is owned by a BackgroundProcess, killed and reaped also when the test fails;
// waits are polls with a deadline.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <optional>
#include <regex>
#include <string>
#include <thread>
#include <vector>
#include <zmq.hpp>

#include "common/wire/wire_codec.h"
#include "learner/service/stats_wire.h"
#include "proto/taxirl.pb.h"
#include "tests/testing/json.h"
#include "tests/testing/process.h"

namespace taxirl {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;
using std::chrono::seconds;
using testutil::BackgroundProcess;
using testutil::JsonField;
using testutil::WaitFor;

const std::string kBinaryDir = TAXIRL_BINARY_DIR;
const std::string kLearner = kBinaryDir + "/learner/taxi-learner";
const std::string kWorker = kBinaryDir + "/worker/taxi-worker";
const std::string kTaxi = kBinaryDir + "/deploy/taxi";
// The envelope's protocol version: the one constant taken from the project (its codec,
// common/wire/wire_codec.h); every message is built here, field by field.
constexpr uint32_t kProtocol = kProtocolVersion;
// The attacks start once the real worker's gradients have had this many updates: the
// outlier rule (learner/service/push_admission.h) compares a norm with the median of the last
// accepted ones, and needs GradientRule::warmup (16) of them first.
constexpr int64_t kRealUpdatesFirst = 32;

// How many times `text` occurs in `log`.
int Occurrences(const std::string& log, const std::string& text) {
  int count = 0;
  for (size_t at = log.find(text); at != std::string::npos; at = log.find(text, at + 1)) ++count;
  return count;
}

// The hostile peer: one DEALER, messages built field by field.
class HostileClient {
 public:
  explicit HostileClient(const std::string& endpoint)
      : socket_(context_, zmq::socket_type::dealer) {
    socket_.set(zmq::sockopt::linger, 0);
    socket_.set(zmq::sockopt::rcvtimeo, 100);
    socket_.connect(endpoint);
  }

  void Send(wire::Envelope envelope) {
    envelope.set_protocol_version(kProtocol);
    const std::string bytes = envelope.SerializeAsString();
    socket_.send(zmq::buffer(bytes), zmq::send_flags::none);
  }
  // The next message that is not a heartbeat (weights included), within `timeout`.
  std::optional<wire::Envelope> Next(Clock::duration timeout = seconds(10)) {
    const auto deadline = Clock::now() + timeout;
    while (Clock::now() < deadline) {
      zmq::message_t message;
      if (!socket_.recv(message)) continue;
      wire::Envelope envelope;
      if (envelope.ParseFromArray(message.data(), static_cast<int>(message.size())) &&
          !envelope.has_heartbeat()) {
        return envelope;
      }
    }
    return std::nullopt;
  }
  // The next Ack, skipping weights and errors; nullopt at the deadline.
  std::optional<wire::Ack> NextAck() {
    const auto deadline = Clock::now() + seconds(10);
    while (Clock::now() < deadline) {
      auto envelope = Next(deadline - Clock::now());
      if (envelope && envelope->has_ack()) return envelope->ack();
      if (envelope && !envelope->has_weights_reply()) {
        ADD_FAILURE() << "wanted an Ack, got " << envelope->DebugString();
      }
    }
    return std::nullopt;
  }

  static wire::Envelope Register(const std::string& id) {
    wire::Envelope envelope;
    envelope.mutable_register_()->set_worker_id(id);
    return envelope;
  }
  static wire::Envelope Push(const std::string& id, uint64_t version, int64_t num_parameters,
                             float value, int64_t env_steps) {
    wire::Envelope envelope;
    wire::GradientPush* push = envelope.mutable_gradient_push();
    push->set_worker_id(id);
    push->set_version(version);
    push->set_held_version(version);
    for (int64_t i = 0; i < num_parameters; ++i) push->add_dense(value);
    push->mutable_counters()->set_env_steps(env_steps);
    push->mutable_counters()->set_episodes(0);
    push->mutable_counters()->set_sum_of_returns(0.0);
    return envelope;
  }
  static wire::Envelope Heartbeat(const std::string& id) {
    wire::Envelope envelope;
    envelope.mutable_heartbeat()->set_worker_id(id);
    return envelope;
  }
  static wire::Envelope StatsRequest() {
    wire::Envelope envelope;
    envelope.mutable_stats_request();
    return envelope;
  }

 private:
  zmq::context_t context_;
  zmq::socket_t socket_;
};

class HostilePeerProcessTest : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_FALSE(folder_.empty()); }
  BackgroundProcess* Start(const std::vector<std::string>& argv) { return processes_.Start(argv); }
  // Starts a learner of the classic game that neither stops at a step limit nor when
  // solved (every attack then comes while it trains); its endpoint, "" on failure.
  std::string StartLearner(BackgroundProcess** learner, const std::vector<std::string>& more = {}) {
    std::vector<std::string> argv = {kLearner,
                                     "--bind",
                                     "tcp://127.0.0.1:*",
                                     "--quiet",
                                     "--json",
                                     "--progress-interval",
                                     "0",
                                     "--game",
                                     "classic",
                                     "--seed",
                                     "1",
                                     "--max-steps",
                                     "0",
                                     "--stop-when-solved",
                                     "no",
                                     "--run-dir",
                                     (folder_ / "run").string()};
    argv.insert(argv.end(), more.begin(), more.end());
    *learner = Start(argv);
    std::string endpoint;
    WaitFor(
        [&] {
          std::smatch match;
          const std::string err = (*learner)->Stderr();
          if (!std::regex_search(err, match,
                                 std::regex("listening on (tcp://127\\.0\\.0\\.1:[0-9]+)"))) {
            return false;
          }
          endpoint = match[1].str();
          return true;
        },
        seconds(20));
    return endpoint;
  }
  // Registers `client` as `id`: the network's parameter count from the reply, 0 without one.
  static int64_t RegisterHostile(HostileClient* client, const std::string& id) {
    client->Send(HostileClient::Register(id));
    const std::optional<wire::Envelope> reply = client->Next();
    if (!reply || !reply->has_register_reply()) return 0;
    return reply->register_reply().shape().num_parameters();
  }
  // The real worker that trains next to the attacks.
  BackgroundProcess* StartRealWorker(const std::string& endpoint) {
    return Start({kWorker, "--connect", endpoint, "--seed", "1", "--id", "worker-1", "--quiet",
                  "--json", "--give-up-after", "30"});
  }
  // Whether the run's metrics file holds a solved exact check made at `updates` updates or
  // later.
  bool MetricsHaveASolvedCheckFrom(int64_t updates) const {
    std::ifstream metrics(folder_ / "run" / "metrics.jsonl");
    std::string line;
    while (std::getline(metrics, line)) {
      if (JsonField(line, "event") == "check" && JsonField(line, "solved") == "true" &&
          testutil::JsonNumber(line, "updates") >= static_cast<double>(updates)) {
        return true;
      }
    }
    return false;
  }
  // The stats as the learner sends them to anyone who asks.
  std::optional<wire::StatsReply> Stats(HostileClient* client) {
    client->Send(HostileClient::StatsRequest());
    const auto deadline = Clock::now() + seconds(10);
    while (Clock::now() < deadline) {
      auto envelope = client->Next(deadline - Clock::now());
      if (envelope && envelope->has_stats_reply()) return envelope->stats_reply();
    }
    return std::nullopt;
  }

  // Polls the stats until `done` holds for them or `limit` passes, heartbeating as "hostile"
  // so that the client stays registered meanwhile; *stats is the last answer.
  bool StatsUntil(HostileClient* client, const std::function<bool(const wire::StatsReply&)>& done,
                  seconds limit, std::optional<wire::StatsReply>* stats) {
    return WaitFor(
        [&] {
          client->Send(HostileClient::Heartbeat("hostile"));
          *stats = Stats(client);
          return *stats && done(**stats);
        },
        limit);
  }

  testutil::TestProcesses processes_{"hostile"};  // killed and reaped at the end
  const std::filesystem::path folder_ = processes_.folder();
};

TEST_F(HostilePeerProcessTest,
       HugeGradientsImpossibleCountersAndAHijackedIdFailAndTheRealWorkerSolves) {
  BackgroundProcess* learner = nullptr;
  const std::string endpoint = StartLearner(&learner);
  ASSERT_FALSE(endpoint.empty()) << learner->Stderr();
  BackgroundProcess* worker = StartRealWorker(endpoint);

  HostileClient hostile(endpoint);
  const int64_t num_parameters = RegisterHostile(&hostile, "hostile");
  ASSERT_GT(num_parameters, 0);

  // The real worker has trained a little: the learner knows what its gradients look like.
  std::optional<wire::StatsReply> stats;
  ASSERT_TRUE(StatsUntil(
      &hostile,
      [&](const wire::StatsReply& s) { return StatsFromWire(s).updates >= kRealUpdatesFirst; },
      seconds(60), &stats));
  const int64_t attacks_began = StatsFromWire(*stats).updates;

  // The real worker's id, from this connection, every 2 ms.
  std::optional<wire::Envelope> reply;
  int busy = 0;
  for (int i = 0; i < 200; ++i) {
    hostile.Send(HostileClient::Register("worker-1"));
    reply = hostile.Next(seconds(5));
    ASSERT_TRUE(reply) << "no answer to register " << i;
    if (reply->has_error() && reply->error().code() == wire::Error::ERROR_BUSY &&
        reply->error().message().find("in use by a live connection") != std::string::npos) {
      ++busy;
    } else {
      ADD_FAILURE() << "register " << i << " answered with " << reply->DebugString();
    }
    std::this_thread::sleep_for(milliseconds(2));  // the attack's own pace, not a wait
  }
  EXPECT_EQ(busy, 200) << learner->Stderr();

  // Its own id again, from its own connection: allowed (and it stays registered for sure).
  hostile.Send(HostileClient::Register("hostile"));
  reply = hostile.Next();
  ASSERT_TRUE(reply && reply->has_register_reply());

  // One push claiming 20,000,000 env steps.
  stats = Stats(&hostile);
  ASSERT_TRUE(stats);
  hostile.Send(HostileClient::Push("hostile", stats->version(), num_parameters, 0.0f, 20'000'000));
  std::optional<wire::Ack> ack = hostile.NextAck();
  ASSERT_TRUE(ack);
  EXPECT_EQ(ack->verdict(), wire::Ack::VERDICT_INVALID);
  EXPECT_NE(ack->reason().find("env steps"), std::string::npos) << ack->reason();

  // 2,000 gradients of 1e17 (clipped to norm 40 and applied, they would keep a run from
  // ever solving), each from the version the last answer named.
  uint64_t version = ack->version();
  int applied = 0, outliers = 0;
  for (int i = 0; i < 2000; ++i) {
    hostile.Send(HostileClient::Push("hostile", version, num_parameters, 1e17f, 20));
    ack = hostile.NextAck();
    ASSERT_TRUE(ack) << "no answer to push " << i;
    version = ack->version();
    applied += ack->verdict() == wire::Ack::VERDICT_APPLIED;
    outliers += ack->reason().find("x the median") != std::string::npos;
  }
  EXPECT_EQ(applied, 0);
  EXPECT_EQ(outliers, 2000);

  stats = Stats(&hostile);
  ASSERT_TRUE(stats);
  const TrainingStats counted = StatsFromWire(*stats);
  EXPECT_LT(counted.env_steps, 20'000'000);
  EXPECT_GE(counted.rejected_outlier, 2000);
  EXPECT_GE(counted.registrations_refused, 200);

  EXPECT_FALSE(stats->finished()) << "every attack came while the run trained";
  // The real worker trains to solved next to all that. The run has no step limit and does
  // not stop when solved, so that every attack above came while it trained; once the exact
  // check says solved it is interrupted, and reports. The final check comes after a few
  // more updates, which may have moved the policy off solved again (early on it crosses
  // the bar back and forth): the run's record of a solved check is the witness.
  ASSERT_TRUE(StatsUntil(
      &hostile, [&](const wire::StatsReply& s) { return s.solved(); }, seconds(180), &stats))
      << learner->Stderr();
  learner->Signal(SIGINT);
  ASSERT_TRUE(learner->ExitsCleanly(seconds(60))) << learner->Stderr();
  const std::string report = learner->Stdout();
  EXPECT_EQ(JsonField(report, "stop_reason"), "interrupted") << report;
  EXPECT_TRUE(MetricsHaveASolvedCheckFrom(attacks_began)) << report;
  EXPECT_TRUE(worker->ExitsCleanly(seconds(10))) << worker->Stderr();
  EXPECT_EQ(testutil::JsonNumber(worker->Stdout(), "registrations"), 1)
      << "the real worker kept its id: " << worker->Stdout();
}

// 2,000 valid pushes of an all-ones gradient, applied, take a solved classic model (7.93) to
// -200. Their norm is a real gradient's, so the norm rule lets them by; the policy head's
// structure does not (learner/service/push_admission.h). 1e17 gradients, pushed before the real
// worker's first one (no norm history yet: the outlier rule cannot apply), fail the same
// way.
TEST_F(HostilePeerProcessTest, AFloodOfAllOnesGradientsIsRefusedAndTheSolvedModelStaysSolved) {
  BackgroundProcess* learner = nullptr;
  const std::string endpoint = StartLearner(&learner);
  ASSERT_FALSE(endpoint.empty()) << learner->Stderr();
  HostileClient hostile(endpoint);
  const int64_t num_parameters = RegisterHostile(&hostile, "hostile");
  ASSERT_GT(num_parameters, 0);

  // Pushes `count` gradients of `value` everywhere, each from the version the last answer
  // named; returns how many were applied, and counts the structure refusals.
  int implausible = 0;
  auto flood = [&](float value, int count) {
    std::optional<wire::StatsReply> stats = Stats(&hostile);
    EXPECT_TRUE(stats);
    uint64_t version = stats ? stats->version() : 0;
    int applied = 0;
    for (int i = 0; i < count; ++i) {
      hostile.Send(HostileClient::Push("hostile", version, num_parameters, value, 20));
      std::optional<wire::Ack> ack = hostile.NextAck();
      if (!ack) {
        ADD_FAILURE() << "no answer to push " << i;
        break;
      }
      version = ack->version();
      applied += ack->verdict() == wire::Ack::VERDICT_APPLIED;
      implausible += ack->reason().find("not of a softmax policy") != std::string::npos;
    }
    return applied;
  };
  EXPECT_EQ(flood(1e17f, 100), 0) << "1e17 gradients before any real gradient";
  EXPECT_EQ(implausible, 100);

  BackgroundProcess* worker = StartRealWorker(endpoint);
  std::optional<wire::StatsReply> stats;
  ASSERT_TRUE(StatsUntil(
      &hostile, [&](const wire::StatsReply& s) { return s.solved(); }, seconds(180), &stats))
      << learner->Stderr();
  const double solved_score = stats->score();

  EXPECT_EQ(flood(1.0f, 2000), 0) << "all-ones gradients on a solved model";
  EXPECT_EQ(implausible, 2100);
  stats = Stats(&hostile);
  ASSERT_TRUE(stats);
  // Exactly the hostile pushes: not one of the real worker's was taken for implausible.
  const TrainingStats counted = StatsFromWire(*stats);
  EXPECT_EQ(counted.rejected_implausible, 2100);
  EXPECT_EQ(counted.rejected_outlier, 0);
  EXPECT_GE(counted.rejected_invalid, 2100);
  // The health check shows it, as text and as JSON.
  BackgroundProcess* status = Start({kTaxi, "status", "--quiet", "--connect", endpoint});
  ASSERT_TRUE(status->ExitsCleanly(seconds(30))) << status->Stderr();
  EXPECT_THAT(status->Stdout(), HasSubstr("2100 not of a softmax policy"));
  EXPECT_THAT(status->Stdout(), HasSubstr("0 norm outliers"));
  BackgroundProcess* json = Start({kTaxi, "status", "--quiet", "--json", "--connect", endpoint});
  ASSERT_TRUE(json->ExitsCleanly(seconds(30))) << json->Stderr();
  EXPECT_EQ(testutil::JsonNumber(json->Stdout(), "rejected_implausible"), 2100) << json->Stdout();
  EXPECT_GE(testutil::JsonNumber(json->Stdout(), "rejected_invalid"), 2100);

  // The model is solved at an exact check after the flood, the run training on (had the
  // flood been applied, it would sit at -200, unrecovered 9 s later). Not necessarily the
  // very next check: the real worker's own updates move a freshly solved policy across the
  // bar and back, flood or not.
  const int64_t checks_after_flood = StatsFromWire(*stats).evaluations;
  const int64_t updates_after_flood = StatsFromWire(*stats).updates;
  ASSERT_TRUE(StatsUntil(
      &hostile,
      [&](const wire::StatsReply& s) {
        return StatsFromWire(s).evaluations > checks_after_flood && s.solved();
      },
      seconds(60), &stats))
      << "solved at " << solved_score << " before the flood, score now " << stats->score()
      << learner->Stderr();
  EXPECT_FALSE(stats->finished());
  learner->Signal(SIGINT);
  ASSERT_TRUE(learner->ExitsCleanly(seconds(60))) << learner->Stderr();
  EXPECT_TRUE(MetricsHaveASolvedCheckFrom(updates_after_flood)) << learner->Stdout();
  EXPECT_EQ(JsonField(learner->Stdout(), "rejected_implausible"), "2100") << learner->Stdout();
  // And the metrics file's last check.
  std::ifstream metrics(folder_ / "run" / "metrics.jsonl");
  std::string line, last_check;
  while (std::getline(metrics, line)) {
    if (line.find("\"event\":\"check\"") != std::string::npos) last_check = line;
  }
  EXPECT_EQ(JsonField(last_check, "rejected_implausible"), "2100") << last_check;
  // Refusals are logged, at most 10 a second: not 2,100 lines.
  const std::string log = learner->Stderr();
  const int refusal_lines = Occurrences(log, "refused: gradient not of a softmax policy");
  EXPECT_GE(refusal_lines, 1) << log;
  EXPECT_LT(refusal_lines, 500) << "rate-limited";
  EXPECT_TRUE(worker->ExitsCleanly(seconds(10))) << worker->Stderr();
  EXPECT_EQ(testutil::JsonNumber(worker->Stdout(), "rejected_other"), 0)
      << "every real gradient passed: " << worker->Stdout();
}

// Two stale pushes claiming an episode return of 1e308 would, counted before the stale
// check, make every later checkpoint fail ("counters ... inf"). 20,000 registrations of new
// ids, unchecked, would grow the worker table without bound and slow the real worker 6.3x.
// Both fail, next to a real worker that trains to solved.
TEST_F(HostilePeerProcessTest, StaleHugeReturnsAndARegistrationFloodFailAndTheRealWorkerSolves) {
  BackgroundProcess* learner = nullptr;
  const std::string endpoint = StartLearner(&learner);
  ASSERT_FALSE(endpoint.empty()) << learner->Stderr();
  BackgroundProcess* worker = StartRealWorker(endpoint);
  HostileClient hostile(endpoint);
  const int64_t num_parameters = RegisterHostile(&hostile, "hostile");
  ASSERT_GT(num_parameters, 0);

  // Huge returns from stale versions, once the learner is well past max_staleness (16)
  // versions; then the same claim from the current version.
  std::optional<wire::StatsReply> stats;
  ASSERT_TRUE(StatsUntil(
      &hostile, [&](const wire::StatsReply& s) { return s.version() > 40; }, seconds(60), &stats))
      << learner->Stderr();
  const int64_t attacks_began = StatsFromWire(*stats).updates;
  for (uint64_t version : {uint64_t{0}, uint64_t{1}, stats->version()}) {
    wire::Envelope push = HostileClient::Push("hostile", version, num_parameters, 0.0f, 20);
    push.mutable_gradient_push()->mutable_counters()->set_episodes(1);
    push.mutable_gradient_push()->mutable_counters()->set_sum_of_returns(1e308);
    hostile.Send(push);
    std::optional<wire::Ack> ack = hostile.NextAck();
    ASSERT_TRUE(ack) << "no answer to the push from version " << version;
    EXPECT_EQ(ack->verdict(), wire::Ack::VERDICT_INVALID) << ack->reason();
    EXPECT_NE(ack->reason().find("sum of returns"), std::string::npos) << ack->reason();
  }

  // 2,000 registrations of new ids, all sent before any answer is read.
  constexpr int kFakes = 2000;
  for (int i = 0; i < kFakes; ++i) {
    hostile.Send(HostileClient::Register("fake-" + std::to_string(i)));
  }
  int accepted = 0, refused = 0;
  for (int i = 0; i < kFakes; ++i) {
    const std::optional<wire::Envelope> reply = hostile.Next();
    ASSERT_TRUE(reply) << "no answer to registration " << i;
    if (reply->has_register_reply()) {
      ++accepted;
    } else if (reply->has_error() && reply->error().code() == wire::Error::ERROR_BUSY) {
      ++refused;
    } else {
      ADD_FAILURE() << "registration " << i << " answered with " << reply->DebugString();
    }
  }
  // --max-workers 64 by default, the real worker and "hostile" among them.
  EXPECT_LE(accepted, 62);
  EXPECT_EQ(accepted + refused, kFakes);
  stats = Stats(&hostile);
  ASSERT_TRUE(stats);
  EXPECT_LE(stats->workers_alive(), 64);
  EXPECT_GE(StatsFromWire(*stats).registrations_refused, kFakes - 62);

  ASSERT_TRUE(StatsUntil(
      &hostile, [&](const wire::StatsReply& s) { return s.solved(); }, seconds(180), &stats))
      << learner->Stderr();
  learner->Signal(SIGINT);
  ASSERT_TRUE(learner->ExitsCleanly(seconds(60))) << learner->Stderr();
  const std::string report = learner->Stdout();
  EXPECT_TRUE(MetricsHaveASolvedCheckFrom(attacks_began)) << report;
  // Every checkpoint was written, and the last one loads.
  const std::string log = learner->Stderr();
  EXPECT_THAT(log, Not(HasSubstr("checkpoint:"))) << log;
  const std::string checkpoint = JsonField(report, "checkpoint");
  ASSERT_FALSE(checkpoint.empty()) << report;
  BackgroundProcess* eval = Start({kTaxi, "eval", "--quiet", "--checkpoint", checkpoint});
  EXPECT_TRUE(eval->ExitsCleanly(seconds(60))) << eval->Stderr();
  // Refusals are logged rate-limited: not 1,938 lines.
  const int refusal_lines = Occurrences(log, "registration refused");
  EXPECT_GE(refusal_lines, 1) << log;
  EXPECT_LT(refusal_lines, 500) << "rate-limited";
  EXPECT_TRUE(worker->ExitsCleanly(seconds(10))) << worker->Stderr();
}

// An a2c run joined by a peer that registers and only heartbeats must not wait for it at
// every synchronous step (the updates would crawl at one a deadline): the peer is left out
// once, and not waited for again until it pushes.
TEST_F(HostilePeerProcessTest, AnA2cPeerThatOnlyHeartbeatsIsWaitedForOnceNotAtEveryStep) {
  BackgroundProcess* learner = nullptr;
  // At one update per deadline, the 200 updates below would take 400 s.
  const std::string endpoint =
      StartLearner(&learner, {"--algo", "a2c", "--a2c-deadline-ms", "2000"});
  ASSERT_FALSE(endpoint.empty()) << learner->Stderr();
  HostileClient lurker(endpoint);
  ASSERT_GT(RegisterHostile(&lurker, "lurker"), 0);
  BackgroundProcess* worker = StartRealWorker(endpoint);
  // The lurker stays alive (liveness: 4 heartbeats of 250 ms) and never pushes.
  std::optional<wire::StatsReply> stats;
  const auto deadline = Clock::now() + seconds(60);
  while (Clock::now() < deadline) {
    lurker.Send(HostileClient::Heartbeat("lurker"));
    stats = Stats(&lurker);
    ASSERT_TRUE(stats);
    if (StatsFromWire(*stats).updates >= 200) break;
    std::this_thread::sleep_for(milliseconds(100));  // the lurker's heartbeat pace
  }
  EXPECT_GE(StatsFromWire(*stats).updates, 200) << learner->Stderr();
  EXPECT_EQ(stats->workers_alive(), 2) << "the lurker was alive all along";
  learner->Signal(SIGINT);
  ASSERT_TRUE(learner->ExitsCleanly(seconds(60))) << learner->Stderr();
  EXPECT_THAT(learner->Stderr(), HasSubstr("1 workers left out of a2c steps"));
  EXPECT_TRUE(worker->ExitsCleanly(seconds(10))) << worker->Stderr();
}

}  // namespace
}  // namespace taxirl
