// What the machine charges for the operations a push costs besides its arithmetic:
// a system call, and a wake-up of a blocked thread in this process or in another process, on
// the same processor or on the other one. A ZeroMQ round trip is a dozen system calls and
// three to six wake-ups on each side, so these figures bound what any learner built on it can
// reach here. Each wake-up figure is one ping-pong round trip over a pair of eventfds: two
// wake-ups and four system calls.
//
//   build/bench/platform_bench --benchmark_min_time=0.5s
#include <benchmark/benchmark.h>
#include <sched.h>
#include <sys/eventfd.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdint>
#include <thread>

namespace {

// Processors 0 and 1 when the machine has them; the benchmark is skipped otherwise.
bool Pin(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  return sched_setaffinity(0, sizeof(set), &set) == 0;
}

void Signal(int fd) {
  const uint64_t one = 1;
  if (write(fd, &one, sizeof(one)) != sizeof(one)) _exit(1);
}

void Wait(int fd) {
  uint64_t value = 0;
  if (read(fd, &value, sizeof(value)) != sizeof(value)) _exit(1);
}

// The partner answers every ping with a pong, `rounds` times.
void Answer(int ping, int pong, int64_t rounds) {
  for (int64_t i = 0; i < rounds; ++i) {
    Wait(ping);
    Signal(pong);
  }
}

void BM_SystemCall(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(syscall(SYS_getpid));
}
BENCHMARK(BM_SystemCall);

// range(0): the partner's processor (0: the same as this thread's, 1: the other).
void BM_ThreadWakeupRoundTrip(benchmark::State& state) {
  if (!Pin(0)) return state.SkipWithError("cannot pin to processor 0");
  const int partner_cpu = static_cast<int>(state.range(0));
  const int ping = eventfd(0, 0), pong = eventfd(0, 0);
  const int64_t rounds = state.max_iterations;
  std::thread partner([&] {
    if (!Pin(partner_cpu)) _exit(1);
    Answer(ping, pong, rounds);
  });
  for (auto _ : state) {
    Signal(ping);
    Wait(pong);
  }
  // Google Benchmark runs exactly max_iterations here (no time limit inside one run).
  partner.join();
  close(ping);
  close(pong);
}
BENCHMARK(BM_ThreadWakeupRoundTrip)->Arg(0)->Arg(1)->Iterations(20000);

void BM_ProcessWakeupRoundTrip(benchmark::State& state) {
  if (!Pin(0)) return state.SkipWithError("cannot pin to processor 0");
  const int partner_cpu = static_cast<int>(state.range(0));
  const int ping = eventfd(0, 0), pong = eventfd(0, 0);
  const int64_t rounds = state.max_iterations;
  const pid_t child = fork();
  if (child == 0) {
    if (!Pin(partner_cpu)) _exit(1);
    Answer(ping, pong, rounds);
    _exit(0);
  }
  if (child < 0) return state.SkipWithError("fork failed");
  for (auto _ : state) {
    Signal(ping);
    Wait(pong);
  }
  int status = 0;
  waitpid(child, &status, 0);
  close(ping);
  close(pong);
}
BENCHMARK(BM_ProcessWakeupRoundTrip)->Arg(0)->Arg(1)->Iterations(20000);

}  // namespace

BENCHMARK_MAIN();
