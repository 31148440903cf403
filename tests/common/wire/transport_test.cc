// The transport seam: the in-memory fake with its fault switches, and the ZeroMQ
// implementation on real loopback sockets, with and without CURVE.
#include "common/wire/transport.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <pthread.h>
#include <signal.h>
#include <sys/stat.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <thread>
#include <vector>
#include <zmq.hpp>

#include "common/files/key_files.h"
#include "tests/testing/fake_network.h"

namespace taxirl {
namespace {

using std::chrono::milliseconds;
constexpr milliseconds kWait{2000};  // a deadline for what must arrive, never a sleep

// Receives on `server` until a frame comes or the deadline passes.
std::optional<ServerMessage> ReceiveOne(ServerTransport* server, milliseconds timeout = kWait) {
  auto received = server->Receive(timeout);
  EXPECT_TRUE(received.ok()) << received.status().message();
  return received.ok() ? std::move(*received) : std::nullopt;
}

std::optional<std::string> ReceiveOne(ClientTransport* client, milliseconds timeout = kWait) {
  auto received = client->Receive(timeout);
  EXPECT_TRUE(received.ok()) << received.status().message();
  if (!received.ok() || !received->has_value()) return std::nullopt;
  return std::string((*received)->view());
}

std::filesystem::path TempDir(const std::string& name) {
  std::string pattern = (std::filesystem::temp_directory_path() / (name + "-XXXXXX")).string();
  EXPECT_NE(mkdtemp(pattern.data()), nullptr);
  return pattern;
}

TEST(FakeTransport, FramesTravelBothWaysToTheRightPeer) {
  FakeNetwork network;
  auto server = network.Bind();
  auto a = network.Connect();
  auto b = network.Connect();
  ASSERT_TRUE(a->Send("from a").ok());
  ASSERT_TRUE(b->Send("from b").ok());
  auto first = ReceiveOne(server.get());
  auto second = ReceiveOne(server.get());
  ASSERT_TRUE(first && second);
  EXPECT_EQ(first->payload, "from a");
  EXPECT_EQ(second->payload, "from b");
  EXPECT_NE(first->peer, second->peer);
  ASSERT_TRUE(server->Send(second->peer, "to b").ok());
  EXPECT_EQ(ReceiveOne(b.get()), "to b");
  EXPECT_EQ(ReceiveOne(a.get(), milliseconds(0)), std::nullopt);
}

TEST(FakeTransport, SharedFramesReachEveryPeerInOrder) {
  FakeNetwork network;
  auto server = network.Bind();
  auto a = network.Connect();
  ASSERT_TRUE(a->Send("hi").ok());
  auto hello = ReceiveOne(server.get());
  ASSERT_TRUE(hello);
  auto shared = std::make_shared<const std::string>("weights");
  ASSERT_TRUE(server->Send(hello->peer, "ack", SendMore::kYes).ok());
  ASSERT_TRUE(server->SendShared(hello->peer, shared).ok());
  EXPECT_EQ(ReceiveOne(a.get()), "ack");
  EXPECT_EQ(ReceiveOne(a.get()), "weights");
}

TEST(FakeTransport, NothingWaitingIsAnEmptyOptionalNotAnError) {
  FakeNetwork network;
  auto server = network.Bind();
  auto received = server->Receive(milliseconds(0));
  ASSERT_TRUE(received.ok());
  EXPECT_FALSE(received->has_value());
}

TEST(FakeTransport, DropSwitchLosesFrames) {
  FakeNetwork network;
  auto server = network.Bind();
  auto client = network.Connect();
  network.set_faults({.drop_probability = 1.0});
  ASSERT_TRUE(client->Send("lost").ok());
  EXPECT_EQ(ReceiveOne(server.get(), milliseconds(0)), std::nullopt);
  EXPECT_EQ(network.dropped_frames(), 1);
  network.set_faults({});
  ASSERT_TRUE(client->Send("kept").ok());
  EXPECT_EQ(ReceiveOne(server.get())->payload, "kept");
}

TEST(FakeTransport, CorruptSwitchFlipsOneByte) {
  FakeNetwork network;
  auto server = network.Bind();
  auto client = network.Connect();
  network.set_faults({.corrupt_probability = 1.0});
  const std::string sent(64, 'x');
  ASSERT_TRUE(client->Send(sent).ok());
  auto got = ReceiveOne(server.get());
  ASSERT_TRUE(got);
  ASSERT_EQ(got->payload.size(), sent.size());
  int differing = 0;
  for (size_t i = 0; i < sent.size(); ++i) differing += got->payload[i] != sent[i];
  EXPECT_EQ(differing, 1);
  EXPECT_EQ(network.corrupted_frames(), 1);
}

TEST(FakeTransport, DelaySwitchHoldsFramesBack) {
  FakeNetwork network;
  auto server = network.Bind();
  auto client = network.Connect();
  network.set_faults({.delay = milliseconds(200)});
  const auto sent_at = std::chrono::steady_clock::now();
  ASSERT_TRUE(client->Send("late").ok());
  EXPECT_EQ(ReceiveOne(server.get(), milliseconds(0)), std::nullopt);
  auto got = ReceiveOne(server.get());
  ASSERT_TRUE(got);
  EXPECT_GE(std::chrono::steady_clock::now() - sent_at, milliseconds(200));
}

TEST(FakeTransport, ReconnectGetsANewPeerAndDropsQueuedFrames) {
  FakeNetwork network;
  auto server = network.Bind();
  auto client = network.Connect();
  ASSERT_TRUE(client->Send("hello").ok());
  const PeerId old_peer = ReceiveOne(server.get())->peer;
  ASSERT_TRUE(server->Send(old_peer, "queued").ok());
  ASSERT_TRUE(client->Reconnect().ok());
  EXPECT_EQ(ReceiveOne(client.get(), milliseconds(0)), std::nullopt);
  ASSERT_TRUE(client->Send("again").ok());
  EXPECT_NE(ReceiveOne(server.get())->peer, old_peer);
  // Frames for the old peer vanish, as a ROUTER drops frames for a gone connection.
  EXPECT_TRUE(server->Send(old_peer, "nobody").ok());
}

TEST(ZmqTransport, BindsPortZeroAndReadsItBack) {
  auto server = BindZmqServer("tcp://127.0.0.1:*");
  ASSERT_TRUE(server.ok()) << server.status().message();
  const std::string& endpoint = (*server)->endpoint();
  EXPECT_EQ(endpoint.rfind("tcp://127.0.0.1:", 0), 0u);
  EXPECT_NE(endpoint.substr(endpoint.rfind(':') + 1), "*");
  EXPECT_NE(endpoint.substr(endpoint.rfind(':') + 1), "0");
}

TEST(ZmqTransport, RoundTripOverTcpAndIpc) {
  const auto folder = TempDir("taxirl-transport");
  for (const std::string& bind :
       {std::string("tcp://127.0.0.1:*"), "ipc://" + (folder / "s.sock").string()}) {
    auto server = BindZmqServer(bind);
    ASSERT_TRUE(server.ok()) << server.status().message();
    auto client = ConnectZmqClient((*server)->endpoint());
    ASSERT_TRUE(client.ok()) << client.status().message();
    const std::string big(1 << 20, 'b');  // a frame much larger than a socket buffer
    ASSERT_TRUE((*client)->Send(big).ok());
    auto got = ReceiveOne(server->get());
    ASSERT_TRUE(got) << bind;
    EXPECT_EQ(got->payload, big);
    EXPECT_EQ(got->num_frames, 1);
    ASSERT_TRUE((*server)->Send(got->peer, "ack").ok());
    EXPECT_EQ(ReceiveOne(client->get()), "ack");
  }
  std::filesystem::remove_all(folder);
}

// The threads of this process whose name begins with `prefix` (ZeroMQ names its own).
int ThreadsNamed(const std::string& prefix) {
  int count = 0;
  for (const auto& task : std::filesystem::directory_iterator("/proc/self/task")) {
    std::ifstream comm(task.path() / "comm");
    std::string name;
    if (std::getline(comm, name) && name.rfind(prefix, 0) == 0) ++count;
  }
  return count;
}

TEST(ZmqTransport, ServerRunsTheIoThreadsItIsGivenAndServesEveryClient) {
  const int before = ThreadsNamed("ZMQbg/IO/");
  ZmqServerOptions options;
  options.io_threads = 3;
  auto server = BindZmqServer("tcp://127.0.0.1:*", options);
  ASSERT_TRUE(server.ok()) << server.status().message();
  // Each thread names itself as it starts: wait for the names, within the deadline.
  const auto deadline = std::chrono::steady_clock::now() + kWait;
  while (ThreadsNamed("ZMQbg/IO/") - before < 3 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::yield();
  }
  EXPECT_EQ(ThreadsNamed("ZMQbg/IO/") - before, 3);
  // Connections spread over the threads; every client is still answered.
  std::vector<std::unique_ptr<ClientTransport>> clients;
  for (int k = 0; k < 6; ++k) {
    auto client = ConnectZmqClient((*server)->endpoint());
    ASSERT_TRUE(client.ok()) << client.status().message();
    ASSERT_TRUE((*client)->Send("ping " + std::to_string(k)).ok());
    clients.push_back(std::move(*client));
  }
  for (int k = 0; k < 6; ++k) {
    auto got = ReceiveOne(server->get());
    ASSERT_TRUE(got);
    ASSERT_TRUE((*server)->Send(got->peer, "pong for " + std::string(got->payload.view())).ok());
  }
  for (int k = 0; k < 6; ++k) {
    EXPECT_EQ(ReceiveOne(clients[k].get()), "pong for ping " + std::to_string(k));
  }
}

TEST(ZmqTransport, MultipartAndEmptyMessagesAreReportedAsSuch) {
  auto server = BindZmqServer("tcp://127.0.0.1:*");
  ASSERT_TRUE(server.ok());
  zmq::context_t context;
  zmq::socket_t dealer(context, zmq::socket_type::dealer);
  dealer.set(zmq::sockopt::linger, 0);
  dealer.connect((*server)->endpoint());
  dealer.send(zmq::str_buffer("a"), zmq::send_flags::sndmore);
  dealer.send(zmq::str_buffer("b"), zmq::send_flags::sndmore);
  dealer.send(zmq::str_buffer("c"), zmq::send_flags::none);
  auto multipart = ReceiveOne(server->get());
  ASSERT_TRUE(multipart);
  EXPECT_EQ(multipart->num_frames, 3);
  EXPECT_EQ(multipart->payload, "a");
  dealer.send(zmq::str_buffer(""), zmq::send_flags::none);
  auto empty = ReceiveOne(server->get());
  ASSERT_TRUE(empty);
  EXPECT_EQ(empty->num_frames, 1);
  EXPECT_TRUE(empty->payload.empty());
}

TEST(ZmqTransport, SharedFrameOfAMessageOfTwoArrivesAsTwoFramesWithTheSameBytes) {
  auto server = BindZmqServer("tcp://127.0.0.1:*");
  ASSERT_TRUE(server.ok());
  auto a = ConnectZmqClient((*server)->endpoint());
  auto b = ConnectZmqClient((*server)->endpoint());
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_TRUE((*a)->Send("hello a").ok());
  auto from_a = ReceiveOne(server->get());
  ASSERT_TRUE((*b)->Send("hello b").ok());
  auto from_b = ReceiveOne(server->get());
  ASSERT_TRUE(from_a && from_b);
  auto shared = std::make_shared<const std::string>(std::string(100'000, 'w') + "end");
  for (const PeerId& peer : {from_a->peer, from_b->peer}) {
    ASSERT_TRUE((*server)->Send(peer, "head", SendMore::kYes).ok());
    ASSERT_TRUE((*server)->SendShared(peer, shared).ok());
  }
  for (ClientTransport* client : {a->get(), b->get()}) {
    EXPECT_EQ(ReceiveOne(client), "head");
    // The second frame of the message is there at once.
    EXPECT_EQ(ReceiveOne(client, milliseconds(0)), *shared);
  }
}

TEST(ZmqTransport, ClientReconnectsToARestartedServer) {
  const auto folder = TempDir("taxirl-transport");
  const std::string endpoint = "ipc://" + (folder / "r.sock").string();
  auto client = ConnectZmqClient(endpoint);
  ASSERT_TRUE(client.ok());
  {
    auto server = BindZmqServer(endpoint);
    ASSERT_TRUE(server.ok());
    ASSERT_TRUE((*client)->Send("one").ok());
    ASSERT_TRUE(ReceiveOne(server->get()));
  }
  auto server = BindZmqServer(endpoint);
  ASSERT_TRUE(server.ok());
  ASSERT_TRUE((*client)->Reconnect().ok());
  ASSERT_TRUE((*client)->Send("two").ok());
  auto got = ReceiveOne(server->get());
  ASSERT_TRUE(got);
  EXPECT_EQ(got->payload, "two");
  std::filesystem::remove_all(folder);
}

TEST(ZmqTransport, PlainPeersHaveNoKey) {
  auto server = BindZmqServer("tcp://127.0.0.1:*");
  ASSERT_TRUE(server.ok());
  auto client = ConnectZmqClient((*server)->endpoint());
  ASSERT_TRUE(client.ok());
  ASSERT_TRUE((*client)->Send("hello").ok());
  auto got = ReceiveOne(server->get());
  ASSERT_TRUE(got);
  EXPECT_EQ(got->peer_key, "");
}

// A frame over the limit is refused before it is read (the sender's
// connection is dropped); one at the limit passes, and the server goes on serving.
TEST(ZmqTransport, FrameOverTheLimitIsDroppedAndOneWithinItArrives) {
  ZmqServerOptions options;
  options.max_message_bytes = 100000;
  auto server = BindZmqServer("tcp://127.0.0.1:*", options);
  ASSERT_TRUE(server.ok());
  auto big = ConnectZmqClient((*server)->endpoint());
  ASSERT_TRUE(big.ok());
  ASSERT_TRUE((*big)->Send(std::string(100001, 'x')).ok());
  auto fits = ConnectZmqClient((*server)->endpoint());
  ASSERT_TRUE(fits.ok());
  ASSERT_TRUE((*fits)->Send(std::string(100000, 'y')).ok());
  auto got = ReceiveOne(server->get());
  ASSERT_TRUE(got);
  EXPECT_EQ(got->payload.size(), 100000u);
  EXPECT_EQ(got->payload[0], 'y');
  EXPECT_FALSE(ReceiveOne(server->get(), milliseconds(300))) << "the oversized frame arrived";
}

// A signal (the programs' SIGINT and SIGTERM handlers) may interrupt libzmq inside a
// receive as well as inside the poll: either way Receive says "nothing this time", never
// an error. The learner stopped with "Interrupted system call" when SIGINT came during a
// burst of pushes.
TEST(ZmqTransport, SignalsDuringReceivesAreNotErrors) {
  struct sigaction action {};
  action.sa_handler = [](int) {};
  struct sigaction previous {};
  // No SA_RESTART: every interrupted call sees EINTR, as under the programs' handlers.
  ASSERT_EQ(sigaction(SIGUSR1, &action, &previous), 0);
  ZmqServerOptions options;
  options.max_connections = 16;  // the monitor's receive path too
  auto server = BindZmqServer("tcp://127.0.0.1:*", options);
  ASSERT_TRUE(server.ok()) << server.status().message();
  auto client = ConnectZmqClient((*server)->endpoint());
  ASSERT_TRUE(client.ok()) << client.status().message();
  const pthread_t receiver = pthread_self();
  std::atomic<bool> done{false};
  std::thread signaller([&] {
    while (!done) {
      pthread_kill(receiver, SIGUSR1);
      std::this_thread::yield();
    }
  });
  constexpr int kFrames = 500;  // within the send queues (1000): none is dropped
  // The server receives, interrupted, while another thread sends.
  std::thread sender([&] {
    for (int i = 0; i < kFrames; ++i) EXPECT_TRUE((*client)->Send("push").ok());
  });
  int received = 0, errors = 0;
  PeerId peer;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (received < kFrames && std::chrono::steady_clock::now() < deadline) {
    auto message = (*server)->Receive(milliseconds(10));
    if (!message.ok()) {
      ++errors;
    } else if (message->has_value()) {
      peer = (**message).peer;
      ++received;
    }
  }
  sender.join();
  EXPECT_EQ(errors, 0);
  EXPECT_EQ(received, kFrames);
  // The client receives, interrupted, while another thread answers.
  std::thread answerer([&] {
    for (int i = 0; i < kFrames; ++i) EXPECT_TRUE((*server)->Send(peer, "ack").ok());
  });
  received = errors = 0;
  while (received < kFrames && std::chrono::steady_clock::now() < deadline) {
    auto frame = (*client)->Receive(milliseconds(10));
    if (!frame.ok()) {
      ++errors;
    } else if (frame->has_value()) {
      ++received;
    }
  }
  answerer.join();
  done = true;
  signaller.join();
  sigaction(SIGUSR1, &previous, nullptr);
  EXPECT_EQ(errors, 0);
  EXPECT_EQ(received, kFrames);
}

// Connections beyond the cap are closed as they come, the ones open stay.
TEST(ZmqTransport, ConnectionsBeyondTheCapAreClosedAndTheFirstOnesKept) {
  ZmqServerOptions options;
  options.max_connections = 3;
  auto server = BindZmqServer("tcp://127.0.0.1:*", options);
  ASSERT_TRUE(server.ok());
  std::vector<std::unique_ptr<ClientTransport>> clients;
  for (int i = 0; i < 3; ++i) {
    auto client = ConnectZmqClient((*server)->endpoint());
    ASSERT_TRUE(client.ok());
    ASSERT_TRUE((*client)->Send("first " + std::to_string(i)).ok());
    // Each is accepted before the next: the kept ones are the first three.
    ASSERT_TRUE(ReceiveOne(server->get()));
    clients.push_back(std::move(*client));
  }
  EXPECT_EQ((*server)->refused_connections(), 0);
  auto extra = ConnectZmqClient((*server)->endpoint());
  ASSERT_TRUE(extra.ok());
  const auto deadline = std::chrono::steady_clock::now() + kWait;
  while ((*server)->refused_connections() == 0 && std::chrono::steady_clock::now() < deadline) {
    ASSERT_TRUE((*server)->Receive(milliseconds(20)).ok());
  }
  EXPECT_GE((*server)->refused_connections(), 1);
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(clients[i]->Send("still here " + std::to_string(i)).ok());
    auto got = ReceiveOne(server->get());
    ASSERT_TRUE(got) << i;
    EXPECT_THAT(std::string(got->payload.view()), ::testing::StartsWith("still here"));
  }
}

// The count is exact when asked: a client whose frame was received is counted at once (the
// learner's drain ends on a zero count), and one that left is uncounted once its end is seen.
TEST(ZmqTransport, ConnectionsAreCountedAsSoonAsTheirFrameIsReceived) {
  auto uncapped = BindZmqServer("tcp://127.0.0.1:*");
  ASSERT_TRUE(uncapped.ok());
  EXPECT_EQ((*uncapped)->open_connections(), -1);
  ZmqServerOptions options;
  options.max_connections = 64;
  auto server = BindZmqServer("tcp://127.0.0.1:*", options);
  ASSERT_TRUE(server.ok());
  EXPECT_EQ((*server)->open_connections(), 0);
  std::vector<std::unique_ptr<ClientTransport>> clients;
  for (int i = 1; i <= 40; ++i) {
    auto client = ConnectZmqClient((*server)->endpoint());
    ASSERT_TRUE(client.ok());
    ASSERT_TRUE((*client)->Send("hello").ok());
    ASSERT_TRUE(ReceiveOne(server->get()));
    ASSERT_EQ((*server)->open_connections(), i);
    clients.push_back(std::move(*client));
  }
  while (!clients.empty()) {
    clients.pop_back();
    const int left = static_cast<int>(clients.size());
    const auto deadline = std::chrono::steady_clock::now() + kWait;
    while ((*server)->open_connections() != left && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::yield();
    }
    ASSERT_EQ((*server)->open_connections(), left);
  }
}

TEST(FakeTransport, KeysAreSeenAndStrangersRefusedAndCounted) {
  FakeNetwork network;
  auto server = network.Bind();
  network.set_allowed_keys({"friend"});
  auto friendly = network.Connect("friend");
  auto stranger = network.Connect("stranger");
  ASSERT_TRUE(stranger->Send("let me in").ok());
  ASSERT_TRUE(friendly->Send("hello").ok());
  auto got = ReceiveOne(server.get());
  ASSERT_TRUE(got);
  EXPECT_EQ(got->payload, "hello");
  EXPECT_EQ(got->peer_key, "friend");
  EXPECT_FALSE(ReceiveOne(server.get(), milliseconds(50)));
  EXPECT_EQ(server->denied_handshakes(), 1);
  ASSERT_TRUE(stranger->Reconnect().ok());
  EXPECT_EQ(server->denied_handshakes(), 2);
}

TEST(ZmqTransport, BadEndpointIsAnErrorNotACrash) {
  auto server = BindZmqServer("nonsense://where");
  ASSERT_FALSE(server.ok());
  EXPECT_NE(server.status().message().find("nonsense://where"), std::string::npos);
}

class CurveTransport : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!zmq_has("curve")) GTEST_SKIP() << "libzmq built without CURVE";
    auto server = GenerateCurveKeyPair();
    auto allowed = GenerateCurveKeyPair();
    auto stranger = GenerateCurveKeyPair();
    ASSERT_TRUE(server.ok() && allowed.ok() && stranger.ok());
    server_keys_ = *server;
    allowed_keys_ = *allowed;
    stranger_keys_ = *stranger;
  }

