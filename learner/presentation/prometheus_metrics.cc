#include "learner/presentation/prometheus_metrics.h"

#include <cmath>
#include <cstdio>
#include <string_view>

namespace taxirl {
namespace {

// A sample value as Prometheus reads it: shortest round-trip text, NaN and infinities by
// their Go names.
std::string Value(double value) {
  if (std::isnan(value)) return "NaN";
  if (std::isinf(value)) return value > 0 ? "+Inf" : "-Inf";
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.17g", value);
  return buffer;
}

// A label value: backslash, double quote and newline escaped.
std::string LabelValue(const std::string& text) {
  std::string out;
  for (char c : text) {
    if (c == '\\' || c == '"') out += '\\';
    if (c == '\n') {
      out += "\\n";
      continue;
    }
    out += c;
  }
  return out;
}

void Family(std::string* out, std::string_view name, std::string_view type, std::string_view help,
            double value) {
  const std::string family(name);
  *out += "# HELP " + family + " " + std::string(help) + "\n# TYPE " + family + " " +
          std::string(type) + "\n" + family + " " + Value(value) + "\n";
}

}  // namespace

std::string PrometheusMetrics(const TrainingStats& stats,
                              const std::vector<WorkerActivity>& workers, Clock::TimePoint now) {
  std::string out;
  for (const RunCounter& counter : kRunCounters) {
    Family(&out, PrometheusName(counter), "counter", counter.help,
           static_cast<double>(stats.*counter.member));
  }
  Family(&out, "taxirl_weights_version", "gauge", "Version of the global weights.",
         static_cast<double>(stats.version));
  Family(&out, "taxirl_workers_alive", "gauge", "Workers registered and heard from recently.",
         stats.workers_alive);
  Family(&out, "taxirl_env_steps_per_second", "gauge",
         "Environment steps per second since the first worker registered.", stats.steps_per_second);
  Family(&out, "taxirl_exact_score", "gauge",
         "Exact expected return of the greedy policy at the last scoring.", stats.score.score);
  Family(&out, "taxirl_exact_optimal_score", "gauge", "Exact expected return of an optimal policy.",
         stats.score.optimal_score);
  Family(&out, "taxirl_exact_gap", "gauge", "Optimal score minus the greedy policy's score.",
         stats.score.gap);
  Family(&out, "taxirl_optimal_action_share_ratio", "gauge",
         "Share of reachable states where the greedy action is optimal.",
         stats.score.optimal_action_share);
  Family(&out, "taxirl_solved", "gauge", "1 when the last scoring found the gap below the bar.",
         stats.score.solved ? 1 : 0);
  Family(&out, "taxirl_training_seconds", "gauge", "Seconds of training so far.", stats.seconds);
  Family(&out, "taxirl_finished", "gauge", "1 once training has stopped.", stats.finished ? 1 : 0);
  if (stats.last_checkpoint) {
    Family(&out, "taxirl_last_checkpoint_timestamp_seconds", "gauge",
           "Unix time of the last checkpoint written.",
           std::chrono::duration<double>(stats.last_checkpoint->time_since_epoch()).count());
  }
  out +=
      "# HELP taxirl_worker_env_steps_per_second Environment steps per second of one worker.\n"
      "# TYPE taxirl_worker_env_steps_per_second gauge\n";
  for (const WorkerActivity& w : workers) {
    out += "taxirl_worker_env_steps_per_second{worker=\"" + LabelValue(w.id) + "\"} " +
           Value(w.steps_per_second) + "\n";
  }
  out +=
      "# HELP taxirl_worker_last_heard_seconds Seconds since one worker was last heard from.\n"
      "# TYPE taxirl_worker_last_heard_seconds gauge\n";
  for (const WorkerActivity& w : workers) {
    out += "taxirl_worker_last_heard_seconds{worker=\"" + LabelValue(w.id) + "\"} " +
           Value(std::chrono::duration<double>(now - w.last_heard).count()) + "\n";
  }
  return out;
}

}  // namespace taxirl
