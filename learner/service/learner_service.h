// LearnerService: the parameter server on the wire (SPEC 6), what taxi-learner runs.
//
// It wraps a ParameterServer (the global weights, the shared RMSProp, the version and the
// counters) with a ServerTransport (common/wire/transport.h) and speaks proto/taxirl.proto:
//   - Register -> RegisterReply (the game, the network shape, the learning-rule options),
//     or an Error ERROR_BUSY (the worker retries later) when the id is in use by another
//     live connection (no hijacking), when max_workers are registered, or when new ids
//     come faster than kRegistrationsPerSecond;
//   - WeightsRequest -> WeightsReply;
//   - GradientPush -> Ack, followed in the same message by a WeightsReply when the
//     worker's copy (the push's held_version) is more than max_weights_lag versions old. a3c and
//     vpg apply each accepted gradient at once; a2c collects one gradient from every live worker
//     (or those that came before the step's deadline; one left out is not waited for again
//     until it pushes), then applies their mean and answers them all
//     (learner/training/a2c_step.h). Before any of a push is used, its counters and its gradient
//     pass PushAdmission (learner/service/push_admission.h: counters the rollouts can hold, a
//     finite norm not far above the recent ones, a policy head whose actions' gradients sum to
//     zero); a refused push is answered VERDICT_INVALID with the rule, logged (at most 10 a
//     second), and its counters are never added. A gradient older than max_staleness
//     versions is rejected and counted, as are gradients of the wrong size or not finite;
//   - Heartbeat both ways (Paranoid Pirate): a worker silent for
//     heartbeat_interval * heartbeat_liveness is forgotten;
//   - StatsRequest -> StatsReply, for anyone (taxi status, the launcher's progress line);
//   - anything else, or bytes that do not parse, or another protocol version: counted,
//     answered with an Error where there is a peer to answer; never fatal.
// Frames that arrived together are handled as one batch: each push is checked and applied
// in arrival order (A3C's order), then every push of the batch is answered, and the
// weights are encoded once per version and sent to every worker that needs them without
// a copy (ServerTransport::SendShared).
// Everything a run does besides the protocol (the exact checks, the metrics file, the stop
// criteria, checkpoints, the report) is the Trainer's (learner/training/trainer.h), the same one
// `taxi train --in-process` uses. The service checks after eval_interval /
// rollouts_summed_per_push() updates (as many env steps as in-process), and only while the
// checks have taken at most a tenth of its time; a check scores a snapshot on a thread of
// its own, so that pushes are applied meanwhile. An interrupt (SIGINT/SIGTERM through the flag
// given to Run) stops it too. When it stops it tells every worker to stop, and the trainer saves
// the checkpoint and report.json.
//
// Thread safety: one thread calls Run() (or Serve()/Finish()); stats() may be called from
// any thread.
#pragma once

#include <Eigen/Core>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "common/base/log_limiter.h"
#include "common/base/status.h"
#include "common/training/experience.h"
#include "common/training/train_options.h"
#include "common/wire/transport.h"
#include "learner/service/learner_options.h"
#include "learner/service/push_admission.h"
#include "learner/service/token_bucket.h"
#include "learner/training/a2c_step.h"
#include "learner/training/parameter_server.h"
#include "learner/training/trainer.h"
#include "learner/training/training_stats.h"
#include "proto/taxirl.pb.h"

namespace taxirl {

// What the learner knows about the run, at any moment: the trainer's stats with the
// service's peers.
using LearnerStats = TrainingStats;

// One registered worker as the learner sees it (the dashboard's table). Counters start
// at its registration.
struct WorkerActivity {
  std::string id;
  uint64_t seed = 0;
  int64_t pushes = 0;    // gradients received
  int64_t rejected = 0;  // of them: stale, invalid, duplicate
  int64_t env_steps = 0;
  double steps_per_second = 0.0;  // over the last publication interval
  std::chrono::steady_clock::time_point last_heard;
};

class LearnerService {
 public:
  // Frames handled as one batch at most: bounds the wait of the first push's answer.
  static constexpr int kMaxBatch = 64;
  // Registrations of new worker ids: on average at most this many per second, and this
  // many at once. A real fleet registers once per worker (a launcher's 256 in a few
  // seconds); a flood of fake ids is refused cheaply.
  static constexpr double kRegistrationsPerSecond = 50;
  static constexpr double kRegistrationBurst = 100;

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

  LearnerStats stats() const;
  // The registered workers, as published by the serving thread about once a second (a
  // copy; may lag by that much). Thread-safe.
  std::vector<WorkerActivity> workers() const;

 private:
  using Clock = std::chrono::steady_clock;
  struct Worker {
    PeerId peer;
    Clock::time_point last_heard;
    Clock::time_point last_sent;
    uint64_t seed = 0;
    int64_t pushes = 0;
    int64_t rejected = 0;
    int64_t env_steps = 0;
    int64_t env_steps_published = 0;  // env_steps at the last PublishWorkers
    // With CURVE, the client key that registered this id: the only one that may use it.
    std::string key = {};
    // a2c: left out of a step by its deadline; not waited for again until it pushes (a
    // peer that registers and only heartbeats costs the run one deadline, not one each
    // step).
    bool a2c_excused = false;
  };
  // A push handled in this batch, answered once the batch is done.
  struct Answer {
    std::string worker_id;
    wire::Ack::Verdict verdict = wire::Ack::VERDICT_APPLIED;
    std::string reason;
    bool want_weights = false;
    int64_t held_version = 0;
    double gradient_norm = 0.0;  // a2c: fed to the admission window once the step is applied
    int64_t env_steps = 0;       // a2c: added to the worker's once the step is applied
  };

