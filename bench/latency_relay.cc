// latency_relay: a user-space TCP relay that adds delay and loss-like stalls, for the latency
// benchmark. This kernel has no netem qdisc, so bench/service_bench.py puts this relay
// between the learner's and the workers' network namespaces instead.
//
//   latency_relay --listen 0.0.0.0:5555 --connect 10.77.0.1:5555 --one-way-ms 1
//                 [--loss 0.01 --loss-unit chunk --stall-ms 200 --seed 1] [--stats FILE]
//
// Every accepted connection is paired with a new connection to --connect; the byte streams
// are forwarded both ways, each chunk read released --one-way-ms after it arrived (so a
// round trip gains twice that). Loss: each chunk read (--loss-unit chunk), or each of the
// ceil(n / 1448) TCP segments a chunk of n bytes stands for (--loss-unit segment), is
// "lost" with probability --loss; a chunk with a loss is held --stall-ms more, as a
// retransmission timeout would hold it (Linux's minimum RTO is 200 ms), and, the stream
// being in order, so is everything behind it. Nothing is dropped or reordered: TCP
// underneath both sides stays reliable, as it is across a lossy network.
//
// Prints "listening on HOST:PORT" on stdout when ready (PORT 0 is read back). On SIGTERM or
// SIGINT it writes one JSON object of counters (to --stats, else stdout) and exits 0.
// Single-threaded: one epoll loop, a timerfd with nanosecond deadlines for the releases.

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <signal.h>
#include <sys/epoll.h>
#include <sys/signalfd.h>
#include <sys/socket.h>
#include <sys/timerfd.h>
#include <time.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <deque>
#include <fstream>
#include <iostream>
#include <memory>
#include <random>
#include <string>
#include <vector>

namespace {

constexpr size_t kReadBytes = 256 * 1024;
// A direction holding this much stops reading until it drains: the relay's receive window.
constexpr size_t kMaxQueuedBytes = 64 * 1024 * 1024;
constexpr double kSegmentBytes = 1448;  // a TCP segment's payload at MTU 1500

int64_t NowNs() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return int64_t{t.tv_sec} * 1'000'000'000 + t.tv_nsec;
}

[[noreturn]] void Fail(const std::string& what) {
  std::fprintf(stderr, "latency_relay: %s: %s\n", what.c_str(), std::strerror(errno));
  std::exit(1);
}

sockaddr_in ParseAddress(const std::string& text) {
  const size_t colon = text.rfind(':');
  sockaddr_in address{};
  address.sin_family = AF_INET;
  if (colon == std::string::npos ||
      inet_pton(AF_INET, text.substr(0, colon).c_str(), &address.sin_addr) != 1) {
    std::fprintf(stderr, "latency_relay: required IPV4:PORT, got '%s'\n", text.c_str());
    std::exit(2);
  }
  address.sin_port = htons(static_cast<uint16_t>(std::stoi(text.substr(colon + 1))));
  return address;
}

void SetNoDelay(int fd) {
  int one = 1;
  setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
}

struct Chunk {
  int64_t release_ns;
  std::string bytes;
  size_t written = 0;
};

// One direction of one connection.
struct Pipe {
  int from = -1;
  int to = -1;
  std::deque<Chunk> queue;
  size_t queued_bytes = 0;
  int64_t last_release_ns = 0;
  bool eof = false;      // `from` has no more bytes
  bool shut = false;     // `to` has been shut down for writing
  bool blocked = false;  // `to` answered EAGAIN: wait for EPOLLOUT
};

struct Connection {
  int down = -1;  // the accepted client side
  int up = -1;    // our connection to --connect
  bool up_connected = false;
  Pipe to_up, to_down;
  bool closed = false;
};

struct Counters {
  int64_t connections = 0;
  int64_t bytes_to_server = 0;
  int64_t bytes_to_client = 0;
  int64_t chunks = 0;
  int64_t stalls = 0;
};

// What epoll tells us about: a socket of a connection, the listener, the timer, a signal.
struct Handle {
  enum class Kind { kListener, kTimer, kSignal, kSocket } kind;
  Connection* connection = nullptr;
};

