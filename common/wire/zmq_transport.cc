// The ZeroMQ transport: the one adapter that turns libzmq's exceptions into Statuses; the
// server's guard thread, which answers ZAP (checks CURVE clients against the allowed list)
// and closes connections above the cap; received frames handed out in their
// zmq::message_t and shared frames sent zero-copy.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <sys/un.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <set>
#include <string_view>
#include <thread>
#include <zmq.hpp>

#include "common/base/log_limiter.h"
#include "common/wire/transport.h"

namespace taxirl {

namespace {

// ZeroMQ's fixed address of the authentication handler (RFC 27, ZAP).
constexpr const char* kZapEndpoint = "inproc://zeromq.zap.01";
// Where the router's connection events are published (zmq_socket_monitor); one server per
// context, so the name needs no suffix.
constexpr const char* kMonitorEndpoint = "inproc://taxirl.router.monitor";
// Where the serving thread asks its guard thread for the connection count, or tells it to return.
constexpr const char* kGuardControlEndpoint = "inproc://taxirl.guard.control";
// How long the serving thread waits for the guard to count the connections.
constexpr std::chrono::milliseconds kGuardAnswerTimeout{1000};

// A received zmq::message_t as FrameBytes: the message moves to the heap, no byte is copied.
FrameBytes TakeMessage(zmq::message_t* message) {
  auto* owned = new zmq::message_t(std::move(*message));
  return FrameBytes(
      owned, [](void* p) { delete static_cast<zmq::message_t*>(p); },
      std::string_view(static_cast<const char*>(owned->data()), owned->size()));
}

// zmq_msg_init_data's free function for a shared frame: drops the message's reference.
void ReleaseShared(void* /*data*/, void* hint) {
  delete static_cast<std::shared_ptr<const std::string>*>(hint);
}

Status ZmqFailure(const std::string& what, const zmq::error_t& error) {
  return Status::IoError(what + ": " + error.what());
}

int ToMillis(std::chrono::milliseconds timeout) {
  return static_cast<int>(std::clamp<int64_t>(timeout.count(), 0, INT32_MAX));
}

// Waits on a socket's signalling descriptor (ZMQ_FD) for at most `timeout`, as zmq_poll
// would for one socket, without its extra zero-timeout pass and event reads. Valid only
// after a receive found nothing: that receive read the socket's command mailbox, so the
// descriptor becomes readable when the next frame (or another command) arrives. Returns
// false when a signal interrupted the wait: no frame this time, the caller checks its flags.
bool WaitForMailbox(int fd, std::chrono::milliseconds timeout) {
  pollfd item{fd, POLLIN, 0};
  if (::poll(&item, 1, ToMillis(timeout)) >= 0) return true;
  if (errno == EINTR) return false;
  throw zmq::error_t();
}

// Reads the rest of a multipart message after `first`; returns how many frames it had.
int DrainMore(zmq::socket_t& socket) {
  int extra = 0;
  while (socket.get(zmq::sockopt::rcvmore)) {
    zmq::message_t part;
    if (!socket.recv(part, zmq::recv_flags::dontwait)) break;
    ++extra;
  }
  return extra;
}

class ZmqServer final : public ServerTransport {
 public:
  ZmqServer(std::string endpoint, const ZmqServerOptions& options)
      : requested_endpoint_(std::move(endpoint)), options_(options) {}

