// Trainer: one training run around a ParameterServer, the same in-process and distributed.
//
// The learning loop is one: workers (or in-process actors) make pushes with the run's
// learning rule (common/training/learning_rule.h) from the weights they hold, and every push, or
// every a2c step's mean of pushes, is one update. The two modes differ only in where
// pushes are made and how they travel: the learner service (learner/service/learner_service.h)
// takes them off the wire and calls Apply(); RunInProcess() makes them with actors in this
// process and calls Apply() the same way.
//
// It owns the parameter server and everything a run does besides computing gradients:
//   - Apply(): hands a gradient to the server and keeps what the metrics report about it
//     (losses, entropy, gradient norm, steps per worker);
//   - Periodic(): every eval_interval updates an exact check (SPEC 4) of the greedy and the
//     stochastic policy, one line of metrics.jsonl and the progress line; the stop criteria
//     (solved, max-steps, max-seconds); a checkpoint every checkpoint_interval_seconds;
//   - Stop() and Finish(): the last check, the final checkpoint and report.json.
// The exact check scores a snapshot of the server's state every
// TrainOptions::updates_per_check() updates, in both modes. In-process it runs on the owner
// thread, so that a seed gives the same run; the service scores it on a thread of its own
// (TrainerOptions::checks_on_own_thread), so that updates go on meanwhile. The files live
// in the run folder (learner/training/run_folder.h).
//
// Thread safety: one thread (the owner) calls everything except stats() and
// MetricsHistory(), which any thread may call at any time (the dashboard does).
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "common/base/status.h"
#include "common/files/checkpoint.h"
#include "common/net/actor_critic_net.h"
#include "common/training/experience.h"
#include "common/training/learning_rule.h"
#include "common/training/train_options.h"
#include "learner/experience/impala.h"
#include "learner/training/parameter_server.h"
#include "learner/training/run_folder.h"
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
  // A run that cannot learn stops with kCannotLearn (SPEC 7: a non-zero exit): when this
  // many gradients in a row were refused and none was applied for cannot_learn_seconds
  // (0: the count alone). 200 refusals in a row never happen to a run that learns (a
  // stale push means others were applied); in-process, where every refusal is the run's
  // own, the count alone decides. The service adds the seconds, so that a hostile peer's
  // refused flood between two real updates cannot stop the run.
  int64_t cannot_learn_refusals = 200;
  double cannot_learn_seconds = 0.0;
};

// The stop reason of a run that cannot learn (every gradient refused).
inline constexpr char kCannotLearn[] = "cannot-learn";

// The name of in-process actor k: the id `taxi train` gives worker k ("worker-0").
std::string InProcessActorId(size_t k);

// What the process around the trainer knows about its peers (the service's workers).
struct PeerCounters {
  int workers_alive = 0;
  int64_t workers_seen = 0;
  int64_t rejected_undecodable = 0;  // gradients that did not decode: invalid, not applied
  int64_t malformed_frames = 0;
  int64_t pushes = 0;
  int64_t a2c_left_out = 0;
  int64_t rejected_outlier = 0;      // of rejected_undecodable: norm outliers
  int64_t rejected_implausible = 0;  // of rejected_undecodable: not a softmax policy's
  int64_t registrations_refused = 0;
  int64_t refused_handshakes = 0;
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
  bool resumed() const { return resumed_; }

  // The run's clock starts (the first worker registered, or the in-process loop began).
  // Later calls do nothing.
  void Start();
  // The peers as they are now; stats() and the metrics lines report them.
  void SetPeers(const PeerCounters& peers);

  // Applies `update` (computed from weight version `version`) to the server and records it;
  // `worker` names who computed it (its steps/s), empty when it is several workers' mean.
  ApplyResult Apply(const RolloutGradient& update, int64_t version, const std::string& worker);
  // Makes the update of an experience push collected with weight version `version`: the
  // learner's gradient of it at the weights held now (learner/experience/impala.h), applied
  // as Apply() applies a pushed one. Requires a rule that learns from experience.
  ApplyResult ApplyExperience(const ExperienceBatch& batch, int64_t version,
                              const std::string& worker);
  // A gradient refused before it reached the server (its counters or its norm broke a
  // rule, learner/service/push_admission.h): it counts towards "cannot learn" as a refusal by the
  // server does.
  void Refused(std::string_view reason);

  // The exact check when it is due, the stop criteria and the periodic checkpoint. Returns
  // true once a stop criterion holds (stats().stop_reason says which).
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
  // does. Periodic() after every update, until a stop criterion holds or *interrupted
  // becomes true; then Stop() and Finish(). A resumed run's actors continue from the
  // checkpoint's actor state.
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
  std::vector<std::string> MetricsHistory() const;
  // Cheap thread-safe reads of the end: a stop criterion held (the reason, "" before), and
  // Stop() has run.
  std::string stop_reason() const;
  bool finished() const;

 private:
  using Clock = std::chrono::steady_clock;

