// The in-memory fake network: frames in deques behind one mutex, faults drawn from a
// seeded stream.
#include "tests/testing/fake_network.h"

#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <map>
#include <mutex>
#include <set>

#include "common/random.h"

namespace taxirl {

struct FakeNetwork::State {
  struct Frame {
    std::chrono::steady_clock::time_point due;
    PeerId peer;
    std::string payload;
  };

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

  // Applies the fault switches and queues the frame; called with `mutex` held.
  void Post(std::deque<Frame>* queue, const PeerId& peer, std::string_view payload) {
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
    queue->push_back({std::chrono::steady_clock::now() + faults.delay, peer, std::move(bytes)});
    changed.notify_all();
  }

  // Waits for the first frame of `queue` to be due; called with `lock` held.
  std::optional<Frame> Take(std::unique_lock<std::mutex>& lock, std::deque<Frame>* queue,
                            std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (true) {
      const auto now = std::chrono::steady_clock::now();
      if (!queue->empty() && queue->front().due <= now) {
        Frame frame = std::move(queue->front());
        queue->pop_front();
        return frame;
      }
      if (now >= deadline) return std::nullopt;
      auto wake = deadline;
      if (!queue->empty()) wake = std::min(wake, queue->front().due);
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
        ServerMessage{std::move(frame->peer), FrameBytes(std::move(frame->payload)), 1});
  }

  // Frames of one message are queued one after the other: the order is what counts here.
  Status Send(const PeerId& peer, std::string_view payload, SendMore /*more*/) override {
    std::lock_guard<std::mutex> lock(state_->mutex);
    if (!state_->connected.count(peer)) return Status::Ok();  // gone: dropped, as a ROUTER
    state_->Post(&state_->to_client[peer], peer, payload);
    return Status::Ok();
  }

 private:
  std::shared_ptr<FakeNetwork::State> state_;
  std::string endpoint_;
};

class FakeClient final : public ClientTransport {
 public:
  explicit FakeClient(std::shared_ptr<FakeNetwork::State> state) : state_(std::move(state)) {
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
    if (state_->bound) state_->Post(&state_->to_server, peer_, payload);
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
  }
  void Detach() {
    state_->connected.erase(peer_);
    state_->to_client.erase(peer_);
  }

  std::shared_ptr<FakeNetwork::State> state_;
  PeerId peer_;
};

}  // namespace

FakeNetwork::FakeNetwork() : state_(std::make_shared<State>()) {}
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

std::unique_ptr<ClientTransport> FakeNetwork::Connect() {
  return std::make_unique<FakeClient>(state_);
}

}  // namespace taxirl
