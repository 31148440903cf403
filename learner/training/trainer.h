// Trainer: one training run around a ParameterServer, the same in-process and distributed.
//
// The learning loop is one: workers (or in-process actors) make pushes with the run's
// learning rule (common/training/learning_rule.h) from the weights they hold, and every push, or
// every a2c step's mean of pushes, is one update. The two modes differ only in where
// pushes are made and how they travel: the learner service (learner/service/learner_service.h)
// takes them off the wire and calls Apply(); RunInProcess() makes them with actors in this
// process and calls Apply() the same way.
//
// It owns the parameter server and everything a run does besides computing gradients, each
// in a piece of its own:
//   - Apply(): hands a gradient to the server; the window since the last check keeps what
//     the metrics report about it (learner/training/check_window.h);
//   - Periodic(): an exact check (SPEC 4) when one is due (learner/training/exact_checks.h),
//     one line of metrics.jsonl (learner/training/metrics_log.h) and the progress line; the
//     stop rules (learner/training/stop_rules.h); a checkpoint every
//     checkpoint_interval_seconds (learner/training/run_checkpoint.h);
//   - Stop() and Finish(): the last check, the final checkpoint and report.json.
// The exact check scores a snapshot of the server's state every
// TrainOptions::updates_per_check() updates, in both modes: in-process on the owner thread, so
// that a seed gives the same run; the service's on a thread of its own
// (TrainerOptions::checks_on_own_thread), so that updates go on meanwhile. The files live in
// the run folder (learner/training/run_folder.h).
//
// The run's counters (learner/training/run_counters.h) are the server's, the trainer's (its
// checks) and the peers' (the service's, which it publishes with SetPeers), added up.
//
// Thread safety: one thread (the owner) calls everything except stats(), MetricsHistory(),
// stop_reason() and finished(), which any thread may call at any time (the dashboard does).
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "common/base/clock.h"
#include "common/base/status.h"
#include "common/training/experience.h"
#include "common/training/learning_rule.h"
#include "common/training/train_options.h"
#include "learner/experience/impala.h"
#include "learner/experience/ppo.h"
#include "learner/training/check_window.h"
#include "learner/training/exact_checks.h"
#include "learner/training/metrics_log.h"
#include "learner/training/parameter_server.h"
#include "learner/training/run_checkpoint.h"
#include "learner/training/run_counters.h"
#include "learner/training/run_folder.h"
#include "learner/training/stop_rules.h"
#include "learner/training/training_report.h"
#include "learner/training/training_stats.h"

namespace taxirl {

enum class ResumeMode { kFresh, kContinue };
// kKeep: <run>/config already holds the run's options (the learner started with it).
enum class ConfigFile { kWrite, kKeep };

struct TrainerOptions {
  // The run folder. Empty: no folder; then only TrainOptions::checkpoint and `metrics`, if
  // set, are written (tests, embedding). The programs always give one (DefaultRunDir).
  std::string run_dir;
  // kContinue: restore the run from its checkpoint when the file exists (and append to its
  // metrics); kFresh: a folder that already holds a run is an error.
  ResumeMode resume = ResumeMode::kFresh;
  // The effective options in the `--config` format, for the metrics header and, with
  // ConfigFile::kWrite, <run>/config; empty: none.
  std::string config_text;
  ConfigFile config_file = ConfigFile::kWrite;
  // The metrics file; empty: <run>/metrics.jsonl, or none without a run folder.
  std::string metrics;
  // Seconds between checkpoints while training (one is always written at the end); 0: only
  // at the end.
  double checkpoint_interval_seconds = 60.0;
  // Seconds between progress lines on stderr (at exact checks); 0: none.
  double progress_seconds = 1.0;
  // When > 0, the exact checks may take at most this share of the run's time (beyond a
  // first 20 ms): a check that would exceed it waits, however fast the updates come. The
  // service sets it; in-process training keeps its checks on the update count alone, so
  // that a seed gives the same run.
  double max_check_share = 0.0;
  // When true, a check scores its snapshot on a thread of its own (one check at a time)
  // while the owner thread applies updates; its metrics line reports the snapshot's
  // counters. A run stopped as solved then ends with the state that was scored solved: the
  // updates applied while that check ran are dropped. The service sets it.
  bool checks_on_own_thread = false;
  // Who runs it, for the report.
  RunDescription description;
  // The cannot-learn rule (learner/training/stop_rules.h): this many gradients refused in a
  // row, and none applied for cannot_learn_seconds (0: the count alone).
  int64_t cannot_learn_refusals = 200;
  double cannot_learn_seconds = 0.0;
  // Where the run's time comes from (its seconds, the stop rules, checkpoints, the checks'
  // share); must outlive the trainer. Tests give one they drive.
  const Clock* clock = Clock::Steady();
};

// What the process around the trainer counts of its peers (the service's workers): the
// service's share of the run's counters (its RunCounts; the others' counters stay 0), and
// how many workers are alive.
struct PeerCounters : RunCounts {
  int workers_alive = 0;
};

class Trainer {
 public:
  // Validates the options, makes the run folder's files and, with ResumeMode::kContinue and
  // an existing checkpoint, restores the server from it (failing if it does not fit).
  static Result<std::unique_ptr<Trainer>> Create(const TrainOptions& options,
                                                 const TrainerOptions& trainer);
  ~Trainer();