  Status Open() {
    try {
      // Before the first socket: the context starts its I/O threads with it.
      context_.set(zmq::ctxopt::io_threads, options_.io_threads);
      const ServerSecurity& security = options_.security;
      if (security.server_keys) {
        if (!zmq_has("curve")) {
          return Status::FailedPrecondition("CURVE requested, but libzmq was built without it");
        }
        for (const std::string& key : security.allowed_client_keys) allowed_.insert(key);
        // The handler must be bound before the first handshake can ask it.
        zap_ = zmq::socket_t(context_, zmq::socket_type::rep);
        zap_.set(zmq::sockopt::linger, 0);
        zap_.bind(kZapEndpoint);
      }
      router_ = zmq::socket_t(context_, zmq::socket_type::router);
      router_.set(zmq::sockopt::linger, ToMillis(options_.linger));
      router_.set(zmq::sockopt::maxmsgsize, options_.max_message_bytes);
      router_.set(zmq::sockopt::rcvhwm, options_.receive_high_water_mark);
      if (security.server_keys) {
        router_.set(zmq::sockopt::curve_server, true);
        router_.set(zmq::sockopt::curve_secretkey, security.server_keys->secret_key);
        router_.set(zmq::sockopt::zap_domain, "taxirl");
      }
      if (options_.max_connections > 0) {
        // Monitored before the bind: no connection may be accepted unseen.
        if (zmq_socket_monitor(router_.handle(), kMonitorEndpoint,
                               ZMQ_EVENT_ACCEPTED | ZMQ_EVENT_DISCONNECTED) != 0) {
          throw zmq::error_t();
        }
        monitor_ = zmq::socket_t(context_, zmq::socket_type::pair);
        monitor_.set(zmq::sockopt::linger, 0);
        // Unbounded (0): an event dropped would leave a descriptor uncounted.
        monitor_.set(zmq::sockopt::rcvhwm, 0);
        monitor_.connect(kMonitorEndpoint);
      }
      router_.bind(requested_endpoint_);
      endpoint_ = router_.get(zmq::sockopt::last_endpoint);
      router_fd_ = router_.get(zmq::sockopt::fd);
      if (zap_ || monitor_) {
        guard_control_sender_ = zmq::socket_t(context_, zmq::socket_type::pair);
        guard_control_sender_.set(zmq::sockopt::linger, 0);
        guard_control_sender_.bind(kGuardControlEndpoint);
        guard_control_ = zmq::socket_t(context_, zmq::socket_type::pair);
        guard_control_.set(zmq::sockopt::linger, 0);
        guard_control_.connect(kGuardControlEndpoint);
      }
    } catch (const zmq::error_t& error) {
      return ZmqFailure("cannot bind " + requested_endpoint_, error);
    }
    // From here on the ZAP, monitor and control sockets belong to the guard's thread.
    if (guard_control_) guard_ = std::thread([this] { Guard(); });
    return Status::Ok();
  }

  ~ZmqServer() override {
    if (!guard_.joinable()) return;
    try {
      guard_control_sender_.send(zmq::str_buffer(""), zmq::send_flags::none);
    } catch (const zmq::error_t& error) {
      spdlog::error("{}: cannot stop the guard thread: {}", endpoint_, error.what());
      std::terminate();  // joining would wait for ever
    }
    guard_.join();
  }

  const std::string& endpoint() const override { return endpoint_; }

  Result<std::optional<ServerMessage>> Receive(std::chrono::milliseconds timeout) override {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    try {
      // Frames already queued are taken without a poll: the learner drains a burst of
      // pushes with one wake-up.
      if (auto message = TryReceive(); message) return message;
      if (timeout.count() <= 0) return std::optional<ServerMessage>();
      while (true) {
        const auto left = std::max(std::chrono::ceil<std::chrono::milliseconds>(
                                       deadline - std::chrono::steady_clock::now()),
                                   std::chrono::milliseconds(0));
        if (!WaitForMailbox(router_fd_, left)) return std::optional<ServerMessage>();
        if (auto message = TryReceive(); message) return message;
        if (std::chrono::steady_clock::now() >= deadline) return std::optional<ServerMessage>();
      }
    } catch (const zmq::error_t& error) {
      // A signal (SIGINT, SIGTERM) interrupts the wait or a receive (libzmq reads its
      // command mailbox inside recv too): no message this time; the caller checks its flags.
      if (error.num() == EINTR) return std::optional<ServerMessage>();
      return ZmqFailure("receive on " + endpoint_, error);
    }
  }

  Status Send(const PeerId& peer, std::string_view payload, SendMore more) override {
    try {
      // Without ROUTER_MANDATORY a frame for a vanished peer is dropped, as promised.
      if (!SendPeer(peer)) return Status::Ok();
      continuing_ = more == SendMore::kYes;
      if (!router_.send(zmq::buffer(payload), Flags(more))) return Status::Ok();
    } catch (const zmq::error_t& error) {
      return ZmqFailure("send on " + endpoint_, error);
    }
    return Status::Ok();
  }