  // What a check scores and reports: the server's state and the owner thread's
  // bookkeeping since the previous check, at one moment.
  struct CheckSnapshot {
    ParameterServerState state;
    double learning_rate = 0.0;
    Clock::time_point taken;
    double copy_seconds = 0.0;  // the owner thread's share of the check
    std::optional<double> sampled_return, policy_loss, entropy, value_loss, gradient_norm;
    std::map<std::string, double> worker_steps_per_second;
  };

  Trainer(const TrainOptions& options, const TrainerOptions& trainer);
  Status Open();
  Status Resume();
  // On the owner thread: the check now, or handed to the check thread.
  void Check();
  CheckSnapshot TakeCheckSnapshot();
  // Scores the snapshot with eval_net_ and publishes it (stats, metrics line, progress):
  // on the check thread, or on the owner thread when no check is in flight.
  void ScoreAndPublish(CheckSnapshot snapshot);
  void CheckThreadLoop();
  // Returns once no check is in flight; then stops the check thread.
  void StopCheckThread();
  bool CheckInFlight() const;
  // The stats with the server's figures of `state` at `at` (requires mutex_).
  TrainingStats StatsAt(const TrainingCounters& counters, int64_t version, double learning_rate,
                        Clock::time_point at) const;
  void WriteMetricsLine(const nlohmann::ordered_json& line);
  // Whether the cannot-learn rule holds at `now`; if so *why says so, with the likely
  // causes.
  bool CannotLearn(Clock::time_point now, std::string* why) const;
  Status WriteCheckpoint();
  // The in-process loop: `turn(k)` makes actor k's push and applies it (nothing yet while
  // an a2c step waits for the other actors), until a stop criterion or *interrupted.
  Result<TrainingStats> RunTurns(const std::function<std::optional<ApplyResult>(size_t)>& turn,
                                 const std::atomic<bool>* interrupted);
  // Restores every actor's state from the resumed checkpoint, if it holds one.
  Status RestoreActors();
  // The actors' states, each named under its actor's id.
  std::vector<NamedRngState> SaveActors();
  double SecondsAt(Clock::time_point at) const;  // requires mutex_

  const TrainOptions options_;
  TrainerOptions trainer_;
  std::string checkpoint_;
  std::unique_ptr<ParameterServer> server_;
  std::unique_ptr<ActorCriticNet> eval_net_;
  // Rules that learn from experience: the learner's half, and its copy of the weights.
  std::unique_ptr<ImpalaLearner> impala_;
  Eigen::VectorXf learner_weights_;
  RolloutGradient experience_update_;
  std::vector<ActorState*> actors_;  // the in-process actors, for their state in checkpoints
  size_t next_actor_ = 0;            // whose turn it is: a resumed run goes on with it
  std::vector<NamedRngState> resumed_actor_state_;
  bool resumed_ = false;
  std::ofstream metrics_;
  std::string metrics_path_;
  bool metrics_failed_ = false;  // logged once; the run goes on without the file

  // The owner thread's bookkeeping between checks.
  int64_t updates_at_last_check_ = -1;
  int64_t episodes_at_last_check_ = 0;
  double returns_at_last_check_ = 0.0;
  double seconds_at_last_check_ = 0.0;
  double last_progress_seconds_ = -1e300;
  double policy_loss_sum_ = 0.0, value_loss_sum_ = 0.0, entropy_sum_ = 0.0;
  int64_t policy_losses_ = 0, value_losses_ = 0;
  double gradient_norm_sum_ = 0.0;
  int64_t gradient_norms_ = 0;
  std::map<std::string, int64_t> worker_steps_;  // env steps since the last check
  Clock::time_point last_checkpoint_;
  // The cannot-learn rule's state: refusals since the last applied gradient, the last
  // reason, and when the last one was applied (or the run started).
  int64_t refused_in_a_row_ = 0;
  std::string last_refusal_;
  std::optional<Clock::time_point> last_applied_;

  mutable std::mutex mutex_;  // guards everything below
  std::optional<Clock::time_point> started_;
  std::optional<Clock::time_point> stopped_;  // the run's seconds end here, not after a drain
  double seconds_before_resume_ = 0.0;
  int64_t env_steps_at_start_ = 0;
  PeerCounters peers_;
  TrainingStats checked_;  // the fields the last check set, and the end
  std::vector<std::string> history_;
  // The state the first solved check scored, kept until the run stops on it.
  std::optional<ParameterServerState> solved_state_;

  // The check thread (checks_on_own_thread): started with the first check, it owns
  // eval_net_, the metrics file and the progress clock while a check is in flight.
  std::thread check_thread_;
  mutable std::mutex check_mutex_;  // guards the three below
  std::condition_variable check_changed_;
  std::optional<CheckSnapshot> posted_check_;
  bool check_in_flight_ = false;
  bool check_thread_quit_ = false;
};

}  // namespace taxirl