  const TrainOptions& options() const { return options_; }
  const TrainerOptions& trainer_options() const { return trainer_; }
  ParameterServer& server() { return *server_; }
  const ParameterServer& server() const { return *server_; }
  // The checkpoint file ("" when none is written) and the run folder ("" when none).
  const std::string& checkpoint_path() const { return checkpoint_; }
  const std::string& run_dir() const { return trainer_.run_dir; }
  bool resumed() const { return resumed_from_.has_value(); }

  // The run's clock starts (the first worker registered, or the in-process loop began).
  // Later calls do nothing.
  void Start();
  // The peers as they are now; stats() and the metrics lines report them from here on.
  void SetPeers(const PeerCounters& peers);

  // Applies `update` (computed from weight version `version`) to the server and records it;
  // `worker` names who computed it (its steps/s), empty when it is several workers' mean.
  ApplyResult Apply(const RolloutGradient& update, int64_t version, const std::string& worker);
  // Makes the update of an experience push collected with weight version `version`, at the
  // weights held now: IMPALA's gradient of it (learner/experience/impala.h), applied as
  // Apply() applies a pushed one, or PPO's epochs of minibatch steps over it
  // (learner/experience/ppo.h), one version (ParameterServer::ApplySteps). A batch more
  // than max_staleness versions old is refused as a stale gradient is. Requires a rule that
  // learns from experience.
  ApplyResult ApplyExperience(const ExperienceBatch& batch, int64_t version,
                              const std::string& worker);
  // A gradient refused before it reached the server (its counters or its norm broke a
  // rule, learner/service/push_admission.h): it counts towards "cannot learn" as a refusal by the
  // server does.
  void Refused(std::string_view reason);

  // The exact check when it is due, the stop rules and the periodic checkpoint. Returns
  // true once a stop rule holds (stats().stop_reason says which).
  bool Periodic();
  // Whether an exact check would run now (the update count and the time share allow it).
  bool CheckDue() const;
  // Ends training: the stop reason (if none held yet), a last check if updates came after
  // the previous one. Idempotent.
  void Stop(const std::string& reason);
  // After Stop(): the final checkpoint and report.json. A checkpoint that cannot be written
  // is returned as the error and kept in stats().checkpoint_error.
  Status Finish();