  Status SendShared(const PeerId& peer, const std::shared_ptr<const std::string>& frame,
                    SendMore more) override {
    try {
      if (!SendPeer(peer)) return Status::Ok();
      continuing_ = more == SendMore::kYes;
      // The message holds its own reference to the frame until libzmq has sent it.
      auto* reference = new std::shared_ptr<const std::string>(frame);
      zmq::message_t message(const_cast<char*>(frame->data()), frame->size(), &ReleaseShared,
                             reference);
      if (!router_.send(message, Flags(more))) return Status::Ok();
    } catch (const zmq::error_t& error) {
      return ZmqFailure("send on " + endpoint_, error);
    }
    return Status::Ok();
  }

  int64_t denied_handshakes() const override { return denied_.load(); }
  int64_t refused_connections() const override { return refused_connections_.load(); }
  // Asks the guard thread, which first takes every connection event queued. libzmq queues a
  // connection's "accepted" event before it reads the connection's first frame, so a peer
  // whose frame was received is counted (a count kept by the guard as events came could
  // lag behind it). -1 when the guard does not answer: the caller cannot rely on a count.
  int open_connections() override {
    if (options_.max_connections <= 0) return -1;
    try {
      const uint64_t question = ++count_questions_;
      guard_control_sender_.send(zmq::buffer(&question, sizeof(question)), zmq::send_flags::none);
      const auto deadline = std::chrono::steady_clock::now() + kGuardAnswerTimeout;
      zmq::pollitem_t item{guard_control_sender_.handle(), 0, ZMQ_POLLIN, 0};
      while (true) {
        const auto left = std::chrono::ceil<std::chrono::milliseconds>(
            deadline - std::chrono::steady_clock::now());
        if (left.count() <= 0 || zmq::poll(&item, 1, left) <= 0) return -1;
        zmq::message_t answer;
        if (!guard_control_sender_.recv(answer, zmq::recv_flags::dontwait)) continue;
        uint64_t answered;
        int count;
        if (answer.size() != sizeof(answered) + sizeof(count)) continue;
        std::memcpy(&answered, answer.data(), sizeof(answered));
        std::memcpy(&count, static_cast<const char*>(answer.data()) + sizeof(answered),
                    sizeof(count));
        // An answer to an earlier question that timed out is skipped.
        if (answered == question) return count;
      }
    } catch (const zmq::error_t& error) {
      if (error.num() != EINTR) {
        spdlog::error("{}: cannot count connections: {}", endpoint_, error.what());
      }
    }
    return -1;
  }

 private:
  static zmq::send_flags Flags(SendMore more) {
    return more == SendMore::kYes ? zmq::send_flags::sndmore | zmq::send_flags::dontwait
                                  : zmq::send_flags::dontwait;
  }

  // The routing frame, unless the previous frame said more of its message follows.
  bool SendPeer(const PeerId& peer) {
    if (continuing_) return true;
    return router_.send(zmq::buffer(peer), zmq::send_flags::sndmore | zmq::send_flags::dontwait)
        .has_value();
  }

  // One message if one is queued: [routing id][payload][extra frames...].
  std::optional<ServerMessage> TryReceive() {
    zmq::message_t identity;
    if (!router_.recv(identity, zmq::recv_flags::dontwait)) return std::nullopt;
    ServerMessage message;
    message.peer.assign(static_cast<const char*>(identity.data()), identity.size());
    if (!router_.get(zmq::sockopt::rcvmore)) {
      message.num_frames = 0;
      return message;
    }
    zmq::message_t payload;
    if (!router_.recv(payload, zmq::recv_flags::dontwait)) return std::nullopt;
    // The ZAP handler named the connection by its key (below); only CURVE has one.
    if (zap_) {
      const char* key = zmq_msg_gets(payload.handle(), "User-Id");
      if (key != nullptr) message.peer_key = key;
    }
    message.payload = TakeMessage(&payload);
    message.num_frames = 1 + DrainMore(router_);
    return message;
  }

