// The in-memory fake network: frames in deques behind one mutex, faults drawn from a
// seeded stream.
#include "tests/testing/fake_network.h"

#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <map>
#include <mutex>
#include <optional>
#include <set>

#include "common/base/random.h"

namespace taxirl {

struct FakeNetwork::State {
  struct Frame {
    Clock::TimePoint due;  // on `clock`
    PeerId peer;
    std::string payload;
    std::string peer_key;  // the sending client's key, for frames to the server
  };

  explicit State(const Clock* clock) : clock(clock) {}

  const Clock* clock;
  std::mutex mutex;
  std::condition_variable changed;
  Faults faults;
  Rng rng{1};
  bool bound = false;
  int64_t next_peer = 0;
  int64_t dropped = 0;
  int64_t corrupted = 0;
  std::deque<Frame> to_server;
  std::map<PeerId, std::deque<Frame>> to_client;
  std::set<PeerId> connected;
  std::optional<std::set<std::string>> allowed_keys;  // unset: every client gets in
  int64_t refused = 0;

  // Applies the fault switches and queues the frame; called with `mutex` held.
  void Post(std::deque<Frame>* queue, const PeerId& peer, std::string_view payload,
            const std::string& peer_key = {}) {
    if (faults.drop_probability > 0 && rng.UniformDouble() < faults.drop_probability) {
      ++dropped;
      return;
    }
    std::string bytes(payload);
    if (!bytes.empty() && faults.corrupt_probability > 0 &&
        rng.UniformDouble() < faults.corrupt_probability) {
      bytes[rng.UniformInt(static_cast<uint32_t>(bytes.size()))] ^= 0x5A;
      ++corrupted;
    }
    queue->push_back({clock->Now() + faults.delay, peer, std::move(bytes), peer_key});
    changed.notify_all();
  }

  // Waits up to `timeout` (real time) for the first frame of `queue` to be due on the
  // network's clock; called with `lock` held.
  std::optional<Frame> Take(std::unique_lock<std::mutex>& lock, std::deque<Frame>* queue,
                            std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (true) {
      const Clock::TimePoint due_now = clock->Now();
      if (!queue->empty() && queue->front().due <= due_now) {
        Frame frame = std::move(queue->front());
        queue->pop_front();
        return frame;
      }
      const auto now = std::chrono::steady_clock::now();
      if (now >= deadline) return std::nullopt;
      auto wake = deadline;
      if (!queue->empty()) wake = std::min(wake, now + (queue->front().due - due_now));
      changed.wait_until(lock, wake);
    }
  }
};

namespace {

class FakeServer final : public ServerTransport {
 public:
  FakeServer(std::shared_ptr<FakeNetwork::State> state, std::string endpoint)
      : state_(std::move(state)), endpoint_(std::move(endpoint)) {}
  ~FakeServer() override {
    std::lock_guard<std::mutex> lock(state_->mutex);
    state_->bound = false;
    state_->to_server.clear();
  }

  const std::string& endpoint() const override { return endpoint_; }

  Result<std::optional<ServerMessage>> Receive(std::chrono::milliseconds timeout) override {
    std::unique_lock<std::mutex> lock(state_->mutex);
    auto frame = state_->Take(lock, &state_->to_server, timeout);
    if (!frame) return std::optional<ServerMessage>();
    return std::optional<ServerMessage>(
        ServerMessage{.peer = std::move(frame->peer),
                      .peer_key = std::move(frame->peer_key),
                      .payload = FrameBytes(std::move(frame->payload)),
                      .num_frames = 1});
  }

  // Frames of one message are queued one after the other: the order is what counts here.
  Status Send(const PeerId& peer, std::string_view payload, SendMore /*more*/) override {
    std::lock_guard<std::mutex> lock(state_->mutex);
    if (!state_->connected.count(peer)) return Status::Ok();  // gone: dropped, as a ROUTER
    state_->Post(&state_->to_client[peer], peer, payload);
    return Status::Ok();
  }

  int64_t denied_handshakes() const override {
    std::lock_guard<std::mutex> lock(state_->mutex);
    return state_->refused;
  }

 private:
  std::shared_ptr<FakeNetwork::State> state_;
  std::string endpoint_;
};

class FakeClient final : public ClientTransport {
 public:
  FakeClient(std::shared_ptr<FakeNetwork::State> state, std::string key)
      : state_(std::move(state)), key_(std::move(key)) {
    std::lock_guard<std::mutex> lock(state_->mutex);
    Attach();
  }
  ~FakeClient() override {
    std::lock_guard<std::mutex> lock(state_->mutex);
    Detach();
  }

  Result<std::optional<FrameBytes>> Receive(std::chrono::milliseconds timeout) override {
    std::unique_lock<std::mutex> lock(state_->mutex);
    auto frame = state_->Take(lock, &state_->to_client[peer_], timeout);
    if (!frame) return std::optional<FrameBytes>();
    return std::optional<FrameBytes>(FrameBytes(std::move(frame->payload)));
  }

  Status Send(std::string_view payload) override {
    std::lock_guard<std::mutex> lock(state_->mutex);
    // Like a DEALER with no server: the frame waits (here, it is lost with no server).
    if (state_->bound && !refused_) state_->Post(&state_->to_server, peer_, payload, key_);
    return Status::Ok();
  }

  Status Reconnect() override {
    std::lock_guard<std::mutex> lock(state_->mutex);
    Detach();
    Attach();
    return Status::Ok();
  }

 private:
  void Attach() {
    peer_ = "fake-peer-" + std::to_string(state_->next_peer++);
    state_->connected.insert(peer_);
    // As a CURVE server's handshake: a key not on the list never gets a frame through.
    refused_ = state_->allowed_keys && !state_->allowed_keys->count(key_);
    if (refused_) ++state_->refused;
  }
  void Detach() {
    state_->connected.erase(peer_);
    state_->to_client.erase(peer_);
  }

  std::shared_ptr<FakeNetwork::State> state_;
  std::string key_;
  PeerId peer_;
  bool refused_ = false;
};

}  // namespace

FakeNetwork::FakeNetwork(const Clock* clock) : state_(std::make_shared<State>(clock)) {}
FakeNetwork::~FakeNetwork() = default;

void FakeNetwork::set_faults(const Faults& faults) {
  std::lock_guard<std::mutex> lock(state_->mutex);
  state_->faults = faults;
  state_->rng.Seed(faults.seed);
}

int64_t FakeNetwork::dropped_frames() const {
  std::lock_guard<std::mutex> lock(state_->mutex);
  return state_->dropped;
}

int64_t FakeNetwork::corrupted_frames() const {
  std::lock_guard<std::mutex> lock(state_->mutex);
  return state_->corrupted;
}

std::unique_ptr<ServerTransport> FakeNetwork::Bind(const std::string& endpoint) {
  std::lock_guard<std::mutex> lock(state_->mutex);
  if (state_->bound) {
    std::fprintf(stderr, "FakeNetwork::Bind: a server is already bound\n");
    std::abort();  // a programmer error in a test
  }
  state_->bound = true;
  return std::make_unique<FakeServer>(state_, endpoint);
}

void FakeNetwork::set_allowed_keys(const std::vector<std::string>& keys) {
  std::lock_guard<std::mutex> lock(state_->mutex);
  state_->allowed_keys.emplace(keys.begin(), keys.end());
}

std::unique_ptr<ClientTransport> FakeNetwork::Connect(const std::string& key) {
  return std::make_unique<FakeClient>(state_, key);
}

}  // namespace taxirl
