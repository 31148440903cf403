// The transport's defences against a hostile peer (frame size, connection count, refused
// handshakes, a network too large for one message, and identity with CURVE), each tried
// against the real programs on loopback with a client of the test's own that speaks the wire
// protocol. Every process is a BackgroundProcess (killed and reaped by its destructor); waits
// poll with a deadline.
#include <arpa/inet.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <regex>
#include <string>
#include <vector>
#include <zmq.hpp>

#include "common/wire/curve_keys.h"
#include "common/wire/transport.h"
#include "common/wire/wire_codec.h"
#include "learner/service/stats_wire.h"
#include "tests/testing/json.h"
#include "tests/testing/process.h"
#include "tests/testing/program.h"

namespace taxirl {
namespace {

namespace fs = std::filesystem;
using std::chrono::milliseconds;
using std::chrono::seconds;
using ::testing::HasSubstr;
using ::testing::Not;
using testutil::BackgroundProcess;
using testutil::JsonField;
using testutil::JsonNumber;
using testutil::kTaxiBinary;
using testutil::ProgramResult;
using testutil::RunProgram;
using testutil::WaitFor;
using Clock = std::chrono::steady_clock;

const std::string kLearner = TAXIRL_BINARY_DIR "/learner/taxi-learner";
const std::string kWorker = TAXIRL_BINARY_DIR "/worker/taxi-worker";
constexpr int kExitUsage = 2;

// Sends `request` and returns the first answer that is not a heartbeat, within `timeout`.
std::optional<wire::Envelope> Ask(ClientTransport* client, wire::Envelope* request,
                                  Clock::duration timeout = seconds(3)) {
  if (!client->Send(EncodeEnvelope(request)).ok()) return std::nullopt;
  const auto deadline = Clock::now() + timeout;
  while (Clock::now() < deadline) {
    auto frame = client->Receive(milliseconds(50));
    if (!frame.ok()) return std::nullopt;
    if (!frame->has_value()) continue;
    wire::Envelope answer;
    if (DecodeEnvelope(**frame, &answer).ok() && !answer.has_heartbeat()) return answer;
  }
  return std::nullopt;
}

std::optional<wire::StatsReply> QueryStats(const std::string& endpoint,
                                           const ClientSecurity& security = {}) {
  auto client = ConnectZmqClient(endpoint, security);
  if (!client.ok()) return std::nullopt;
  wire::Envelope request;
  request.mutable_stats_request();
  auto answer = Ask(client->get(), &request, seconds(2));
  if (!answer || !answer->has_stats_reply()) return std::nullopt;
  return answer->stats_reply();
}

int CountOf(const std::string& text, const std::string& what) {
  int count = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) {
    ++count;
  }
  return count;
}

class TransportDefencesTest : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_FALSE(dir_.empty()); }
  BackgroundProcess* Start(const std::vector<std::string>& argv) { return processes_.Start(argv); }

  // The endpoint a learner bound to tcp://127.0.0.1:* logs, once it has.
  std::string ListeningOn(BackgroundProcess* learner) {
    std::string endpoint;
    WaitFor(
        [&] {
          std::smatch match;
          const std::string err = learner->Stderr();
          if (std::regex_search(err, match,
                                std::regex("listening on (tcp://127\\.0\\.0\\.1:[0-9]+)"))) {
            endpoint = match[1];
          }
          return !endpoint.empty() || learner->Exited();
        },
        seconds(30));
    return endpoint;
  }

  testutil::TestProcesses processes_{"defences"};  // killed and reaped at the end
  const fs::path dir_ = processes_.folder();
};