  // One ZAP request (RFC 27): version, request id, domain, address, identity, mechanism,
  // then for CURVE the client's 32-byte public key. 200 lets the client in, 400 refuses.
  void AnswerZap() {
    std::vector<zmq::message_t> request;
    do {
      zmq::message_t part;
      if (!zap_.recv(part, zmq::recv_flags::dontwait)) return;
      request.push_back(std::move(part));
    } while (zap_.get(zmq::sockopt::rcvmore));
    if (request.size() < 6) return;  // not a ZAP request; libzmq never sends one
    std::string key;
    if (request[5].to_string_view() == "CURVE" && request.size() >= 7 &&
        request[6].size() == kBinaryKeyLength) {
      char z85[kZ85KeyLength + 1];
      zmq_z85_encode(z85, static_cast<const uint8_t*>(request[6].data()), kBinaryKeyLength);
      key.assign(z85, kZ85KeyLength);
    }
    const bool allowed = !key.empty() && allowed_.count(key) > 0;
    if (!allowed) CountRefused(request[3].to_string(), key);
    const std::string code = allowed ? "200" : "400";
    const std::string text = allowed ? "OK" : "client key not on the allowed list";
    zap_.send(zmq::str_buffer("1.0"), zmq::send_flags::sndmore);
    zap_.send(request[1], zmq::send_flags::sndmore);
    zap_.send(zmq::buffer(code), zmq::send_flags::sndmore);
    zap_.send(zmq::buffer(text), zmq::send_flags::sndmore);
    // The user id becomes every message's "User-Id" property: the worker's identity.
    zap_.send(zmq::buffer(allowed ? key : std::string()), zmq::send_flags::sndmore);
    zap_.send(zmq::str_buffer(""), zmq::send_flags::none);  // metadata
  }

  // The guard thread: answers ZAP requests and takes the monitor's connection events as
  // they come, so the serving thread waits on the router alone, and a burst of connections
  // is closed even while it is busy (an exact check, a checkpoint write).
  void Guard() {
    // Signals go to the serving thread, whose wait they interrupt.
    sigset_t all;
    sigfillset(&all);
    pthread_sigmask(SIG_BLOCK, &all, nullptr);
    while (true) {
      zmq::pollitem_t items[3] = {{guard_control_.handle(), 0, ZMQ_POLLIN, 0}};
      int count = 1, zap_item = -1, monitor_item = -1;
      if (zap_) {
        zap_item = count;
        items[count++] = {zap_.handle(), 0, ZMQ_POLLIN, 0};
      }
      if (monitor_) {
        monitor_item = count;
        items[count++] = {monitor_.handle(), 0, ZMQ_POLLIN, 0};
      }
      try {
        zmq::poll(items, count, std::chrono::milliseconds(-1));
        if ((items[0].revents & ZMQ_POLLIN) && !AnswerControl()) return;
        if (zap_item >= 0 && (items[zap_item].revents & ZMQ_POLLIN)) AnswerZap();
        if (monitor_item >= 0 && (items[monitor_item].revents & ZMQ_POLLIN)) {
          TakeConnectionEvents();
        }
      } catch (const zmq::error_t& error) {
        if (error.num() == EINTR) continue;
        if (error.num() != ETERM) spdlog::error("{}: guard thread: {}", endpoint_, error.what());
        return;
      }
    }
  }

  // A question from the serving thread (a number: how many connections are open?) is
  // answered with the number and the count; anything else is the stop signal.
  bool AnswerControl() {
    zmq::message_t message;
    if (!guard_control_.recv(message, zmq::recv_flags::dontwait)) return true;
    uint64_t question;
    if (message.size() != sizeof(question)) return false;
    std::memcpy(&question, message.data(), sizeof(question));
    if (monitor_) TakeConnectionEvents();
    const int count = static_cast<int>(connections_.size());
    char answer[sizeof(question) + sizeof(count)];
    std::memcpy(answer, &question, sizeof(question));
    std::memcpy(answer + sizeof(question), &count, sizeof(count));
    guard_control_.send(zmq::buffer(answer, sizeof(answer)), zmq::send_flags::none);
    return true;
  }

  // The monitor's events: [event id (uint16) and value (uint32)][endpoint]. For accepted and
  // disconnected connections the value is the connection's file descriptor.
  void TakeConnectionEvents() {
    while (true) {
      zmq::message_t event;
      if (!monitor_.recv(event, zmq::recv_flags::dontwait)) return;
      zmq::message_t address;
      if (monitor_.get(zmq::sockopt::rcvmore)) (void)monitor_.recv(address);
      if (event.size() < 6) continue;
      uint16_t id;
      uint32_t value;
      std::memcpy(&id, event.data(), sizeof(id));
      std::memcpy(&value, static_cast<const char*>(event.data()) + 2, sizeof(value));
      const int fd = static_cast<int>(value);
      if (id == ZMQ_EVENT_DISCONNECTED) {
        connections_.erase(fd);
      } else if (id == ZMQ_EVENT_ACCEPTED) {
        connections_.insert(fd);
        if (static_cast<int>(connections_.size()) > options_.max_connections) RefuseConnection(fd);
      }
    }
  }