  std::unique_ptr<ServerTransport> Bind() {
    ZmqServerOptions options;
    options.security.server_keys = server_keys_;
    options.security.allowed_client_keys = {allowed_keys_.public_key};
    auto server = BindZmqServer("tcp://127.0.0.1:*", options);
    EXPECT_TRUE(server.ok()) << server.status().message();
    return server.ok() ? std::move(*server) : nullptr;
  }

  std::unique_ptr<ClientTransport> Connect(const std::string& endpoint, const CurveKeyPair& keys) {
    auto client = ConnectZmqClient(endpoint, {keys, server_keys_.public_key});
    EXPECT_TRUE(client.ok()) << client.status().message();
    return client.ok() ? std::move(*client) : nullptr;
  }

  CurveKeyPair server_keys_, allowed_keys_, stranger_keys_;
};

TEST_F(CurveTransport, AllowedClientGetsInBothWays) {
  auto server = Bind();
  auto client = Connect(server->endpoint(), allowed_keys_);
  ASSERT_TRUE(client->Send("secret hello").ok());
  auto got = ReceiveOne(server.get());
  ASSERT_TRUE(got);
  EXPECT_EQ(got->payload, "secret hello");
  // The connection's identity is the key it authenticated with.
  EXPECT_EQ(got->peer_key, allowed_keys_.public_key);
  ASSERT_TRUE(server->Send(got->peer, "secret reply").ok());
  EXPECT_EQ(ReceiveOne(client.get()), "secret reply");
  EXPECT_EQ(server->denied_handshakes(), 0);
}