// With --hidden 4096,4096 every gradient would exceed the frame limit and be dropped with
// the connection, and the run would end with exit 0 and no word why: it is refused at start.
TEST_F(TransportDefencesTest, ANetworkTooLargeForOneMessageIsRefusedAtStart) {
  for (std::vector<std::string> argv :
       {std::vector<std::string>{kLearner, "--bind", "tcp://127.0.0.1:*"},
        std::vector<std::string>{kTaxiBinary, "train", "--workers", "1"}}) {
    argv.insert(argv.end(), {"--quiet", "--game", "classic", "--hidden", "4096,4096"});
    const ProgramResult result = RunProgram(argv, {}, seconds(60));
    EXPECT_EQ(result.exit_code, kExitUsage) << argv[0] << "\n" << result.err;
    EXPECT_THAT(result.err, HasSubstr("network too large for one message: "));
    EXPECT_THAT(result.err, HasSubstr("required <= "));
    EXPECT_THAT(result.err, HasSubstr("use a smaller --hidden"));
  }
}

// The peak resident memory of process `pid`, from /proc (VmHWM), in bytes; -1 if unknown.
int64_t PeakResidentBytes(pid_t pid) {
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(status, line)) {
    if (line.rfind("VmHWM:", 0) == 0) return std::stoll(line.substr(6)) * 1024;
  }
  return -1;
}

// 48 frames of 60 MB on 8 connections, read, would take the learner from 10 MB to 1.85 GB.
// The limit is a few real messages: each frame is refused from its header, unread.
TEST_F(TransportDefencesTest, HugeFramesAreRefusedUnreadAndTheLearnerStaysSmall) {
  const std::string endpoint = "ipc://" + (dir_ / "learner.sock").string();
  BackgroundProcess* learner = Start({kLearner, "--bind", endpoint, "--quiet", "--json",
                                      "--progress-interval", "0", "--game", "classic"});
  ASSERT_TRUE(WaitFor([&] { return QueryStats(endpoint).has_value(); }, seconds(30)))
      << learner->Stderr();
  // One buffer of 60 MB, sent without a copy by every connection.
  static const std::string huge(60'000'000, 'x');
  zmq::context_t context;
  std::vector<zmq::socket_t> connections;
  wire::Envelope request;
  request.mutable_stats_request();
  const std::string stats_request = EncodeEnvelope(&request);
  for (int c = 0; c < 8; ++c) {
    zmq::socket_t& dealer = connections.emplace_back(context, zmq::socket_type::dealer);
    dealer.set(zmq::sockopt::linger, 0);
    dealer.set(zmq::sockopt::rcvtimeo, 100);
    dealer.connect(endpoint);
    for (int f = 0; f < 6; ++f) {
      zmq::message_t frame(const_cast<char*>(huge.data()), huge.size(), nullptr);
      ASSERT_TRUE(dealer.send(frame, zmq::send_flags::none));
    }
    // Behind the huge frames: its answer says they have all been tried (each one cost the
    // connection, and the dealer reconnects to send the next).
    ASSERT_TRUE(dealer.send(zmq::buffer(stats_request), zmq::send_flags::none));
  }
  for (int c = 0; c < 8; ++c) {
    bool answered = false;
    ASSERT_TRUE(WaitFor(
        [&] {
          zmq::message_t answer;
          wire::Envelope envelope;
          answered = connections[c].recv(answer) &&
                     DecodeEnvelope(answer.to_string_view(), &envelope).ok() &&
                     envelope.has_stats_reply();
          return answered || learner->Exited();
        },
        seconds(60)));
    ASSERT_TRUE(answered) << "connection " << c << "\n" << learner->Stderr();
  }
  const int64_t peak = PeakResidentBytes(learner->pid());
  RecordProperty("learner_peak_resident_bytes", std::to_string(peak));
  EXPECT_GT(peak, 0);
  EXPECT_LT(peak, int64_t{150} << 20) << "one huge frame alone is 60 MB";
  EXPECT_TRUE(QueryStats(endpoint).has_value());
  EXPECT_FALSE(learner->Exited());
}