  // Closes the connection just accepted on `fd`: shutting it down makes libzmq see its end
  // and release the descriptor itself. The descriptor is checked to still be a connection
  // of this endpoint (not a file or a listening socket that took its number meanwhile).
  void RefuseConnection(int fd) {
    int listening = 1;
    socklen_t length = sizeof(listening);
    sockaddr_storage local{};
    socklen_t local_length = sizeof(local);
    if (::getsockopt(fd, SOL_SOCKET, SO_ACCEPTCONN, &listening, &length) != 0 || listening ||
        ::getsockname(fd, reinterpret_cast<sockaddr*>(&local), &local_length) != 0 ||
        !IsOurAddress(local)) {
      return;
    }
    ::shutdown(fd, SHUT_RDWR);
    const int64_t refused = ++refused_connections_;
    if (!refused_connections_log_.Allow(std::chrono::steady_clock::now())) return;
    spdlog::warn(fmt::runtime("{}: {} connections open, the most allowed: closed a new one; {} "
                              "closed so far"),
                 endpoint_, connections_.size() - 1, refused);
  }

  // Whether a socket's local address is this server's endpoint: its TCP port, or for ipc
  // its path.
  bool IsOurAddress(const sockaddr_storage& local) const {
    const std::string_view endpoint = endpoint_;
    if (local.ss_family == AF_INET || local.ss_family == AF_INET6) {
      const size_t colon = endpoint.rfind(':');
      if (!endpoint.starts_with("tcp://") || colon == std::string_view::npos) return false;
      const uint16_t port = ntohs(local.ss_family == AF_INET
                                      ? reinterpret_cast<const sockaddr_in&>(local).sin_port
                                      : reinterpret_cast<const sockaddr_in6&>(local).sin6_port);
      return endpoint.substr(colon + 1) == std::to_string(port);
    }
    if (local.ss_family == AF_UNIX) {
      const auto& unix_address = reinterpret_cast<const sockaddr_un&>(local);
      return endpoint.starts_with("ipc://") &&
             endpoint.substr(6) == std::string_view(unix_address.sun_path);
    }
    return false;
  }

  // Counts a refused handshake; logs the first, then the count at most once per period.
  void CountRefused(const std::string& address, const std::string& key) {
    const int64_t denied = ++denied_;
    if (!refused_handshakes_log_.Allow(std::chrono::steady_clock::now())) return;
    spdlog::warn(fmt::runtime("{}: refused handshake from {} (key {}): not on the allowed "
                              "list; {} refused so far"),
                 endpoint_, address.empty() ? "an unknown address" : address,
                 key.empty() ? "none" : key, denied);
  }

  std::string requested_endpoint_;
  ZmqServerOptions options_;
  std::set<std::string> allowed_;
  // Declared first, destroyed last: sockets close before their context.
  zmq::context_t context_;
  zmq::socket_t router_;
  int router_fd_ = -1;  // signals the router's mailbox (ZMQ_FD)
  std::string endpoint_;
  // The guard thread's: the ZAP handler (CURVE only), the router's connection events
  // (max_connections only) and the serving thread's questions and stop, with what they keep.
  zmq::socket_t zap_;
  zmq::socket_t monitor_;
  zmq::socket_t guard_control_;
  std::set<int> connections_;  // the open connections' descriptors
  // The first of each, then the running count at most once per kRefusedLogPeriod.
  LogLimiter refused_connections_log_{kRefusedLogPeriod, 1};
  LogLimiter refused_handshakes_log_{kRefusedLogPeriod, 1};
  // Read by the serving thread.
  std::atomic<int64_t> refused_connections_{0};
  std::atomic<int64_t> denied_{0};
  zmq::socket_t guard_control_sender_;  // the serving thread's end: questions and the stop
  uint64_t count_questions_ = 0;        // numbers the questions, to match their answers
  std::thread guard_;
  bool continuing_ = false;  // the last frame sent said more of its message follows
};

class ZmqClient final : public ClientTransport {
 public:
  ZmqClient(std::string endpoint, ClientSecurity security)
      : endpoint_(std::move(endpoint)), security_(std::move(security)) {}