TEST_F(CurveTransport, ClientNotOnTheListIsRefused) {
  auto server = Bind();
  auto stranger = Connect(server->endpoint(), stranger_keys_);
  ASSERT_TRUE(stranger->Send("let me in").ok());
  // The server keeps serving while it refuses: wait until it has refused once.
  const auto deadline = std::chrono::steady_clock::now() + kWait;
  while (server->denied_handshakes() == 0 && std::chrono::steady_clock::now() < deadline) {
    auto got = server->Receive(milliseconds(50));
    ASSERT_TRUE(got.ok());
    EXPECT_FALSE(got->has_value()) << "a refused client's frame was delivered";
  }
  EXPECT_GE(server->denied_handshakes(), 1);
  // An allowed client still gets through afterwards.
  auto friendly = Connect(server->endpoint(), allowed_keys_);
  ASSERT_TRUE(friendly->Send("hello").ok());
  auto got = ReceiveOne(server.get());
  ASSERT_TRUE(got);
  EXPECT_EQ(got->payload, "hello");
}

TEST_F(CurveTransport, PlainClientCannotTalkToACurveServer) {
  auto server = Bind();
  auto plain = ConnectZmqClient(server->endpoint());
  ASSERT_TRUE(plain.ok());
  ASSERT_TRUE((*plain)->Send("plain text").ok());
  EXPECT_EQ(ReceiveOne(server.get(), milliseconds(300)), std::nullopt);
}

