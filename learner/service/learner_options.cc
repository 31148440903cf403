#include "learner/service/learner_options.h"

#include <optional>
#include <string>

#include "common/cli/cli.h"

namespace taxirl {

Status LearnerOptions::Validate() const {
  if (bind.empty()) return Status::InvalidArgument("bind: required an endpoint, got nothing");
  if (heartbeat_interval.count() < 1) {
    return Status::InvalidArgument("heartbeat-ms: required >= 1, got " +
                                   std::to_string(heartbeat_interval.count()));
  }
  if (heartbeat_liveness < 1) {
    return Status::InvalidArgument("heartbeat-liveness: required >= 1, got " +
                                   std::to_string(heartbeat_liveness));
  }
  if (!(checkpoint_interval_seconds >= 0)) {
    return Status::InvalidArgument("checkpoint-interval: required >= 0 seconds");
  }
  if (a2c_step_deadline.count() < 1) {
    return Status::InvalidArgument("a2c-deadline-ms: required >= 1, got " +
                                   std::to_string(a2c_step_deadline.count()));
  }
  if (max_workers < 1 || max_workers > kMaxWorkersLimit) {
    return Status::InvalidArgument("max-workers: required 1 to " +
                                   std::to_string(kMaxWorkersLimit) + ", got " +
                                   std::to_string(max_workers));
  }
  if (!(cannot_learn_seconds > 0 && cannot_learn_seconds <= 1e6)) {
    return Status::InvalidArgument("cannot-learn-seconds: required in (0, 1e6], got " +
                                   std::to_string(cannot_learn_seconds));
  }
  if (!(max_check_share >= 0 && max_check_share <= 1)) {
    return Status::InvalidArgument("max-check-share: required in [0, 1], got " +
                                   std::to_string(max_check_share));
  }
  if (curve_key.empty() != curve_allowed.empty()) {
    return Status::InvalidArgument(
        "curve-key and curve-allowed: required both (CURVE on) or neither, got only one");
  }
  if (clock == nullptr) return Status::InvalidArgument("clock: required one, got none");
  return Status::Ok();
}

void AddLearnerOptions(CLI::App* app, LearnerOptions* options) {
  std::optional<cli::HelpGroup> group;
  group.emplace(app, cli::kServiceGroup);
  app->add_option("--bind", options->bind,
                  "Endpoint to listen on: tcp://HOST:PORT (PORT * picks a free one), ipc://PATH")
      ->capture_default_str();
  app->add_option_function<int64_t>(
         "--heartbeat-ms",
         [options](int64_t ms) { options->heartbeat_interval = std::chrono::milliseconds(ms); },
         "Milliseconds between heartbeats, both ways")
      ->check(CLI::PositiveNumber)
      ->default_str(std::to_string(options->heartbeat_interval.count()));
  app->add_option("--heartbeat-liveness", options->heartbeat_liveness,
                  "Missed heartbeats after which a worker is forgotten")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app->add_option("--curve-key", options->curve_key,
                  "CURVE key pair of the learner (taxi keygen); turns encryption on");
  app->add_option("--curve-allowed", options->curve_allowed,
                  "File of the worker public keys let in (their .pub files, concatenated)");
  app->add_option("--workers", options->launched_workers,
                  "Workers the run is launched with (reported)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app->add_option_function<int64_t>(
         "--a2c-deadline-ms",
         [options](int64_t ms) { options->a2c_step_deadline = std::chrono::milliseconds(ms); },
         "a2c: milliseconds a synchronous step waits for every live worker")
      ->check(CLI::PositiveNumber)
      ->default_str(std::to_string(options->a2c_step_deadline.count()));
  app->add_option("--max-workers", options->max_workers,
                  "Most workers registered at once; more are refused")
      ->check(CLI::Range(1, LearnerOptions::kMaxWorkersLimit))
      ->capture_default_str();
  app->add_option("--cannot-learn-seconds", options->cannot_learn_seconds,
                  "Stop as cannot-learn when pushes come but none was applied for this long")
      ->check(CLI::Range(1e-3, 1e6))
      ->capture_default_str();

  group.emplace(app, cli::kOutputGroup);
  app->add_option("--checkpoint-interval", options->checkpoint_interval_seconds,
                  "Seconds between checkpoints while training (0: only at the end)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  app->add_option("--run-dir", options->run_dir,
                  "Folder of the run: config, checkpoint, metrics.jsonl, report.json "
                  "(default: runs/<algorithm>-<game>-seed<S>-<UTC time>)");
  app->add_flag("--resume", options->resume, "Continue the run from its checkpoint if it has one");
  app->add_option("--metrics", options->metrics,
                  "File for one JSON line per exact check (default: metrics.jsonl of the run)");
  app->add_option("--progress-interval", options->progress_seconds,
                  "Seconds between progress lines on stderr (0: none)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
}

}  // namespace taxirl