  LearnerService(const TrainOptions& options, const LearnerOptions& learner,
                 std::unique_ptr<ServerTransport> transport, std::unique_ptr<Trainer> trainer);

  void Handle(const ServerMessage& message);
  void HandleRegister(const PeerId& peer, const wire::Register& request);
  void HandleGradient(const PeerId& peer, const wire::GradientPush& push);
  void HandleA2cGradient(const wire::GradientPush& push, double gradient_norm);
  // An experience push (impala): checked against the game (common/wire/experience_codec.h)
  // and its version, then the trainer makes the update of it.
  void HandleExperience(const PeerId& peer, const wire::ExperiencePush& push);
  // Answers a refused registration with ERROR_BUSY (the worker retries) and counts it.
  void RefuseRegister(const PeerId& peer, const std::string& why);
  void MaybeStepA2c();
  // Sends the Acks of the batch, and the weights to the workers that need them.
  void AnswerPushes();
  // The WeightsReply frame of the current version, encoded once per version.
  const std::shared_ptr<const std::string>& WeightsFrame();
  void SendStop(const PeerId& peer);
  void Reply(const PeerId& peer, wire::Envelope* envelope);
  void SendFrame(const PeerId& peer, std::string_view frame, SendMore more = SendMore::kNo);
  void CountMalformed(const PeerId& peer, wire::Error::Code code, const std::string& why);
  // False when the frame names a live worker id that another client key registered.
  bool KeyMayUse(const wire::Envelope& envelope, const std::string& peer_key) const;
  // The worker a frame claims to come from, if it is registered at that peer.
  Worker* FindWorker(const std::string& worker_id, const PeerId& peer);
  void Periodic();
  // Copies the workers table for workers(), at most once per kWorkersPublishPeriod.
  void PublishWorkers(std::chrono::steady_clock::time_point now);
  PeerCounters Peers() const;
  void FillStats(wire::StatsReply* reply) const;
  void LogCost(const LearnerStats& stats) const;

  // Everything below is owned by the thread that runs Serve(), except where a member says
  // it is guarded by stats_mutex_ (stats() reads those from any thread).
  TrainOptions options_;
  LearnerOptions learner_;
  std::unique_ptr<ServerTransport> transport_;
  std::unique_ptr<Trainer> trainer_;
  ParameterServer* server_;  // the trainer's
  NetworkShape shape_;

  std::map<std::string, Worker> workers_;  // by worker id
  PushAdmission admission_;
  TokenBucket registrations_;
  LogLimiter register_log_, forget_log_, refuse_log_, refused_push_log_;
  A2cStep a2c_step_;
  std::map<std::string, Answer> a2c_answers_;  // by worker id: the pushes in a2c_step_
  RolloutGradient a2c_mean_;
  std::vector<std::string> a2c_contributors_;

  // Reused buffers: once warm, the learner allocates nothing per push but what the
  // transport needs to hold a frame.
  wire::Envelope in_;
  wire::Envelope out_;
  std::string frame_;
  RolloutGradient update_;
  ExperienceBatch experience_;
  Eigen::VectorXf weights_;
  std::vector<ServerMessage> batch_;
  std::vector<Answer> answers_;
  std::shared_ptr<const std::string> weights_frame_;
  int64_t weights_frame_version_ = -1;

  bool finished_ = false;  // mirrors the trainer's finished(), for this thread
  std::optional<Clock::time_point> first_registered_;  // the cost log's start
  double cpu_seconds_at_start_ = 0.0;

  std::chrono::steady_clock::time_point workers_published_{};
  mutable std::mutex workers_mutex_;  // guards published_workers_
  std::vector<WorkerActivity> published_workers_;

  mutable std::mutex stats_mutex_;  // guards the peer counters below
  int workers_alive_ = 0;
  int64_t workers_seen_ = 0;
  int64_t pushes_ = 0;
  int64_t a2c_left_out_ = 0;
  int64_t malformed_ = 0;
  int64_t invalid_ = 0;
  int64_t outliers_ = 0;     // admission_.outliers(), for other threads
  int64_t implausible_ = 0;  // admission_.implausible(), for other threads
  int64_t registrations_refused_ = 0;
  int64_t refused_handshakes_ = 0;  // transport_->denied_handshakes(), for other threads
};

// The greedy policy of `weights` on the grid: one action symbol per cell (ActionSymbol)
// for a passenger waiting at R bound for B, and for the same passenger aboard.
std::string PolicyGrid(const TrainOptions& options, const Eigen::VectorXf& weights);

// A StatsReply as the stats it carries, and as the trainer's progress line.
TrainingStats StatsFromWire(const wire::StatsReply& stats);
std::string ProgressLine(const wire::StatsReply& stats);

}  // namespace taxirl