// Identity with CURVE: another allowed key cannot take a live worker's id, and a key not on
// the list is refused, counted in the stats and logged rate-limited.
TEST_F(TransportDefencesTest, WithCurveAnotherKeyCannotTakeAWorkersIdAndStrangersAreCounted) {
  const std::string keys = (dir_ / "keys").string();
  for (const char* name : {"learner", "worker", "hostile", "stranger"}) {
    ASSERT_EQ(RunProgram({kTaxiBinary, "keygen", "--quiet", "--out", keys, "--name", name}, {},
                         seconds(30))
                  .exit_code,
              0);
  }
  {
    std::ofstream list(keys + "/allowed.pub");
    for (const char* name : {"worker", "hostile"}) {
      std::ifstream pub(keys + "/" + name + ".pub");
      list << pub.rdbuf();
    }
  }
  const std::string endpoint = "ipc://" + (dir_ / "learner.sock").string();
  BackgroundProcess* learner =
      Start({kLearner, "--bind", endpoint, "--quiet", "--json", "--progress-interval", "0",
             "--game", "classic", "--seed", "1", "--max-steps", "600000", "--curve-key",
             keys + "/learner.key", "--curve-allowed", keys + "/allowed.pub"});
  auto server_key = ReadCurveKeyPair(keys + "/learner.key");
  auto hostile_keys = ReadCurveKeyPair(keys + "/hostile.key");
  auto stranger_keys = ReadCurveKeyPair(keys + "/stranger.key");
  ASSERT_TRUE(server_key.ok() && hostile_keys.ok() && stranger_keys.ok());
  const ClientSecurity hostile{*hostile_keys, server_key->public_key};

  // A stranger knocks again and again (the learner waits for a worker meanwhile).
  auto stranger = ConnectZmqClient(endpoint, {*stranger_keys, server_key->public_key});
  ASSERT_TRUE(stranger.ok());
  wire::Envelope stats_request;
  stats_request.mutable_stats_request();
  int64_t refused_handshakes = 0;
  ASSERT_TRUE(WaitFor(
      [&] {
        // Unavailable once its connection is refused: the frame has nowhere to go.
        (void)(*stranger)->Send(EncodeEnvelope(&stats_request));
        auto answer = (*stranger)->Receive(milliseconds(20));
        EXPECT_TRUE(answer.ok() && !answer->has_value()) << "a stranger got an answer";
        EXPECT_TRUE((*stranger)->Reconnect().ok());
        auto stats = QueryStats(endpoint, hostile);
        refused_handshakes = stats ? StatsFromWire(*stats).refused_handshakes : 0;
        return refused_handshakes >= 5;
      },
      seconds(60)))
      << learner->Stderr();
  stranger->reset();

  BackgroundProcess* worker =
      Start({kWorker, "--connect", endpoint, "--seed", "1", "--id", "worker-1", "--quiet", "--json",
             "--give-up-after", "30", "--curve-key", keys + "/worker.key", "--curve-server-key",
             keys + "/learner.pub"});
  ASSERT_TRUE(WaitFor(
      [&] {
        auto stats = QueryStats(endpoint, hostile);
        return stats && stats->workers_alive() == 1;
      },
      seconds(30)))
      << learner->Stderr();

  // An allowed but hostile client tries the worker's id in every message that has one.
  auto attacker = ConnectZmqClient(endpoint, hostile);
  ASSERT_TRUE(attacker.ok());
  int refused = 0;
  for (int i = 0; i < 60; ++i) {
    wire::Envelope request;
    switch (i % 3) {
      case 0:
        request.mutable_register_()->set_worker_id("worker-1");
        break;
      case 1:
        request.mutable_heartbeat()->set_worker_id("worker-1");
        break;
      default:
        request.mutable_gradient_push()->set_worker_id("worker-1");
        break;
    }
    auto answer = Ask(attacker->get(), &request);
    ASSERT_TRUE(answer) << "attempt " << i;
    EXPECT_FALSE(answer->has_register_reply()) << "the id was taken over at attempt " << i;
    if (answer->has_stop()) break;  // solved meanwhile: nothing left to take
    ASSERT_TRUE(answer->has_error()) << answer->DebugString();
    EXPECT_EQ(answer->error().code(), wire::Error::ERROR_ID_TAKEN) << answer->error().message();
    refused += answer->error().code() == wire::Error::ERROR_ID_TAKEN;
  }
  EXPECT_GE(refused, 3);

  ASSERT_TRUE(learner->ExitsCleanly(seconds(180))) << learner->Stderr();
  const std::string report = learner->Stdout();
  EXPECT_EQ(JsonField(report, "solved"), "true") << report;
  ASSERT_TRUE(worker->ExitsCleanly(seconds(20))) << worker->Stderr();
  EXPECT_EQ(JsonNumber(worker->Stdout(), "registrations"), 1) << worker->Stdout();
  // Logged: the first refusal, then at most one line per period, each with the count.
  const int lines = CountOf(learner->Stderr(), "refused handshake");
  EXPECT_GE(lines, 1) << learner->Stderr();
  EXPECT_LT(lines, refused_handshakes) << learner->Stderr();
}

