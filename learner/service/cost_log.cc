#include "learner/service/cost_log.h"

#include <spdlog/spdlog.h>
#include <sys/resource.h>

#include <algorithm>

namespace taxirl {
namespace {

// User and system CPU of this process, every thread.
double ProcessCpuSeconds() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_utime.tv_sec + usage.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(usage.ru_utime.tv_usec + usage.ru_stime.tv_usec);
}

}  // namespace

void CostLog::Start(Clock::TimePoint now) {
  if (started_) return;
  started_ = now;
  cpu_seconds_at_start_ = ProcessCpuSeconds();
}

void CostLog::Log(const TrainingStats& stats, Clock::TimePoint now) const {
  const double cpu = ProcessCpuSeconds() - cpu_seconds_at_start_;
  const double pushes = static_cast<double>(std::max<int64_t>(stats.pushes, 1));
  const double live =
      started_ ? std::max(std::chrono::duration<double>(now - *started_).count(), 1e-9) : 1e-9;
  spdlog::info(fmt::runtime("learner: cost: {} pushes in {:.3f} s, {:.3f} s CPU (all threads), "
                            "{:.2f} us CPU per push; exact checks {:.4f} s ({:.1f}% of the "
                            "run); {} workers left out of a2c steps"),
               stats.pushes, live, cpu, 1e6 * cpu / pushes, stats.evaluation_seconds,
               100.0 * stats.evaluation_seconds / live, stats.a2c_left_out);
}

}  // namespace taxirl
