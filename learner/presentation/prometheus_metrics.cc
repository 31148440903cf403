#include "learner/presentation/prometheus_metrics.h"

#include <cmath>
#include <cstdio>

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

void Family(std::string* out, const char* name, const char* type, const char* help, double value) {
  *out += std::string("# HELP ") + name + " " + help + "\n# TYPE " + name + " " + type + "\n" +
          name + " " + Value(value) + "\n";
}

}  // namespace

std::string PrometheusMetrics(const LearnerStats& stats, const std::vector<WorkerActivity>& workers,
                              std::chrono::steady_clock::time_point now) {
  std::string out;
  const auto count = [](int64_t n) { return static_cast<double>(n); };
  Family(&out, "taxirl_updates_total", "counter", "Gradient updates applied to the weights.",
         count(stats.updates));
  Family(&out, "taxirl_weights_version", "gauge", "Version of the global weights.",
         count(stats.version));
  Family(&out, "taxirl_env_steps_total", "counter", "Environment steps of every gradient received.",
         count(stats.env_steps));
  Family(&out, "taxirl_episodes_total", "counter", "Episodes the workers finished.",
         count(stats.episodes));
  Family(&out, "taxirl_env_steps_per_second", "gauge",
         "Environment steps per second since the first worker registered.", stats.steps_per_second);
  Family(&out, "taxirl_workers_alive", "gauge", "Workers registered and heard from recently.",
         stats.workers_alive);
  Family(&out, "taxirl_worker_registrations_total", "counter", "Worker registrations so far.",
         count(stats.workers_seen));
  Family(&out, "taxirl_rejected_stale_total", "counter",
         "Gradients rejected as computed from weights too old.", count(stats.rejected_stale));
  Family(&out, "taxirl_rejected_invalid_total", "counter",
         "Gradient pushes rejected: wrong size, not finite, impossible counters, the rules below.",
         count(stats.rejected_invalid));
  Family(&out, "taxirl_rejected_outlier_total", "counter",
         "Of the invalid: a gradient norm far above the recent accepted ones.",
         count(stats.rejected_outlier));
  Family(&out, "taxirl_rejected_implausible_total", "counter",
         "Of the invalid: a policy head whose actions' gradients do not sum to zero.",
         count(stats.rejected_implausible));
  Family(&out, "taxirl_malformed_frames_total", "counter",
         "Frames that did not parse or were not expected.", count(stats.malformed_frames));
  Family(&out, "taxirl_registrations_refused_total", "counter",
         "Registrations refused: id in use, too many workers, too many at once.",
         count(stats.registrations_refused));
  Family(&out, "taxirl_refused_handshakes_total", "counter",
         "CURVE handshakes refused: the client key is not on the allowed list.",
         count(stats.refused_handshakes));
  Family(&out, "taxirl_evaluations_total", "counter", "Exact scorings of the greedy policy.",
         count(stats.evaluations));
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
