// LearnerService: the parameter server on the wire (SPEC 6), what taxi-learner runs.
//
// It wraps the run's Trainer (learner/training/trainer.h: the parameter server, the exact
// checks, the metrics, the stop rules, checkpoints, the report; the same one
// `taxi train --in-process` uses) with a ServerTransport (common/wire/transport.h), and
// speaks proto/taxirl.proto:
//   - Register -> RegisterReply (the game, the network shape, the learning-rule options),
//     or an Error ERROR_BUSY (the worker retries later) when the registration policy
//     refuses it (learner/service/worker_registry.h: no hijacking of a live id, at most
//     max_workers, a bounded rate of new ids);
//   - WeightsRequest -> WeightsReply;
//   - GradientPush -> Ack, followed in the same message by a WeightsReply when the
//     worker's copy (the push's held_version) is more than max_weights_lag versions old.
//     Before any of a push is used, its counters and its gradient pass PushAdmission
//     (learner/service/push_admission.h); a refused push is answered VERDICT_INVALID with
//     the rule, logged (at most 10 a second), and its counters are never added. a3c and
//     vpg apply each accepted gradient at once; a2c collects one gradient from every live
//     worker, or those that came before the step's deadline, then applies their mean and
//     answers them all (learner/service/a2c_round.h). A gradient older than max_staleness
//     versions is rejected and counted, as are gradients of the wrong size or not finite;
//   - Heartbeat both ways (Paranoid Pirate): a worker silent for
//     heartbeat_interval * heartbeat_liveness is forgotten;
//   - StatsRequest -> StatsReply (learner/service/stats_wire.h), for anyone (taxi status,
//     the launcher's progress line);
//   - anything else, or bytes that do not parse, or another protocol version: counted,
//     answered with an Error where there is a peer to answer; never fatal.
// Frames that arrived together are handled as one batch: each push is checked and applied
// in arrival order (A3C's order), then every push of the batch is answered, and the
// weights are encoded once per version and sent to every worker that needs them without
// a copy (ServerTransport::SendShared).
// The service checks after eval_interval / rollouts_summed_per_push() updates (as many env
// steps as in-process), and only while the checks have taken at most a tenth of its time;
// a check scores a snapshot on a thread of its own, so that pushes are applied meanwhile.
// An interrupt (SIGINT/SIGTERM through the flag given to Run) stops it too. When it stops
// it tells every worker to stop, and the trainer saves the checkpoint and report.json.
//
// The service's counters (its share of the run's, learner/training/run_counters.h) live on
// the serving thread; it publishes them to the trainer (Trainer::SetPeers) after every
// Serve() and before the end, and stats() reads the trainer's snapshot: a counter read
// from any thread never steps back.
//
// Time comes from LearnerOptions::clock. Thread safety: one thread calls Run() (or
// Serve()/Finish()); stats(), workers() and trainer()'s thread-safe reads may be called
// from any thread.
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "common/base/clock.h"
#include "common/base/log_limiter.h"
#include "common/base/status.h"
#include "common/training/experience.h"
#include "common/training/train_options.h"
#include "common/wire/transport.h"
#include "learner/service/a2c_round.h"
#include "learner/service/cost_log.h"
#include "learner/service/learner_options.h"
#include "learner/service/push_admission.h"
#include "learner/service/push_answer.h"
#include "learner/service/worker_registry.h"
#include "learner/training/parameter_server.h"
#include "learner/training/trainer.h"
#include "learner/training/training_stats.h"
#include "proto/taxirl.pb.h"

namespace taxirl {

// What the learner knows about the run, at any moment: the trainer's stats with the
// service's peers.
using LearnerStats = TrainingStats;

class LearnerService {
 public:
  // Frames handled as one batch at most: bounds the wait of the first push's answer.
  static constexpr int kMaxBatch = 64;

  // `options` and `learner` must be valid. With learner.resume and an existing checkpoint
  // file the server state is restored from it (Create fails if the file does not fit).
  // `config_text` (the effective options) goes to the metrics header and, with
  // ConfigFile::kWrite, to the run folder's config.
  static Result<std::unique_ptr<LearnerService>> Create(
      const TrainOptions& options, const LearnerOptions& learner,
      std::unique_ptr<ServerTransport> transport, const std::string& config_text = "",
      ConfigFile config_file = ConfigFile::kWrite);
  ~LearnerService();

