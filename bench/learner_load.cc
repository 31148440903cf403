// learner_load: the learner-capacity benchmark.
//
// For each client count K (default 1, 2, 4, 8, 16, 32) it starts a real taxi-learner process
// with the default options, registers K DEALER sockets of this process with it, and replays
// pre-encoded real pushes of the default model (bench/load_protocol.h records them with the
// worker's own rule) as fast as the learner answers: every client keeps one push in flight
// and sends the next when its Ack arrives, as a taxi-worker does. Then, in the same run, the
// same K clients replay the same frames against a bare ZeroMQ ROUTER (this program, run with
// --serve-bare) that answers each frame at once with a frame of the weights' size.
//
// Reported per K (JSON on stdout or --out): pushes answered and applied per second, the env
// steps per second that represents, the server process's CPU microseconds per push (all of
// its threads, from /proc/PID/task/*/schedstat over the measured window, and of its busiest
// thread), this client
// process's CPU per push, the mean round trip, and learner/bare. Before the load, the
// worker's side is measured alone: CPU time of one rollout+gradient of the default rule, of
// encoding it and of decoding a weights reply (the inputs of the scaling model,
// bench/scaling_model.py).
//
// Targets: learner CPU per push <= 10 us; learner pushes/s >= 80% of the bare
// server's at every K.
//
// The learner runs with --stop-when-solved no --max-steps 0 and, unless told otherwise,
// --max-staleness max(16, 2K): K clients with one push in flight each can be up to K-1
// versions behind, and this benchmark measures capacity, not the staleness rule (stale
// rejections are still counted and reported).

#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>
#include <zmq.hpp>

#include "bench/load_protocol.h"

extern char** environ;

namespace taxirl::bench {
namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }
// A rate that is 0, not NaN, for a window that never ran (a failed point).
double PerSecond(double count, double seconds) { return seconds > 0 ? count / seconds : 0.0; }
Clock::duration ToDuration(double seconds) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
}

double CallerThreadCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

double ProcessCpuSeconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
}

// CPU seconds of each thread of process `pid` so far, by thread id: the scheduler's
// nanosecond run times (/proc/PID/task/TID/schedstat).
std::map<std::string, double> ThreadCpuSeconds(pid_t pid) {
  std::map<std::string, double> threads;
  std::error_code error;
  // increment(error), not ++: a thread that ends during the walk must not throw.
  for (std::filesystem::directory_iterator task("/proc/" + std::to_string(pid) + "/task", error),
       end;
       !error && task != end; task.increment(error)) {
    std::ifstream in(task->path() / "schedstat");
    double run_ns = 0.0;
    if (in >> run_ns) threads[task->path().filename().string()] = 1e-9 * run_ns;
  }
  return threads;
}

// What a server process spent over a window: all threads, and the busiest one (the serial
// bottleneck when each thread has a core of its own).
struct ServerCpu {
  double total = 0;
  double busiest_thread = 0;
};
ServerCpu CpuBetween(const std::map<std::string, double>& before,
                     const std::map<std::string, double>& after) {
  ServerCpu cpu;
  for (const auto& [tid, seconds] : after) {
    auto it = before.find(tid);
    const double spent = seconds - (it == before.end() ? 0.0 : it->second);
    cpu.total += spent;
    cpu.busiest_thread = std::max(cpu.busiest_thread, spent);
  }
  return cpu;
}

std::string LoadAverage() {
  std::ifstream in("/proc/loadavg");
  std::string one, five, fifteen;
  in >> one >> five >> fifteen;
  return one + " " + five + " " + fifteen;
}

std::string CpuModel() {
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  }
  return "unknown";
}

std::string JsonEscape(const std::string& text) {
  std::string out;
  for (char c : text) {
    if (c == '"' || c == '\\') out += '\\';
    if (static_cast<unsigned char>(c) < 0x20) continue;
    out += c;
  }
  return out;
}

// A free TCP port on loopback (bound, read back, released): good enough for a benchmark,
// which owns the machine's loopback for its run.
int FreeLoopbackPort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t length = sizeof(address);
  if (fd < 0 || bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof(address)) != 0 ||
      getsockname(fd, reinterpret_cast<sockaddr*>(&address), &length) != 0) {
    std::perror("learner_load: no free port");
    std::exit(1);
  }
  close(fd);
  return ntohs(address.sin_port);
}