  // The in-process mode. Actor k stands for worker k of a distributed run: it is made as
  // that worker's rule is, MakeLearningRule(options, Rng::DeriveSeed(options.seed, k)),
  // and its pushes are counted as InProcessActorId(k)'s. The actors take turns: for a3c and
  // vpg each in turn copies the newest weights, makes one push and has it applied, as a
  // worker with no push in flight does (so no push is ever stale); for a2c every actor
  // makes its push from the same weights and the step applies their mean, as the service
  // does. Periodic() after every update, until a stop rule holds or *interrupted becomes
  // true; then Stop() and Finish(). A resumed run's actors continue from the checkpoint's
  // actor state.
  Result<TrainingStats> RunInProcess(std::span<LearningRule* const> actors,
                                     const std::atomic<bool>* interrupted);
  // The same for a rule that learns from experience (TrainOptions::algorithm impala): each
  // actor in turn copies the newest weights and collects a batch, and ApplyExperience()
  // makes the update of it.
  Result<TrainingStats> RunInProcess(std::span<ExperienceSource* const> actors,
                                     const std::atomic<bool>* interrupted);

  // Thread-safe snapshots: the stats now, and every line written to metrics.jsonl so far
  // (the header, resumes and checks, as JSON text without the newline).
  TrainingStats stats() const;
  std::vector<std::string> MetricsHistory() const { return metrics_.History(); }
  // Cheap thread-safe reads of the end: a stop rule held (the reason, "" before), and
  // Stop() has run.
  std::string stop_reason() const;
  bool finished() const;

 private:
  Trainer(const TrainOptions& options, const TrainerOptions& trainer);
  Status Open();
  // Restores the server from the checkpoint; resumed_from_ keeps where the run stood.
  Status Resume();
  // On the owner thread: takes the snapshot and runs the check (here or on its thread).
  void Check();
  // Publishes a scored check (ExactChecks::Publish): the stats, the metrics line, the
  // progress line.
  void Publish(ExactChecks::Snapshot snapshot, const ExactChecks::Scores& scores);
  // The stats with the server's figures `counters` and `version` at `at` (requires mutex_).
  TrainingStats StatsAt(const TrainingCounters& counters, int64_t version, double learning_rate,
                        Clock::TimePoint at) const;
  // The seconds trained at `at`, over every resumed part (requires mutex_).
  double SecondsAt(Clock::TimePoint at) const;
  Status WriteCheckpoint();
  // Records the server's answer to `update` from `worker`: a refusal for the stop rules, an
  // accepted update for the stop rules and the check window. Returns `result`.
  ApplyResult Record(const ApplyResult& result, const RolloutGradient& update,
                     const std::string& worker);
  // The in-process loop: `turn(k)` makes actor k's push and applies it (nothing yet while
  // an a2c step waits for the other actors), until a stop rule holds or *interrupted.
  Result<TrainingStats> RunTurns(const std::function<std::optional<ApplyResult>(size_t)>& turn,
                                 const std::atomic<bool>* interrupted);

  const TrainOptions options_;
  TrainerOptions trainer_;
  const Clock* clock_;
  std::string checkpoint_;
  std::unique_ptr<ParameterServer> server_;
  // Rules that learn from experience: the learner's half (the one of the run's algorithm),
  // and its copy of the weights.
  std::unique_ptr<ImpalaLearner> impala_;
  std::unique_ptr<PpoLearner> ppo_;
  uint64_t minibatch_seed_ = 0;  // PPO's minibatch orders derive from it
  Eigen::VectorXf learner_weights_;
  RolloutGradient experience_update_;
  std::optional<SavedRun> resumed_from_;  // without its weights, which are the server's
  MetricsLog metrics_;

  // The owner thread's: the checks, their window, the stop rules, the in-process actors.
  std::unique_ptr<ExactChecks> checks_;
  CheckWindow window_;
  StopRules stop_rules_;
  std::vector<ActorState*> actors_;  // the in-process actors, for their state in checkpoints
  size_t next_actor_ = 0;            // whose turn it is: a resumed run goes on with it
  Clock::TimePoint last_checkpoint_;
  double last_progress_seconds_ = -1e300;  // the check's thread's while one is in flight

  mutable std::mutex mutex_;  // guards everything below
  std::optional<Clock::TimePoint> started_;
  std::optional<Clock::TimePoint> stopped_;  // the run's seconds end here, not after a drain
  PeerCounters peers_;
  TrainingStats checked_;  // the fields the last check set, and the end
  // The state the first solved check scored, kept until the run stops on it.
  std::optional<ParameterServerState> solved_state_;
};

}  // namespace taxirl