  Status Open() {
    try {
      dealer_ = zmq::socket_t(context_, zmq::socket_type::dealer);
      // Frames queued for a learner that is gone are worthless after a reconnect.
      dealer_.set(zmq::sockopt::linger, 0);
      // A worker started beside its learner connects as soon as the learner listens:
      // ZeroMQ's default retries every 100 ms. Later tries back off to a second.
      dealer_.set(zmq::sockopt::reconnect_ivl, 10);
      dealer_.set(zmq::sockopt::reconnect_ivl_max, 1000);
      if (security_.client_keys) {
        dealer_.set(zmq::sockopt::curve_serverkey, security_.server_public_key);
        dealer_.set(zmq::sockopt::curve_publickey, security_.client_keys->public_key);
        dealer_.set(zmq::sockopt::curve_secretkey, security_.client_keys->secret_key);
      }
      dealer_.connect(endpoint_);
      dealer_fd_ = dealer_.get(zmq::sockopt::fd);
    } catch (const zmq::error_t& error) {
      return ZmqFailure("cannot connect to " + endpoint_, error);
    }
    return Status::Ok();
  }

  Result<std::optional<FrameBytes>> Receive(std::chrono::milliseconds timeout) override {
    try {
      zmq::message_t payload;
      // A frame already queued (the weights right behind their Ack) needs no wait.
      if (!ReceiveWithin(timeout, &payload)) return std::optional<FrameBytes>();
      // The next frame of a message of several comes with the next call, at once.
      return std::optional<FrameBytes>(TakeMessage(&payload));
    } catch (const zmq::error_t& error) {
      // Interrupted by a signal, in the poll or the receive: no frame this time.
      if (error.num() == EINTR) return std::optional<FrameBytes>();
      return ZmqFailure("receive from " + endpoint_, error);
    }
  }

  Status Send(std::string_view payload) override {
    try {
      if (!dealer_.send(zmq::buffer(payload), zmq::send_flags::dontwait)) {
        return Status::Unavailable("send queue to " + endpoint_ + " is full");
      }
    } catch (const zmq::error_t& error) {
      return ZmqFailure("send to " + endpoint_, error);
    }
    return Status::Ok();
  }

  Status Reconnect() override {
    try {
      dealer_.close();
    } catch (const zmq::error_t& error) {
      return ZmqFailure("close connection to " + endpoint_, error);
    }
    return Open();
  }

 private:
  // A queued frame, or the first to come within `timeout`; false when none came (or a
  // signal interrupted the wait).
  bool ReceiveWithin(std::chrono::milliseconds timeout, zmq::message_t* payload) {
    if (dealer_.recv(*payload, zmq::recv_flags::dontwait)) return true;
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (true) {
      const auto left =
          std::chrono::ceil<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0 || !WaitForMailbox(dealer_fd_, left)) return false;
      // A command that is not a frame (a pipe attached) wakes the wait too.
      if (dealer_.recv(*payload, zmq::recv_flags::dontwait)) return true;
    }
  }

  std::string endpoint_;
  ClientSecurity security_;
  zmq::context_t context_;
  zmq::socket_t dealer_;
  int dealer_fd_ = -1;  // signals the dealer's mailbox (ZMQ_FD)
};

}  // namespace

Result<std::unique_ptr<ServerTransport>> BindZmqServer(const std::string& endpoint,
                                                       const ZmqServerOptions& options) {
  auto server = std::make_unique<ZmqServer>(endpoint, options);
  if (Status status = server->Open(); !status.ok()) return status;
  return std::unique_ptr<ServerTransport>(std::move(server));
}

Result<std::unique_ptr<ClientTransport>> ConnectZmqClient(const std::string& endpoint,
                                                          const ClientSecurity& security) {
  if (security.client_keys.has_value() != !security.server_public_key.empty()) {
    return Status::InvalidArgument(
        "CURVE needs both the client key pair and the server's public key, got only one");
  }
  if (security.client_keys && !zmq_has("curve")) {
    return Status::FailedPrecondition("CURVE requested, but libzmq was built without it");
  }
  auto client = std::make_unique<ZmqClient>(endpoint, security);
  if (Status status = client->Open(); !status.ok()) return status;
  return std::unique_ptr<ClientTransport>(std::move(client));
}

}  // namespace taxirl