// The instruction count of a callgrind dump (its "summary:" or "totals:" line).
double CallgrindTotal(const std::string& path) {
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) {
    for (const char* key : {"summary: ", "totals: "}) {
      if (line.rfind(key, 0) == 0) return std::stod(line.substr(std::strlen(key)));
    }
  }
  std::fprintf(stderr, "learner_load: no instruction count in %s\n", path.c_str());
  return 0;
}

// --- The child processes ---------------------------------------------------------------

struct Child {
  pid_t pid = -1;
  std::string stdout_path;
  std::string stderr_path;
};

Child Spawn(const std::vector<std::string>& argv, const std::string& scratch_prefix) {
  Child child;
  child.stdout_path = scratch_prefix + ".out";
  child.stderr_path = scratch_prefix + ".err";
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 1, child.stdout_path.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, 2, child.stderr_path.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  std::vector<char*> args;
  for (const std::string& arg : argv) args.push_back(const_cast<char*>(arg.c_str()));
  args.push_back(nullptr);
  if (posix_spawnp(&child.pid, args[0], &actions, nullptr, args.data(), environ) != 0) {
    std::fprintf(stderr, "learner_load: cannot start %s\n", args[0]);
    std::exit(1);
  }
  posix_spawn_file_actions_destroy(&actions);
  return child;
}

