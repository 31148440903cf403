// LearnerService: the parameter server on the wire (SPEC 6), what taxi-learner runs.
//
// It wraps a ParameterServer (the global weights, the shared RMSProp, the version and the
// counters) with a ServerTransport (common/transport.h) and speaks proto/taxirl.proto:
//   - Register -> RegisterReply (the game, the network shape, the learning-rule options);
//   - WeightsRequest -> WeightsReply;
//   - GradientPush -> Ack (with the fresh weights when asked). a3c and vpg apply each
//     accepted gradient at once; a2c waits for one gradient from every live worker, then
//     applies their mean and answers them all (a synchronous step per version). A gradient
//     older than max_staleness versions is rejected and counted, as are gradients of the
//     wrong size or not finite;
//   - Heartbeat both ways (Paranoid Pirate): a worker silent for
//     heartbeat_interval * heartbeat_liveness is forgotten;
//   - StatsRequest -> StatsReply, for anyone (taxi status, the launcher's progress line);
//   - anything else, or bytes that do not parse, or another protocol version: counted,
//     answered with an Error where there is a peer to answer; never fatal.
// Every eval_interval updates it scores the global greedy policy exactly, writes one line
// of the metrics file and checks the stop criteria (solved, max steps, max seconds); an
// interrupt (SIGINT/SIGTERM through the flag given to Run) stops it too. When it stops it
// tells every worker to stop and saves the checkpoint.
//
// Thread safety: one thread calls Run() (or Serve()/Finish()); stats() may be called from
// any thread.
#pragma once

#include <CLI/CLI.hpp>
#include <Eigen/Core>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "common/status.h"
#include "common/train_options.h"
#include "common/transport.h"
#include "learner/parameter_server.h"
#include "proto/taxirl.pb.h"

namespace taxirl {

// Paranoid Pirate liveness: how often each side must be heard from, and how many missed
// intervals mean "gone".
inline constexpr std::chrono::milliseconds kDefaultHeartbeatInterval{250};
inline constexpr int kDefaultHeartbeatLiveness = 4;

struct LearnerOptions {
  // Where to listen: "tcp://127.0.0.1:5555", "tcp://*:5555", "tcp://127.0.0.1:*" (any free
  // port, read back and logged), "ipc:///tmp/taxi.sock".
  std::string bind = "tcp://127.0.0.1:5555";
  std::chrono::milliseconds heartbeat_interval = kDefaultHeartbeatInterval;
  int heartbeat_liveness = kDefaultHeartbeatLiveness;
  // Seconds between checkpoints while training (one is always written at the end);
  // 0: only at the end. No checkpoint at all without TrainOptions::checkpoint.
  double checkpoint_interval_seconds = 60.0;
  // Resume from TrainOptions::checkpoint when the file exists.
  bool resume = false;
  // One JSON line per evaluation; empty: beside the checkpoint (<checkpoint>.metrics.jsonl),
  // or none without a checkpoint.
  std::string metrics;
  // CURVE: the learner's key pair file and the file of allowed worker public keys
  // (taxi keygen writes both kinds). Empty: plain TCP.
  std::string curve_key;
  std::string curve_allowed;
  // After stopping, how long the learner keeps answering Stop to late workers.
  std::chrono::milliseconds drain{300};
  // Workers the run was launched with (reported; 0 when unknown).
  int launched_workers = 0;
  // Seconds between progress lines on stderr (at evaluations); 0: none.
  double progress_seconds = 1.0;

  Status Validate() const;
};

// Adds --bind, --heartbeat-ms, --heartbeat-liveness, --checkpoint-interval, --resume,
// --metrics, --curve-key, --curve-allowed, --workers and --progress-interval.
void AddLearnerOptions(CLI::App* app, LearnerOptions* options);

// What the learner knows about the run, at any moment.
struct LearnerStats {
  int64_t version = 0;
  int workers_alive = 0;
  int64_t workers_seen = 0;  // registrations so far
  int64_t env_steps = 0;
  int64_t episodes = 0;
  int64_t updates = 0;
  int64_t rejected_stale = 0;
  int64_t rejected_invalid = 0;  // wrong size or not finite
  int64_t malformed_frames = 0;  // did not parse, empty, multipart, another protocol, ...
  int64_t evaluations = 0;
  double seconds = 0.0;  // since the first worker registered
  double steps_per_second = 0.0;
  double sampled_return = 0.0;  // mean return of the episodes since the last evaluation
  PolicyScore score;            // of the last evaluation
  bool finished = false;
  std::string stop_reason;       // "solved", "max-steps", "max-seconds", "interrupted"
  std::string checkpoint_error;  // why the final checkpoint could not be written, if so
  // When the last checkpoint was written; unset before the first.
  std::optional<std::chrono::system_clock::time_point> last_checkpoint;
};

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
  // `options` and `learner` must be valid. With learner.resume and an existing checkpoint
  // file the server state is restored from it (Create fails if the file does not fit).
  static Result<std::unique_ptr<LearnerService>> Create(const TrainOptions& options,
                                                        const LearnerOptions& learner,
                                                        std::unique_ptr<ServerTransport> transport);
  ~LearnerService();

