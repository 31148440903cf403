// FakeNetwork: an in-memory network behind the transport seam (common/wire/transport.h), with
// fault switches (drop, corrupt, delay), so the learner's and the worker's logic are
// tested without sockets. Test support only: it is not linked into any program.
//
// A delayed frame is due when the network's clock says so (a test may give the network the
// clock it drives, tests/testing/manual_clock.h); a Receive waits real time, at most its
// timeout, for a frame to be due, since frames come from other threads.
//
// Thread safety: FakeNetwork and the transports it makes may live on different threads;
// each transport object is used by one thread at a time, as the seam says.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "common/base/clock.h"
#include "common/wire/transport.h"

namespace taxirl {

// The in-memory network. One server per network; any number of clients.
class FakeNetwork {
 public:
  // Fault switches, applied to every frame in either direction from the next one on.
  struct Faults {
    double drop_probability = 0.0;       // the frame vanishes
    double corrupt_probability = 0.0;    // one byte of the frame is flipped
    std::chrono::milliseconds delay{0};  // the frame is delivered this much later (the clock's)
    uint64_t seed = 1;                   // of the stream that decides drops and corruptions
  };

  // `clock` must outlive the network and every transport it makes.
  explicit FakeNetwork(const Clock* clock = Clock::Steady());
  ~FakeNetwork();
  FakeNetwork(const FakeNetwork&) = delete;
  FakeNetwork& operator=(const FakeNetwork&) = delete;

  void set_faults(const Faults& faults);
  int64_t dropped_frames() const;
  int64_t corrupted_frames() const;

  // The server end; at most one at a time per network.
  std::unique_ptr<ServerTransport> Bind(const std::string& endpoint = "fake://learner");
  // From now on only clients whose key is in `keys` get in, as with CURVE: another client's
  // frames never reach the server, and each of its connections is counted by the server's
  // denied_handshakes().
  void set_allowed_keys(const std::vector<std::string>& keys);

  // A new client end, with a new PeerId. `key` plays the CURVE public key it authenticates
  // with: the server sees it as ServerMessage::peer_key. Empty: a plain client.
  std::unique_ptr<ClientTransport> Connect(const std::string& key = {});

  struct State;  // shared with the transports, which may outlive the network

 private:
  std::shared_ptr<State> state_;
};

}  // namespace taxirl