std::string ReadFile(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

// SIGTERM, then SIGKILL after `grace`; returns the child's whole-life CPU seconds (wait4).
double Stop(const Child& child, std::chrono::milliseconds grace) {
  kill(child.pid, SIGTERM);
  const auto deadline = Clock::now() + grace;
  rusage usage{};
  int status = 0;
  while (wait4(child.pid, &status, WNOHANG, &usage) == 0) {
    if (Clock::now() > deadline) {
      kill(child.pid, SIGKILL);
      wait4(child.pid, &status, 0, &usage);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return static_cast<double>(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
}

// --- The bare server -------------------------------------------------------------------

std::atomic<bool> bare_stop{false};

int ServeBare(const std::string& endpoint, size_t reply_bytes) {
  signal(SIGTERM, [](int) { bare_stop.store(true); });
  zmq::context_t context;
  zmq::socket_t router(context, zmq::socket_type::router);
  router.set(zmq::sockopt::linger, 0);
  router.bind(endpoint);
  // The cheapest reply there is: one constant buffer sent zero-copy.
  static std::string reply;
  reply.assign(reply_bytes, 'w');
  zmq::pollitem_t item{router.handle(), 0, ZMQ_POLLIN, 0};
  while (!bare_stop.load()) {
    try {
      if (zmq::poll(&item, 1, std::chrono::milliseconds(100)) == 0) continue;
      while (true) {
        zmq::message_t identity, payload;
        if (!router.recv(identity, zmq::recv_flags::dontwait)) break;
        while (router.recv(payload) && payload.more()) {
        }
        zmq::message_t answer(reply.data(), reply.size(), [](void*, void*) {});
        router.send(identity, zmq::send_flags::sndmore);
        router.send(answer, zmq::send_flags::none);
      }
    } catch (const zmq::error_t& error) {
      if (error.num() != EINTR) throw;
    }
  }
  return 0;
}

// --- The worker's side, measured alone -------------------------------------------------

struct WorkerCost {
  double rule_us = 0;            // CPU per rollout+gradient
  double encode_us = 0;          // CPU per EncodeGradient + envelope serialization
  double decode_weights_us = 0;  // CPU per weights reply parsed and checked
  double env_steps_per_push = 0;
  int64_t pushes = 0;
};

WorkerCost MeasureWorker(const TrainOptions& options, double seconds) {
  const NetworkShape shape = options.network_shape();
  ActorCritic rule(ActorCriticOptionsFrom(options), shape, options.game, 7);
  ActorCriticNet net(shape, 1);
  net.Initialize(7);
  const std::span<const float> weights(net.parameters().data(), net.num_parameters());
  RolloutGradient rollout;
  WorkerCost cost;
  int64_t steps = 0;
  double rule_cpu = 0, encode_cpu = 0;
  wire::Envelope envelope;
  std::string frame;
  const auto end = Clock::now() + ToDuration(seconds);
  while (Clock::now() < end || cost.pushes < 100) {
    const double t0 = CallerThreadCpuSeconds();
    rule.ComputeGradient(weights, &rollout);
    const double t1 = CallerThreadCpuSeconds();
    envelope.Clear();
    EncodeGradient(shape, rollout.gradient, GradientEncoding::kSparseWhenSmaller,
                   envelope.mutable_gradient_push());
    EncodeEnvelope(&envelope, &frame);
    const double t2 = CallerThreadCpuSeconds();
    rule_cpu += t1 - t0;
    encode_cpu += t2 - t1;
    steps += rollout.env_steps;
    ++cost.pushes;
  }
  // A weights reply, as every Ack carrying the fresh weights makes a worker parse one.
  envelope.Clear();
  EncodeWeights(net.parameters(), 1, envelope.mutable_weights_reply());
  EncodeEnvelope(&envelope, &frame);
  Eigen::VectorXf decoded;
  constexpr int kDecodes = 2000;
  const double d0 = CallerThreadCpuSeconds();
  for (int i = 0; i < kDecodes; ++i) {
    if (!DecodeEnvelope(frame, &envelope).ok() ||
        !DecodeWeights(envelope.weights_reply(), shape.num_parameters(), &decoded).ok()) {
      std::fprintf(stderr, "learner_load: a weights reply did not decode\n");
      std::exit(1);
    }
  }
  cost.decode_weights_us = 1e6 * (CallerThreadCpuSeconds() - d0) / kDecodes;
  cost.rule_us = 1e6 * rule_cpu / static_cast<double>(cost.pushes);
  cost.encode_us = 1e6 * encode_cpu / static_cast<double>(cost.pushes);
  cost.env_steps_per_push = static_cast<double>(steps) / static_cast<double>(cost.pushes);
  return cost;
}

// --- The load --------------------------------------------------------------------------

enum class ServerKind { kLearner, kBare };

struct Counters {
  int64_t replies = 0;
  int64_t applied = 0;
  int64_t stale = 0;
  int64_t other = 0;  // refused for another reason
  int64_t env_steps = 0;
  double round_trip_seconds = 0;        // summed over replies
  double min_round_trip_seconds = 1e9;  // the transport's floor, least disturbed by the load
};

struct Client {
  zmq::socket_t socket;
  std::string id;
  uint64_t version = 0;  // of the weights it holds
  size_t next_push = 0;
  Clock::time_point sent;
  int64_t pending_steps = 0;
  bool stopped = false;
};

struct PointResult {
  double seconds = 0;
  Counters counters;
  double server_cpu_seconds = 0;
  double server_busiest_thread_cpu_seconds = 0;
  int server_threads = 0;
  double client_cpu_seconds = 0;
  double server_lifetime_cpu_seconds = 0;
  int64_t stopped_clients = 0;
  std::string learner_report;      // the learner's --json report, if any
  double server_instructions = 0;  // with --callgrind: instructions over the window
  std::string failure;
};

class LoadRun {
 public:
  LoadRun(ServerKind kind, int clients, std::vector<RecordedPush>* pushes)
      : kind_(kind), pushes_(pushes), clients_(static_cast<size_t>(clients)) {}

  // Connects, registers (learner), runs `warmup` then measures `seconds`.
  // `window` is called when the measured window starts (true) and ends (false).
  PointResult Run(const std::string& endpoint, pid_t server, double warmup, double seconds,
                  const std::function<void(bool)>& window) {
    PointResult result;
    for (size_t k = 0; k < clients_.size(); ++k) {
      Client& client = clients_[k];
      client.socket = zmq::socket_t(context_, zmq::socket_type::dealer);
      client.socket.set(zmq::sockopt::linger, 0);
      client.socket.connect(endpoint);
      client.id = "load-" + std::to_string(k);
      client.next_push = k % pushes_->size();
    }
    if (kind_ == ServerKind::kLearner) {
      if (std::string failure = RegisterAll(); !failure.empty()) {
        result.failure = failure;
        return result;
      }
    }
    for (Client& client : clients_) SendNext(&client);
    Pump(Clock::now() + ToDuration(warmup));
    const Counters before = counters_;
    counters_.min_round_trip_seconds = 1e9;
    window(true);
    const auto server_before = ThreadCpuSeconds(server);
    const double client_before = ProcessCpuSeconds();
    const auto start = Clock::now();
    Pump(start + ToDuration(seconds));
    result.seconds = Seconds(Clock::now() - start);
    window(false);
    const auto server_after = ThreadCpuSeconds(server);
    const ServerCpu cpu = CpuBetween(server_before, server_after);
    result.server_cpu_seconds = cpu.total;
    result.server_busiest_thread_cpu_seconds = cpu.busiest_thread;
    result.server_threads = static_cast<int>(server_after.size());
    result.client_cpu_seconds = ProcessCpuSeconds() - client_before;
    result.counters = Difference(counters_, before);
    for (const Client& client : clients_) result.stopped_clients += client.stopped;
    for (Client& client : clients_) client.socket.close();
    return result;
  }

 private:
  static Counters Difference(const Counters& a, const Counters& b) {
    // The minimum is taken over the window only: Run() resets it when the window starts.
    return Counters{a.replies - b.replies,     a.applied - b.applied,
                    a.stale - b.stale,         a.other - b.other,
                    a.env_steps - b.env_steps, a.round_trip_seconds - b.round_trip_seconds,
                    a.min_round_trip_seconds};
  }

  // Every client registers; a refused or unanswered registration is retried (a learner may
  // limit registrations per second) until a deadline.
  std::string RegisterAll() {
    const auto deadline = Clock::now() + std::chrono::seconds(20);
    std::vector<bool> registered(clients_.size(), false);
    size_t done = 0;
    while (done < clients_.size()) {
      if (Clock::now() > deadline) {
        return "only " + std::to_string(done) + " of " + std::to_string(clients_.size()) +
               " clients registered in 20 s";
      }
      for (size_t k = 0; k < clients_.size(); ++k) {
        if (!registered[k]) {
          clients_[k].socket.send(zmq::buffer(RegisterFrame(clients_[k].id, k + 1)),
                                  zmq::send_flags::none);
        }
      }
      const auto round_end = Clock::now() + std::chrono::milliseconds(500);
      while (Clock::now() < round_end && done < clients_.size()) {
        for (size_t k = 0; k < clients_.size(); ++k) {
          zmq::message_t frame;
          while (!registered[k] && clients_[k].socket.recv(frame, zmq::recv_flags::dontwait)) {
            const LearnerReply reply = ReadLearnerReply(frame.to_string_view(), &scratch_);
            if (reply.kind == LearnerReply::Kind::kRegistered) {
              registered[k] = true;
              ++done;
            }
          }
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
    }
    return "";
  }

  void SendNext(Client* client) {
    RecordedPush& push = (*pushes_)[client->next_push];
    client->next_push = (client->next_push + 1) % pushes_->size();
    PushFrame(&push, client->id, client->version, &frame_);
    client->pending_steps = push.env_steps;
    client->sent = Clock::now();
    client->socket.send(zmq::buffer(frame_), zmq::send_flags::none);
  }

  void OnFrame(Client* client, const zmq::message_t& frame) {
    if (kind_ == ServerKind::kBare) {
      Count(client, true, false);
      return SendNext(client);
    }
    const LearnerReply reply = ReadLearnerReply(frame.to_string_view(), &scratch_);
    if (reply.stop) {
      client->stopped = true;
      return;
    }
    if (reply.weights_version) client->version = *reply.weights_version;
    if (reply.kind == LearnerReply::Kind::kAck) {
      Count(client, reply.applied, reply.stale);
      if (!reply.weights_follow) SendNext(client);
    } else if (reply.kind == LearnerReply::Kind::kWeights) {
      SendNext(client);
    }  // heartbeats and anything else: nothing to do
  }

  void Count(Client* client, bool applied, bool stale) {
    ++counters_.replies;
    counters_.applied += applied;
    counters_.stale += stale;
    counters_.other += !applied && !stale;
    if (applied) counters_.env_steps += client->pending_steps;
    const double round_trip = Seconds(Clock::now() - client->sent);
    counters_.round_trip_seconds += round_trip;
    counters_.min_round_trip_seconds = std::min(counters_.min_round_trip_seconds, round_trip);
  }

  void Pump(Clock::time_point until) {
    std::vector<zmq::pollitem_t> items;
    for (Client& client : clients_) items.push_back({client.socket.handle(), 0, ZMQ_POLLIN, 0});
    while (Clock::now() < until) {
      zmq::poll(items.data(), items.size(), std::chrono::milliseconds(50));
      for (size_t k = 0; k < clients_.size(); ++k) {
        if (!(items[k].revents & ZMQ_POLLIN)) continue;
        zmq::message_t frame;
        while (clients_[k].socket.recv(frame, zmq::recv_flags::dontwait)) {
          OnFrame(&clients_[k], frame);
        }
      }
    }
  }

  ServerKind kind_;
  std::vector<RecordedPush>* pushes_;
  zmq::context_t context_;
  std::vector<Client> clients_;
  Counters counters_;
  wire::Envelope scratch_;
  std::string frame_;
};

struct Settings {
  std::string learner;
  std::string self;
  std::vector<int> clients = {1, 2, 4, 8, 16, 32};
  double seconds = 3.0;
  double warmup = 0.5;
  int repeats = 1;
  std::string transport = "ipc";
  int max_staleness = 0;  // 0: max(16, 2K)
  std::vector<std::string> learner_args;
  int recorded_pushes = 64;
  bool callgrind = false;
  double worker_seconds = 1.0;
  std::string out;
};

std::string NewEndpoint(const Settings& settings, int serial) {
  if (settings.transport == "tcp") {
    return "tcp://127.0.0.1:" + std::to_string(FreeLoopbackPort());
  }
  return "ipc:///tmp/taxirl-load-" + std::to_string(getpid()) + "-" + std::to_string(serial) +
         ".sock";
}

PointResult RunPoint(const Settings& settings, ServerKind kind, int clients,
                     std::vector<RecordedPush>* pushes, size_t reply_bytes, int serial) {
  const std::string endpoint = NewEndpoint(settings, serial);
  const std::string scratch =
      "/tmp/taxirl-load-" + std::to_string(getpid()) + "-" + std::to_string(serial);
  std::vector<std::string> argv;
  if (kind == ServerKind::kLearner) {
    const int staleness =
        settings.max_staleness > 0 ? settings.max_staleness : std::max(16, 2 * clients);
    const double bound = settings.warmup + settings.seconds + 30.0;
    argv = {settings.learner,
            "--quiet",
            "--log-level",
            "warn",
            "--progress-interval",
            "0",
            "--json",
            "--bind",
            endpoint,
            "--stop-when-solved",
            "no",
            "--max-steps",
            "0",
            "--max-seconds",
            std::to_string(bound),
            "--max-staleness",
            std::to_string(staleness),
            "--workers",
            std::to_string(clients)};
    argv.insert(argv.end(), settings.learner_args.begin(), settings.learner_args.end());
  } else {
    argv = {settings.self, "--serve-bare", endpoint, "--reply-bytes", std::to_string(reply_bytes)};
  }
  if (settings.callgrind) {
    argv.insert(argv.begin(), {"valgrind", "--tool=callgrind", "--quiet",
                               "--callgrind-out-file=" + scratch + ".callgrind"});
  }
  const Child child = Spawn(argv, scratch);
  LoadRun run(kind, clients, pushes);
  // Under callgrind the counters are zeroed when the window starts and dumped when it ends:
  // the dump holds the instructions of the window only, every thread included.
  auto window = [&](bool starts) {
    if (!settings.callgrind) return;
    const std::string command = std::string("callgrind_control ") + (starts ? "-z " : "-d ") +
                                std::to_string(child.pid) + " > /dev/null";
    if (std::system(command.c_str()) != 0)
      std::fprintf(stderr, "learner_load: %s failed\n", command.c_str());
  };
  PointResult result = run.Run(endpoint, child.pid, settings.warmup, settings.seconds, window);
  result.server_lifetime_cpu_seconds = Stop(child, std::chrono::seconds(10));
  if (settings.callgrind) {
    result.server_instructions = CallgrindTotal(scratch + ".callgrind.1");
    for (const char* suffix : {".callgrind", ".callgrind.1"}) {
      std::error_code ignored;  // a scratch file that cannot be removed changes no figure
      std::filesystem::remove(scratch + suffix, ignored);
    }
  }
  if (kind == ServerKind::kLearner) {
    std::string report = ReadFile(child.stdout_path);
    while (!report.empty() && (report.back() == '\n' || report.back() == ' ')) report.pop_back();
    result.learner_report = report;
    if (!result.failure.empty()) {
      result.failure += "; learner stderr: " + ReadFile(child.stderr_path).substr(0, 2000);
    }
  }
  std::error_code ignored;  // a scratch file that cannot be removed changes no figure
  std::filesystem::remove(child.stdout_path, ignored);
  std::filesystem::remove(child.stderr_path, ignored);
  if (endpoint.rfind("ipc://", 0) == 0) std::filesystem::remove(endpoint.substr(6), ignored);
  return result;
}

std::string PointJson(const PointResult& r, int clients) {
  const Counters& c = r.counters;
  const double replies = std::max<double>(1, static_cast<double>(c.replies));
  char buffer[1024];
  std::snprintf(buffer, sizeof(buffer),
                "{\"seconds\":%.4f,\"replies\":%lld,\"applied\":%lld,\"stale\":%lld,"
                "\"refused_other\":%lld,\"replies_per_second\":%.1f,\"applied_per_second\":%.1f,"
                "\"env_steps_per_second\":%.0f,\"server_cpu_us_per_push\":%.3f,"
                "\"server_busiest_thread_cpu_us_per_push\":%.3f,\"server_threads\":%d,"
                "\"client_cpu_us_per_push\":%.3f,\"mean_round_trip_us\":%.2f,"
                "\"min_round_trip_us\":%.2f,"
                "\"server_cpu_share\":%.3f,\"server_lifetime_cpu_seconds\":%.4f,"
                "\"stopped_clients\":%lld,\"clients\":%d",
                r.seconds, static_cast<long long>(c.replies), static_cast<long long>(c.applied),
                static_cast<long long>(c.stale), static_cast<long long>(c.other),
                PerSecond(static_cast<double>(c.replies), r.seconds),
                PerSecond(static_cast<double>(c.applied), r.seconds),
                PerSecond(static_cast<double>(c.env_steps), r.seconds),
                1e6 * r.server_cpu_seconds / replies,
                1e6 * r.server_busiest_thread_cpu_seconds / replies, r.server_threads,
                1e6 * r.client_cpu_seconds / replies, 1e6 * c.round_trip_seconds / replies,
                1e6 * c.min_round_trip_seconds, PerSecond(r.server_cpu_seconds, r.seconds),
                r.server_lifetime_cpu_seconds, static_cast<long long>(r.stopped_clients), clients);
  std::string out = buffer;
  if (r.server_instructions > 0) {
    out += ",\"server_instructions_per_push\":" + std::to_string(r.server_instructions / replies);
  }
  if (!r.learner_report.empty() && r.learner_report.front() == '{') {
    out += ",\"learner_report\":" + r.learner_report;
  }
  if (!r.failure.empty()) out += ",\"failure\":\"" + JsonEscape(r.failure) + "\"";
  return out + "}";
}

double Median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  const size_t n = values.size();
  return n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

int Main(const Settings& settings) {
  TrainOptions options;  // the default model and rule, as taxi-learner runs them
  const std::string load_before = LoadAverage();
  const WorkerCost worker = MeasureWorker(options, settings.worker_seconds);
  std::vector<RecordedPush> pushes =
      RecordRealPushes(options, settings.recorded_pushes, 1, GradientEncoding::kSparseWhenSmaller);
  double push_bytes = 0, steps_per_push = 0;
  {
    std::string frame;
    for (RecordedPush& push : pushes) {
      PushFrame(&push, "load-00", 0, &frame);
      push_bytes += static_cast<double>(frame.size());
      steps_per_push += static_cast<double>(push.env_steps);
    }
    push_bytes /= static_cast<double>(pushes.size());
    steps_per_push /= static_cast<double>(pushes.size());
  }
  const size_t reply_bytes = WeightsReplyBytes(options);

  std::ostringstream points;
  int serial = 0;
  bool cpu_target = true, share_target = true;
  double worst_share = 1e9, worst_cpu = 0;
  for (size_t i = 0; i < settings.clients.size(); ++i) {
    const int k = settings.clients[i];
    std::vector<double> learner_rates, bare_rates, learner_cpu, shares, learner_ir, bare_ir;
    std::ostringstream samples;
    for (int repeat = 0; repeat < settings.repeats; ++repeat) {
      // Learner and bare back to back, the order alternating, so both see the same load.
      PointResult learner, bare;
      if (repeat % 2 == 0) {
        learner = RunPoint(settings, ServerKind::kLearner, k, &pushes, reply_bytes, serial++);
        bare = RunPoint(settings, ServerKind::kBare, k, &pushes, reply_bytes, serial++);
      } else {
        bare = RunPoint(settings, ServerKind::kBare, k, &pushes, reply_bytes, serial++);
        learner = RunPoint(settings, ServerKind::kLearner, k, &pushes, reply_bytes, serial++);
      }
      const double learner_rate =
          PerSecond(static_cast<double>(learner.counters.applied), learner.seconds);
      const double bare_rate = PerSecond(static_cast<double>(bare.counters.replies), bare.seconds);
      learner_rates.push_back(learner_rate);
      bare_rates.push_back(bare_rate);
      learner_cpu.push_back(1e6 * learner.server_cpu_seconds /
                            std::max<double>(1, static_cast<double>(learner.counters.replies)));
      shares.push_back(bare_rate > 0 ? learner_rate / bare_rate : 0);
      learner_ir.push_back(learner.server_instructions /
                           std::max<double>(1, static_cast<double>(learner.counters.replies)));
      bare_ir.push_back(bare.server_instructions /
                        std::max<double>(1, static_cast<double>(bare.counters.replies)));
      samples << (repeat ? "," : "") << "{\"learner\":" << PointJson(learner, k)
              << ",\"bare\":" << PointJson(bare, k) << "}";
      std::fprintf(stderr,
                   "learner_load: K=%d learner %.0f applied/s (%.2f us CPU/push), bare %.0f/s, "
                   "share %.2f\n",
                   k, learner_rate, learner_cpu.back(), bare_rate, shares.back());
    }
    const double share = Median(shares), cpu = Median(learner_cpu);
    worst_share = std::min(worst_share, share);
    worst_cpu = std::max(worst_cpu, cpu);
    share_target = share_target && share >= 0.8;
    cpu_target = cpu_target && cpu <= 10.0;
    char summary[768];
    std::snprintf(summary, sizeof(summary),
                  "{\"clients\":%d,\"learner_applied_per_second\":%.1f,"
                  "\"learner_env_steps_per_second\":%.0f,\"bare_replies_per_second\":%.1f,"
                  "\"share\":%.3f,\"learner_cpu_us_per_push\":%.3f,"
                  "\"learner_instructions_per_push\":%.0f,\"bare_instructions_per_reply\":%.0f,"
                  "\"samples\":[",
                  k, Median(learner_rates), Median(learner_rates) * steps_per_push,
                  Median(bare_rates), share, cpu, Median(learner_ir), Median(bare_ir));
    points << (i ? ",\n    " : "") << summary << samples.str() << "]}";
  }

  std::ostringstream json;
  json << "{\"benchmark\":\"learner_capacity\",\n"
       << "  \"machine\":{\"cpus\":" << std::thread::hardware_concurrency() << ",\"cpu_model\":\""
       << JsonEscape(CpuModel()) << "\",\"load_before\":\"" << load_before << "\",\"load_after\":\""
       << LoadAverage() << "\"},\n"
       << "  \"settings\":{\"transport\":\"" << settings.transport
       << "\",\"seconds\":" << settings.seconds << ",\"warmup\":" << settings.warmup
       << ",\"repeats\":" << settings.repeats
       << ",\"callgrind\":" << (settings.callgrind ? "true" : "false") << ",\"max_staleness\":"
       << (settings.max_staleness > 0 ? std::to_string(settings.max_staleness)
                                      : std::string("\"max(16, 2K)\""))
       << ",\"learner_args\":\"";
  for (const std::string& arg : settings.learner_args) json << JsonEscape(arg) << " ";
  json << "\"},\n"
       << "  \"model\":{\"shape\":\"" << JsonEscape(options.network_shape().Describe())
       << "\",\"game\":\"" << GameName(options.game.game)
       << "\",\"num_parameters\":" << options.network_shape().num_parameters()
       << ",\"t_max\":" << options.t_max << ",\"push_bytes_mean\":" << push_bytes
       << ",\"reply_bytes\":" << reply_bytes << ",\"env_steps_per_push\":" << steps_per_push
       << "},\n"
       << "  \"worker\":{\"rule_cpu_us_per_push\":" << worker.rule_us
       << ",\"encode_cpu_us_per_push\":" << worker.encode_us
       << ",\"decode_weights_cpu_us\":" << worker.decode_weights_us
       << ",\"env_steps_per_push\":" << worker.env_steps_per_push
       << ",\"rule_steps_per_cpu_second\":" << 1e6 * worker.env_steps_per_push / worker.rule_us
       << ",\"pushes_timed\":" << worker.pushes << "},\n"
       << "  \"points\":[\n    " << points.str() << "],\n"
       << "  \"targets\":{\"learner_cpu_us_per_push_max\":10,\"worst_learner_cpu_us_per_push\":"
       << worst_cpu << ",\"cpu_met\":" << (cpu_target ? "true" : "false")
       << ",\"share_min\":0.8,\"worst_share\":" << worst_share
       << ",\"share_met\":" << (share_target ? "true" : "false") << "}}\n";
  if (settings.out.empty()) {
    std::cout << json.str();
  } else {
    std::ofstream(settings.out) << json.str();
  }
  return 0;
}

}  // namespace
}  // namespace taxirl::bench

int main(int argc, char** argv) {
  using taxirl::bench::Settings;
  CLI::App app("learner_load: learner capacity against a bare ZeroMQ server", "learner_load");
  Settings settings;
  std::string bare_endpoint;
  size_t reply_bytes = 0;
  app.add_option("--learner", settings.learner, "The taxi-learner program")
      ->check(CLI::ExistingFile);
  app.add_option("--clients", settings.clients, "Client counts K")->delimiter(',');
  app.add_option("--seconds", settings.seconds, "Measured seconds per point")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--warmup", settings.warmup, "Seconds of load before measuring")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--repeats", settings.repeats, "Learner/bare pairs per K (medians reported)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--transport", settings.transport, "ipc (as taxi train) or tcp (loopback)")
      ->check(CLI::IsMember({"ipc", "tcp"}))
      ->capture_default_str();
  app.add_option("--max-staleness", settings.max_staleness,
                 "The learner's --max-staleness (0: max(16, 2K))")
      ->check(CLI::NonNegativeNumber);
  std::string learner_args;
  app.add_option("--learner-args", learner_args,
                 "More arguments for taxi-learner, space-separated (--learner-args='--x 1')");
  app.add_option("--recorded-pushes", settings.recorded_pushes, "Real pushes recorded")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--worker-seconds", settings.worker_seconds,
                 "CPU seconds spent timing the worker's rule alone")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app.add_option("--out", settings.out, "Write the JSON here instead of stdout");
  app.add_flag("--callgrind", settings.callgrind,
               "Run each server under valgrind's callgrind and report instructions per push "
               "(independent of the machine's load; rates are then meaningless)");
  app.add_option("--serve-bare", bare_endpoint, "(internal) run the bare server on this endpoint");
  app.add_option("--reply-bytes", reply_bytes, "(internal) the bare server's reply size");
  CLI11_PARSE(app, argc, argv);
  if (!bare_endpoint.empty()) return taxirl::bench::ServeBare(bare_endpoint, reply_bytes);
  if (settings.learner.empty()) {
    std::cerr << "learner_load: --learner: required the taxi-learner program, got nothing\n";
    return 2;
  }
  if (settings.clients.empty() ||
      *std::min_element(settings.clients.begin(), settings.clients.end()) < 1) {
    std::cerr << "learner_load: --clients: required counts >= 1\n";
    return 2;
  }
  std::istringstream words(learner_args);
  for (std::string word; words >> word;) settings.learner_args.push_back(word);
  std::error_code error;
  settings.self = std::filesystem::canonical("/proc/self/exe", error).string();
  if (error) {
    std::cerr << "learner_load: cannot find its own program: " << error.message() << "\n";
    return 1;
  }
  return taxirl::bench::Main(settings);
}