// Uncapped, 1,100 idle TCP connections exhaust the descriptors and every checkpoint fails.
// Here the learner runs with a limit of 256 it cannot raise, and 400 idle connections come
// while it trains: the excess is closed as it comes, and every checkpoint is written.
TEST_F(TransportDefencesTest, IdleConnectionsCannotMakeACheckpointFail) {
  const fs::path checkpoint = dir_ / "run.ckpt";
  BackgroundProcess* learner = Start(
      {"/usr/bin/prlimit", "--nofile=256:256", kLearner, "--bind", "tcp://127.0.0.1:*", "--quiet",
       "--json", "--progress-interval", "0", "--game", "classic", "--seed", "1", "--learning-rate",
       "1e-7", "--checkpoint", checkpoint.string(), "--checkpoint-interval", "0.5"});
  const std::string endpoint = ListeningOn(learner);
  ASSERT_FALSE(endpoint.empty()) << learner->Stderr();
  BackgroundProcess* worker = Start({kWorker, "--connect", endpoint, "--seed", "1", "--quiet",
                                     "--json", "--give-up-after", "30"});
  ASSERT_TRUE(WaitFor(
      [&] {
        auto stats = QueryStats(endpoint);
        return stats && StatsFromWire(*stats).env_steps > 0;
      },
      seconds(30)))
      << learner->Stderr();

  const int port = std::stoi(endpoint.substr(endpoint.rfind(':') + 1));
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  std::vector<int> idle;
  for (int i = 0; i < 400; ++i) {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    ASSERT_GE(fd, 0);
    idle.push_back(fd);
    ASSERT_EQ(::connect(fd, reinterpret_cast<const sockaddr*>(&address), sizeof(address)), 0)
        << "connection " << i << ": " << std::strerror(errno) << "\n"
        << learner->Stderr();
  }
  // At that learning rate the run does not solve in the test's time: it is stopped below.
  const auto opened =
      fs::exists(checkpoint) ? fs::last_write_time(checkpoint) : fs::file_time_type::min();
  // A periodic checkpoint written while the connections are held, then the final one.
  EXPECT_TRUE(WaitFor(
      [&] {
        return learner->Exited() ||
               (fs::exists(checkpoint) && fs::last_write_time(checkpoint) > opened);
      },
      seconds(30)))
      << learner->Stderr();
  ASSERT_FALSE(learner->Exited()) << learner->Stderr();
  learner->Signal(SIGTERM);
  const bool finished = learner->ExitsCleanly(seconds(60));
  for (int fd : idle) ::close(fd);
  ASSERT_TRUE(finished) << learner->Stderr();
  EXPECT_TRUE(fs::exists(checkpoint));
  EXPECT_THAT(learner->Stderr(), Not(HasSubstr("Too many open files")));
  EXPECT_THAT(learner->Stderr(), HasSubstr("the most allowed: closed a new one"));
  EXPECT_EQ(JsonField(learner->Stdout(), "checkpoint"), checkpoint.string()) << learner->Stdout();
  EXPECT_TRUE(worker->ExitsCleanly(seconds(20))) << worker->Stderr();
}

}  // namespace
}  // namespace taxirl
