// The transport seam: how the learner and the workers move frames (SPEC 6).
//
// The learner's and the worker's logic talk only to these two small interfaces; one frame
// is one serialized wire message (proto/taxirl.proto), never interpreted here. The ZeroMQ
// implementation (BindZmqServer / ConnectZmqClient, common/wire/zmq_transport.cc) is a ROUTER
// on the learner and a DEALER on each worker, optionally authenticated and encrypted with
// CURVE (keys: common/wire/curve_keys.h); it is the only place in taxirl that includes ZeroMQ.
// Tests use an in-memory fake with fault switches (tests/testing/fake_network.h).
// "Nothing arrived in time" is an empty optional, not an error; a Status is returned only
// when the transport itself failed.
//
// Received bytes are handed out without a copy (FrameBytes holds the transport's own
// buffer), and a frame sent to many peers can be shared (SendShared): the learner's
// weights go out once per version, whatever the number of workers.
//
// Thread safety: a transport object is used by one thread at a time (ZeroMQ sockets are
// not thread-safe). The ZeroMQ server keeps a guard thread of its own, which answers CURVE
// handshakes and closes connections above max_connections, so that the serving thread
// waits on the router alone and a connection burst is closed while it is busy.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "common/base/status.h"
#include "common/wire/curve_keys.h"

namespace taxirl {

// The address of one connected client on the server side (a ROUTER routing id): opaque
// bytes, new for every connection, so a reconnecting worker gets a new one.
using PeerId = std::string;

// The bytes of one received frame, owned without a copy: a ZeroMQ message's own buffer, or
// a string. Move-only; the bytes live as long as this object.
class FrameBytes {
 public:
  FrameBytes() = default;
  explicit FrameBytes(std::string bytes)
      : FrameBytes(new std::string(std::move(bytes)), &DeleteString, {}) {
    view_ = *static_cast<const std::string*>(owner_.get());
  }
  // Takes `owner`, which keeps `bytes` alive until `release(owner)`.
  FrameBytes(void* owner, void (*release)(void*), std::string_view bytes)
      : owner_(owner, release), view_(bytes) {}

  std::string_view view() const { return view_; }
  operator std::string_view() const { return view_; }  // NOLINT: a frame is its bytes
  const char* data() const { return view_.data(); }
  size_t size() const { return view_.size(); }
  bool empty() const { return view_.empty(); }
  char operator[](size_t i) const { return view_[i]; }
  friend bool operator==(const FrameBytes& a, std::string_view b) { return a.view_ == b; }

 private:
  static void NoRelease(void*) {}
  static void DeleteString(void* owned) { delete static_cast<std::string*>(owned); }
  std::unique_ptr<void, void (*)(void*)> owner_{nullptr, &NoRelease};
  std::string_view view_;
};

// Whether more frames of the same message follow a frame being sent. A message of several
// frames arrives at once: the Ack and the weights behind it cost the worker one wake-up.
enum class SendMore { kNo, kYes };

struct ServerMessage {
  PeerId peer;
  // With CURVE, the Z85 public key the peer's connection authenticated with: its identity,
  // which no other client can present. Empty without CURVE.
  std::string peer_key;
  FrameBytes payload;  // the first payload frame
  // Payload frames the peer sent as one message; the protocol allows exactly 1, so any
  // other count is a malformed message (the extra frames are read and discarded).
  int num_frames = 1;
};

// The learner's side: many clients, one endpoint.
class ServerTransport {
 public:
  virtual ~ServerTransport() = default;

  // The endpoint clients connect to; a "tcp://host:*" or ":0" bind reads back the port.
  virtual const std::string& endpoint() const = 0;

  // Waits up to `timeout` for one message; nullopt when none came in time.
  virtual Result<std::optional<ServerMessage>> Receive(std::chrono::milliseconds timeout) = 0;

  // Queues `payload` for `peer`. A peer that has gone away is not an error: its messages
  // are dropped, as a ROUTER does. With SendMore::kYes the next frame sent to the same
  // peer belongs to the same message (send it next, before any other peer's).
  virtual Status Send(const PeerId& peer, std::string_view payload,
                      SendMore more = SendMore::kNo) = 0;