TEST(CurveKeys, KeyFilesRoundTripAndSecretIsPrivate) {
  if (!zmq_has("curve")) GTEST_SKIP() << "libzmq built without CURVE";
  const auto folder = TempDir("taxirl-keys");
  auto keys = GenerateCurveKeyPair();
  ASSERT_TRUE(keys.ok());
  ASSERT_TRUE(WriteCurveKeyFiles(folder.string(), "w1", *keys).ok());
  auto pair = ReadCurveKeyPair((folder / "w1.key").string());
  ASSERT_TRUE(pair.ok()) << pair.status().message();
  EXPECT_EQ(pair->public_key, keys->public_key);
  EXPECT_EQ(pair->secret_key, keys->secret_key);
  auto publics = ReadCurvePublicKeys((folder / "w1.pub").string());
  ASSERT_TRUE(publics.ok());
  EXPECT_EQ(*publics, std::vector<std::string>{keys->public_key});
  struct stat info {};
  ASSERT_EQ(stat((folder / "w1.key").c_str(), &info), 0);
  EXPECT_EQ(info.st_mode & 077, 0u) << "the secret key file is readable by others";
  // A public file has no secret key: it is not a key pair.
  EXPECT_FALSE(ReadCurveKeyPair((folder / "w1.pub").string()).ok());
  std::filesystem::remove_all(folder);
}

TEST(CurveKeys, MalformedKeyFileRejectedWithLine) {
  const auto folder = TempDir("taxirl-keys");
  const auto path = folder / "bad.pub";
  std::ofstream(path) << "# comment\npublic-key = too-short\n";
  auto keys = ReadCurvePublicKeys(path.string());
  ASSERT_FALSE(keys.ok());
  EXPECT_NE(keys.status().message().find(":2:"), std::string::npos);
  EXPECT_FALSE(ReadCurvePublicKeys((folder / "missing.pub").string()).ok());
  std::filesystem::remove_all(folder);
}

}  // namespace
}  // namespace taxirl