  const std::string& endpoint() const { return transport_->endpoint(); }
  const TrainOptions& train_options() const { return options_; }
  const ParameterServer& server() const { return *server_; }

  // Serves until a stop criterion holds or *interrupted becomes true, then Finish()es.
  // Returns the final stats; fails only when the transport itself failed.
  Result<LearnerStats> Run(const std::atomic<bool>* interrupted);

  // The pieces of Run(), for tests that drive the service step by step.
  // Handles at most one incoming frame (waiting up to `timeout`) and the periodic duties
  // (heartbeats, forgetting, evaluation, checkpoints); returns true once training is over.
  Result<bool> Serve(std::chrono::milliseconds timeout);
  // Stops training (if not yet stopped, with `reason`), tells every worker to stop,
  // answers late frames for the drain time and writes the final checkpoint.
  Status Finish(const std::string& reason);

  LearnerStats stats() const;
  // The registered workers, as published by the serving thread about once a second (a
  // copy; may lag by that much). Thread-safe.
  std::vector<WorkerActivity> workers() const;

 private:
  struct Worker {
    PeerId peer;
    std::chrono::steady_clock::time_point last_heard;
    std::chrono::steady_clock::time_point last_sent;
    uint64_t seed = 0;
    int64_t pushes = 0;
    int64_t rejected = 0;
    int64_t env_steps = 0;
    int64_t env_steps_published = 0;  // env_steps at the last PublishWorkers
  };
  // A gradient waiting for the a2c step of its version.
  struct PendingGradient {
    std::string worker_id;
    PeerId peer;
    bool want_weights = false;
  };

  LearnerService(const TrainOptions& options, const LearnerOptions& learner,
                 std::unique_ptr<ServerTransport> transport);
  Status Start();

  void Handle(const ServerMessage& message);
  void HandleRegister(const PeerId& peer, const wire::Register& request);
  void HandleGradient(const PeerId& peer, const wire::GradientPush& push);
  void HandleA2cGradient(const PeerId& peer, const wire::GradientPush& push);
  void MaybeStepA2c();
  void SendAck(const PeerId& peer, wire::Ack::Verdict verdict, const std::string& reason,
               bool want_weights);
  void SendStop(const PeerId& peer);
  void Reply(const PeerId& peer, wire::Envelope* envelope);
  void SendFrame(const PeerId& peer, const std::string& frame);
  void CountMalformed(const PeerId& peer, wire::Error::Code code, const std::string& why);
  // The worker a frame claims to come from, if it is registered at that peer.
  Worker* FindWorker(const std::string& worker_id, const PeerId& peer);
  void Periodic();
  // Copies the workers table for workers(), at most once per kWorkersPublishPeriod.
  void PublishWorkers(std::chrono::steady_clock::time_point now);
  void Evaluate();
  Status WriteCheckpoint();
  Status Resume();
  void FillStats(wire::StatsReply* reply) const;

  TrainOptions options_;
  LearnerOptions learner_;
  std::unique_ptr<ServerTransport> transport_;
  std::unique_ptr<ParameterServer> server_;
  NetworkShape shape_;

  std::map<std::string, Worker> workers_;               // by worker id
  std::map<std::string, PendingGradient> a2c_pending_;  // by worker id
  Eigen::VectorXf a2c_sum_;
  RolloutGradient a2c_batch_;
  int64_t a2c_oldest_version_ = 0;

  // Reused buffers: the learner allocates nothing per message once warm.
  wire::Envelope in_;
  wire::Envelope out_;
  std::string frame_;
  RolloutGradient update_;
  Eigen::VectorXf weights_;

  std::optional<std::chrono::steady_clock::time_point> started_;
  // When a stop criterion first held: the run's seconds end there, not after the drain.
  std::optional<std::chrono::steady_clock::time_point> stopped_;
  std::chrono::steady_clock::time_point last_checkpoint_;
  int64_t updates_at_last_eval_ = -1;
  int64_t episodes_at_last_eval_ = 0;
  double returns_at_last_eval_ = 0.0;
  double seconds_before_resume_ = 0.0;
  double last_progress_seconds_ = -1e9;
  std::ofstream metrics_;

  std::chrono::steady_clock::time_point workers_published_{};
  mutable std::mutex workers_mutex_;  // guards published_workers_
  std::vector<WorkerActivity> published_workers_;

  mutable std::mutex stats_mutex_;  // guards stats_
  LearnerStats stats_;
  int64_t malformed_ = 0;
  int64_t invalid_ = 0;
};

// The SPEC 7 report of a finished run: human-readable, or one JSON object.
enum class ReportFormat { kText, kJson };
void WriteLearnerReport(const TrainOptions& options, const LearnerOptions& learner,
                        const LearnerStats& stats, ReportFormat format, std::ostream& out);

// The greedy policy of `weights` on the grid: one action symbol per cell (ActionSymbol)
// for a passenger waiting at R bound for B, and for the same passenger aboard.
std::string PolicyGrid(const TrainOptions& options, const Eigen::VectorXf& weights);

// A StatsReply as one progress line: "version 1200 | 24000 steps | ...".
std::string ProgressLine(const wire::StatsReply& stats);

}  // namespace taxirl