class Relay {
 public:
  Relay(const std::string& listen, const std::string& connect, double one_way_ms, double loss,
        bool loss_per_segment, double stall_ms, uint64_t seed)
      : upstream_(ParseAddress(connect)),
        delay_ns_(static_cast<int64_t>(one_way_ms * 1e6)),
        loss_(loss),
        loss_per_segment_(loss_per_segment),
        stall_ns_(static_cast<int64_t>(stall_ms * 1e6)),
        random_(seed) {
    epoll_ = epoll_create1(0);
    listener_ = socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK, 0);
    int one = 1;
    setsockopt(listener_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
    sockaddr_in address = ParseAddress(listen);
    if (bind(listener_, reinterpret_cast<sockaddr*>(&address), sizeof(address)) != 0) {
      Fail("bind " + listen);
    }
    if (::listen(listener_, 128) != 0) Fail("listen");
    socklen_t length = sizeof(address);
    getsockname(listener_, reinterpret_cast<sockaddr*>(&address), &length);
    char host[INET_ADDRSTRLEN];
    inet_ntop(AF_INET, &address.sin_addr, host, sizeof(host));
    bound_ = std::string(host) + ":" + std::to_string(ntohs(address.sin_port));
    timer_ = timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK);
    sigset_t signals;
    sigemptyset(&signals);
    sigaddset(&signals, SIGTERM);
    sigaddset(&signals, SIGINT);
    sigprocmask(SIG_BLOCK, &signals, nullptr);
    signal_ = signalfd(-1, &signals, SFD_NONBLOCK);
    Watch(listener_, EPOLLIN, &listener_handle_);
    Watch(timer_, EPOLLIN, &timer_handle_);
    Watch(signal_, EPOLLIN, &signal_handle_);
  }

  const std::string& bound() const { return bound_; }
  const Counters& counters() const { return counters_; }

  void Run() {
    std::vector<epoll_event> events(64);
    while (true) {
      const int n = epoll_wait(epoll_, events.data(), static_cast<int>(events.size()), 1000);
      if (n < 0 && errno != EINTR) Fail("epoll_wait");
      for (int i = 0; i < n; ++i) {
        Handle* handle = static_cast<Handle*>(events[i].data.ptr);
        switch (handle->kind) {
          case Handle::Kind::kListener:
            Accept();
            break;
          case Handle::Kind::kTimer: {
            uint64_t expirations;
            (void)!read(timer_, &expirations, sizeof(expirations));
            break;
          }
          case Handle::Kind::kSignal:
            return;
          case Handle::Kind::kSocket:
            OnSocket(handle, events[i].events);
            break;
        }
      }
      FlushAll();
      Reap();
      ArmTimer();
    }
  }

 private:
  void Watch(int fd, uint32_t events, Handle* handle) {
    epoll_event event{};
    event.events = events;
    event.data.ptr = handle;
    if (epoll_ctl(epoll_, EPOLL_CTL_ADD, fd, &event) != 0) Fail("epoll_ctl add");
  }

  void Accept() {
    while (true) {
      const int down = accept4(listener_, nullptr, nullptr, SOCK_NONBLOCK);
      if (down < 0) return;
      const int up = socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK, 0);
      SetNoDelay(down);
      SetNoDelay(up);
      if (connect(up, reinterpret_cast<const sockaddr*>(&upstream_), sizeof(upstream_)) != 0 &&
          errno != EINPROGRESS) {
        close(down);
        close(up);
        continue;
      }
      auto connection = std::make_unique<Connection>();
      connection->down = down;
      connection->up = up;
      connection->to_up.from = down;
      connection->to_up.to = up;
      connection->to_down.from = up;
      connection->to_down.to = down;
      auto handles = std::make_unique<std::pair<Handle, Handle>>(
          Handle{Handle::Kind::kSocket, connection.get()},
          Handle{Handle::Kind::kSocket, connection.get()});
      Watch(down, EPOLLIN, &handles->first);
      Watch(up, EPOLLOUT | EPOLLIN, &handles->second);  // EPOLLOUT: the connect finished
      handles_.push_back(std::move(handles));
      connections_.push_back(std::move(connection));
      ++counters_.connections;
    }
  }

  void OnSocket(Handle* handle, uint32_t events) {
    Connection* c = handle->connection;
    if (c->closed) return;
    const bool is_up = &handles_for(c)->second == handle;
    if (is_up && !c->up_connected && (events & (EPOLLOUT | EPOLLERR | EPOLLHUP))) {
      int error = 0;
      socklen_t length = sizeof(error);
      getsockopt(c->up, SOL_SOCKET, SO_ERROR, &error, &length);
      if (error != 0) return Close(c);
      c->up_connected = true;
    }
    if (events & EPOLLOUT) (is_up ? c->to_up : c->to_down).blocked = false;
    if (events & (EPOLLIN | EPOLLHUP | EPOLLERR)) {
      Pipe& pipe = is_up ? c->to_down : c->to_up;
      if (!pipe.eof && pipe.queued_bytes < kMaxQueuedBytes) ReadInto(c, &pipe, is_up);
    }
    UpdateInterest(c);
  }

  std::pair<Handle, Handle>* handles_for(Connection* c) {
    for (auto& h : handles_) {
      if (h->first.connection == c) return h.get();
    }
    return nullptr;
  }

  void ReadInto(Connection* c, Pipe* pipe, bool from_up) {
    std::string buffer(kReadBytes, '\0');
    const ssize_t n = read(pipe->from, buffer.data(), buffer.size());
    if (n == 0) {
      pipe->eof = true;
      return;
    }
    if (n < 0) {
      if (errno == EAGAIN || errno == EINTR) return;
      pipe->eof = true;
      (void)c;
      return;
    }
    buffer.resize(static_cast<size_t>(n));
    int64_t release = NowNs() + delay_ns_;
    if (loss_ > 0) {
      const double segments =
          loss_per_segment_ ? std::ceil(static_cast<double>(n) / kSegmentBytes) : 1.0;
      const double p_stall = 1.0 - std::pow(1.0 - loss_, segments);
      if (std::uniform_real_distribution<double>(0, 1)(random_) < p_stall) {
        release += stall_ns_;
        ++counters_.stalls;
      }
    }
    // In order: nothing overtakes a held chunk.
    release = std::max(release, pipe->last_release_ns);
    pipe->last_release_ns = release;
    pipe->queued_bytes += buffer.size();
    (from_up ? counters_.bytes_to_client : counters_.bytes_to_server) += n;
    ++counters_.chunks;
    pipe->queue.push_back(Chunk{release, std::move(buffer)});
  }

  // Writes every chunk that is due; returns false when the connection broke.
  bool Flush(Connection* c, Pipe* pipe) {
    if (pipe->to == c->up && !c->up_connected) return true;
    const int64_t now = NowNs();
    while (!pipe->blocked && !pipe->queue.empty() && pipe->queue.front().release_ns <= now) {
      Chunk& chunk = pipe->queue.front();
      const ssize_t n =
          write(pipe->to, chunk.bytes.data() + chunk.written, chunk.bytes.size() - chunk.written);
      if (n < 0) {
        if (errno == EAGAIN) {
          pipe->blocked = true;
          break;
        }
        return false;
      }
      chunk.written += static_cast<size_t>(n);
      if (chunk.written == chunk.bytes.size()) {
        pipe->queued_bytes -= chunk.bytes.size();
        pipe->queue.pop_front();
      }
    }
    if (pipe->eof && pipe->queue.empty() && !pipe->shut) {
      shutdown(pipe->to, SHUT_WR);
      pipe->shut = true;
    }
    return true;
  }

  void FlushAll() {
    for (auto& connection : connections_) {
      Connection* c = connection.get();
      if (c->closed) continue;
      if (!Flush(c, &c->to_up) || !Flush(c, &c->to_down)) {
        Close(c);
        continue;
      }
      if (c->to_up.shut && c->to_down.shut) {
        Close(c);
        continue;
      }
      UpdateInterest(c);
    }
  }

  void UpdateInterest(Connection* c) {
    if (c->closed) return;
    auto* handles = handles_for(c);
    auto mask = [](const Pipe& reading, const Pipe& writing, bool connecting) {
      uint32_t events = 0;
      if (!reading.eof && reading.queued_bytes < kMaxQueuedBytes) events |= EPOLLIN;
      if (writing.blocked || connecting) events |= EPOLLOUT;
      return events;
    };
    epoll_event down{mask(c->to_up, c->to_down, false), {.ptr = &handles->first}};
    epoll_event up{mask(c->to_down, c->to_up, !c->up_connected), {.ptr = &handles->second}};
    epoll_ctl(epoll_, EPOLL_CTL_MOD, c->down, &down);
    epoll_ctl(epoll_, EPOLL_CTL_MOD, c->up, &up);
  }

  void Close(Connection* c) {
    if (c->closed) return;
    close(c->down);
    close(c->up);
    c->closed = true;
  }

  void Reap() {
    for (size_t i = 0; i < connections_.size();) {
      if (connections_[i]->closed) {
        Connection* c = connections_[i].get();
        for (size_t h = 0; h < handles_.size(); ++h) {
          if (handles_[h]->first.connection == c) {
            handles_.erase(handles_.begin() + static_cast<std::ptrdiff_t>(h));
            break;
          }
        }
        connections_.erase(connections_.begin() + static_cast<std::ptrdiff_t>(i));
      } else {
        ++i;
      }
    }
  }

  // The timer fires at the next chunk due on a pipe that can write.
  void ArmTimer() {
    int64_t next = 0;
    for (auto& connection : connections_) {
      for (const Pipe* pipe : {&connection->to_up, &connection->to_down}) {
        if (pipe->blocked || pipe->queue.empty()) continue;
        const int64_t due = pipe->queue.front().release_ns;
        if (next == 0 || due < next) next = due;
      }
    }
    itimerspec spec{};
    if (next != 0) {
      spec.it_value.tv_sec = next / 1'000'000'000;
      spec.it_value.tv_nsec = next % 1'000'000'000;
      if (spec.it_value.tv_sec == 0 && spec.it_value.tv_nsec == 0) spec.it_value.tv_nsec = 1;
    }
    timerfd_settime(timer_, TFD_TIMER_ABSTIME, &spec, nullptr);
  }

  sockaddr_in upstream_;
  int64_t delay_ns_;
  double loss_;
  bool loss_per_segment_;
  int64_t stall_ns_;
  std::mt19937_64 random_;
  int epoll_ = -1, listener_ = -1, timer_ = -1, signal_ = -1;
  std::string bound_;
  Handle listener_handle_{Handle::Kind::kListener};
  Handle timer_handle_{Handle::Kind::kTimer};
  Handle signal_handle_{Handle::Kind::kSignal};
  std::vector<std::unique_ptr<Connection>> connections_;
  std::vector<std::unique_ptr<std::pair<Handle, Handle>>> handles_;
  Counters counters_;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("latency_relay: a TCP relay that delays each chunk (the latency benchmark)",
               "latency_relay");
  std::string listen, connect, stats;
  double one_way_ms = 0, loss = 0, stall_ms = 200;
  uint64_t seed = 1;
  app.add_option("--listen", listen, "IPV4:PORT to accept on (PORT 0: any)")->required();
  app.add_option("--connect", connect, "IPV4:PORT of the server")->required();
  app.add_option("--one-way-ms", one_way_ms, "Delay of each chunk, each way (RTT/2)")
      ->check(CLI::NonNegativeNumber);
  std::string loss_unit = "chunk";
  app.add_option("--loss", loss, "Probability that a chunk (or segment) is 'lost' and stalls")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--loss-unit", loss_unit, "What --loss applies to: chunk (a read) or segment")
      ->check(CLI::IsMember({"chunk", "segment"}))
      ->capture_default_str();
  app.add_option("--stall-ms", stall_ms, "How long a 'lost' chunk is held")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--seed", seed, "Seed of the stall draws")->capture_default_str();
  app.add_option("--stats", stats, "File for the JSON counters at exit (default stdout)");
  CLI11_PARSE(app, argc, argv);
  signal(SIGPIPE, SIG_IGN);
  Relay relay(listen, connect, one_way_ms, loss, loss_unit == "segment", stall_ms, seed);
  std::printf("listening on %s\n", relay.bound().c_str());
  std::fflush(stdout);
  relay.Run();
  const Counters& c = relay.counters();
  char json[512];
  std::snprintf(
      json, sizeof(json),
      "{\"one_way_ms\":%g,\"loss\":%g,\"loss_unit\":\"%s\",\"stall_ms\":%g,\"connections\":%lld,"
      "\"bytes_to_server\":%lld,\"bytes_to_client\":%lld,\"chunks\":%lld,"
      "\"stalls\":%lld}\n",
      one_way_ms, loss, loss_unit.c_str(), stall_ms, static_cast<long long>(c.connections),
      static_cast<long long>(c.bytes_to_server), static_cast<long long>(c.bytes_to_client),
      static_cast<long long>(c.chunks), static_cast<long long>(c.stalls));
  if (stats.empty()) {
    std::fputs(json, stdout);
  } else {
    std::ofstream(stats) << json;
  }
  return 0;
}