  const std::string& endpoint() const { return transport_->endpoint(); }
  const TrainOptions& train_options() const { return options_; }
  const ParameterServer& server() const { return *server_; }
  // The run's trainer: its stats and metrics history may be read from any thread.
  const Trainer& trainer() const { return *trainer_; }
  // The service's time (WorkerActivity::last_heard is on it).
  const Clock& clock() const { return *clock_; }

  // Serves until a stop criterion holds or *interrupted becomes true, then Finish()es.
  // Returns the final stats; fails only when the transport itself failed.
  Result<LearnerStats> Run(const std::atomic<bool>* interrupted);

  // The pieces of Run(), for tests that drive the service step by step.
  // Waits up to `timeout` for a frame, then handles it and every frame already queued
  // behind it (at most kMaxBatch) as one batch, and the periodic duties (heartbeats,
  // forgetting, evaluation, checkpoints); returns true once training is over.
  Result<bool> Serve(std::chrono::milliseconds timeout);
  // Stops training (if not yet stopped, with `reason`), tells every worker to stop,
  // answers late frames for the drain time (less once no connection is left) and writes the
  // final checkpoint.
  Status Finish(const std::string& reason);

  // The stats as last published by the serving thread. Thread-safe.
  LearnerStats stats() const { return trainer_->stats(); }
  // The registered workers, as published by the serving thread about once a second (a
  // copy; may lag by that much). Thread-safe.
  std::vector<WorkerActivity> workers() const { return registry_.activity(); }

 private:
  LearnerService(const TrainOptions& options, const LearnerOptions& learner,
                 std::unique_ptr<ServerTransport> transport, std::unique_ptr<Trainer> trainer);

  void Handle(const ServerMessage& message);
  void HandleRegister(const ServerMessage& message, const wire::Register& request);
  // The registered worker a push of `kind` comes from, its push counted; nullptr when it is
  // not registered (the frame then counted as malformed and answered).
  WorkerRegistry::Worker* PushSender(const PeerId& peer, const std::string& worker_id,
                                     std::string_view kind, Clock::TimePoint now);
  void HandleGradient(const PeerId& peer, const wire::GradientPush& push);
  void HandleA2cGradient(const wire::GradientPush& push, double gradient_norm);
  // An experience push (impala): checked against the game (common/wire/experience_codec.h)
  // and its version, then the trainer makes the update of it.
  void HandleExperience(const PeerId& peer, const wire::ExperiencePush& push);
  // A push of either kind that broke a rule: counted, logged (rate-limited), told to the
  // trainer's cannot-learn rule, and answered as invalid with `why`.
  void RefusePush(PushAnswer answer, const Status& why, Clock::TimePoint now);
  // Applies the a2c step when it is due.
  void MaybeStepA2c();
  // Sends the Acks of the batch, and the weights to the workers that need them.
  void AnswerPushes();
  // The WeightsReply frame of the current version, encoded once per version.
  const std::shared_ptr<const std::string>& WeightsFrame();
  void SendStop(const PeerId& peer);
  void Reply(const PeerId& peer, wire::Envelope* envelope);
  void SendFrame(const PeerId& peer, std::string_view frame, SendMore more = SendMore::kNo);
  void CountMalformed(const PeerId& peer, wire::Error::Code code, const std::string& why);
  void Periodic();
  // Hands the service's counters to the trainer, for stats() and the metrics lines.
  void PublishPeers();

  // Everything below is owned by the thread that runs Serve().
  TrainOptions options_;
  LearnerOptions learner_;
  const Clock* clock_;
  std::unique_ptr<ServerTransport> transport_;
  std::unique_ptr<Trainer> trainer_;
  ParameterServer* server_;  // the trainer's
  NetworkShape shape_;

  WorkerRegistry registry_;
  PushAdmission admission_;
  A2cRound a2c_;
  LogLimiter refused_push_log_;
  CostLog cost_;
  // The service's share of the run's counters, published by PublishPeers (the admission
  // counts its outliers and implausible gradients, the transport its refused handshakes).
  PeerCounters peers_;

  // Reused buffers: once warm, the learner allocates nothing per push but what the
  // transport needs to hold a frame.
  wire::Envelope in_;
  wire::Envelope out_;
  std::string frame_;
  RolloutGradient update_;
  ExperienceBatch experience_;
  RolloutGradient a2c_mean_;
  Eigen::VectorXf weights_;
  std::vector<ServerMessage> batch_;
  std::vector<PushAnswer> answers_;
  std::vector<PushAnswer> a2c_answers_;
  std::shared_ptr<const std::string> weights_frame_;
  int64_t weights_frame_version_ = -1;

  bool finished_ = false;  // mirrors the trainer's finished(), for this thread
};

}  // namespace taxirl