  // Queues the shared `frame` for `peer` without copying it where the transport can (the
  // buffer is kept alive until sent); the same frame may go to any number of peers.
  virtual Status SendShared(const PeerId& peer, const std::shared_ptr<const std::string>& frame,
                            SendMore more = SendMore::kNo) {
    return Send(peer, *frame, more);
  }

  // Connections closed at once because max_connections were open (ZmqServerOptions).
  virtual int64_t refused_connections() const { return 0; }

  // The connections open now, every peer whose frame was received among them; -1 where the
  // transport does not count them (ZeroMQ's counts with a connection cap only).
  virtual int open_connections() { return -1; }

  // CURVE handshakes refused because the client key was not on the allowed list. The
  // transport logs the first and then the count at most once per kRefusedLogPeriod.
  virtual int64_t denied_handshakes() const { return 0; }
};

// A worker's side: one server.
class ClientTransport {
 public:
  virtual ~ClientTransport() = default;

  // Waits up to `timeout` for the next frame. The frames of a message of several are
  // handed out one per call, in order (the later ones without waiting).
  virtual Result<std::optional<FrameBytes>> Receive(std::chrono::milliseconds timeout) = 0;

  // Queues `payload` for the server; fails with kUnavailable when the queue is full.
  virtual Status Send(std::string_view payload) = 0;

  // Drops the connection and whatever is queued either way, and connects again to the
  // same endpoint: the Paranoid Pirate's reconnect after the server went silent.
  virtual Status Reconnect() = 0;
};

// How often the server logs the count of refused handshakes at most: a client retrying
// with a wrong key every few milliseconds must not flood the log.
inline constexpr std::chrono::seconds kRefusedLogPeriod{10};

struct ServerSecurity {
  // Unset: plain TCP (loopback only, as SPEC 6 allows). Set: CURVE server with these keys.
  std::optional<CurveKeyPair> server_keys;
  // Z85 public keys of the clients let in. With CURVE on, a client whose key is not here is
  // refused at the handshake; an empty list refuses everyone.
  std::vector<std::string> allowed_client_keys;
};

struct ClientSecurity {
  // Both set for CURVE, both empty for plain TCP.
  std::optional<CurveKeyPair> client_keys;
  std::string server_public_key;
};

struct ZmqServerOptions {
  ServerSecurity security;
  // Frames larger than this are refused by ZeroMQ before they are read into memory (the
  // sender's connection is dropped). taxi-learner derives it from the network
  // (common/wire/frame_limits.h).
  int64_t max_message_bytes = int64_t{64} << 20;
  // Messages queued per connection before ZeroMQ stops reading it: with the frame limit,
  // what one peer can make the learner hold. A worker has one push and a heartbeat in
  // flight; a status client one request.
  int receive_high_water_mark = 16;
  // Connections held open at most; 0: no cap. Each costs a file descriptor, so
  // taxi-learner sets its open-file limit less what a checkpoint write and its own files
  // need (common/process/process_limits.h): connections can then never make a checkpoint fail.
  // A connection beyond the cap is closed as soon as it is accepted (and logged, rate-
  // limited); the ones already open are kept.
  int max_connections = 0;
  // How long closing waits to deliver queued frames (the final Stop to every worker).
  std::chrono::milliseconds linger{500};
  // ZeroMQ's I/O threads (ZMQ_IO_THREADS): each connection is read and written by one of
  // them, so with several the connections' socket work runs on several processors.
  int io_threads = 1;
};

// Binds a ROUTER to `endpoint` ("tcp://127.0.0.1:*", "tcp://*:5555", "ipc:///tmp/x").
Result<std::unique_ptr<ServerTransport>> BindZmqServer(const std::string& endpoint,
                                                       const ZmqServerOptions& options = {});

// Connects a DEALER to `endpoint`. Connecting succeeds even when no server is there yet;
// frames are queued until one is.
Result<std::unique_ptr<ClientTransport>> ConnectZmqClient(const std::string& endpoint,
                                                          const ClientSecurity& security = {});

}  // namespace taxirl
