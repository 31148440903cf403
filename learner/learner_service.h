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
// Everything a run does besides the protocol (the exact checks, the metrics file, the stop
// criteria, checkpoints, the report) is the Trainer's (learner/trainer.h), the same one
// `taxi train --in-process` uses; an interrupt (SIGINT/SIGTERM through the flag given to
// Run) stops it too. When it stops it tells every worker to stop, and the trainer saves the
// checkpoint and report.json.
//
// Thread safety: one thread calls Run() (or Serve()/Finish()); stats() may be called from
// any thread.
#pragma once

#include <CLI/CLI.hpp>
#include <Eigen/Core>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <ostream>
#include <string>

#include "common/status.h"
#include "common/train_options.h"
#include "common/transport.h"
#include "learner/parameter_server.h"
#include "learner/trainer.h"
#include "learner/training_report.h"
#include "learner/training_stats.h"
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
  // 0: only at the end.
  double checkpoint_interval_seconds = 60.0;
  // The run folder (learner/run_folder.h); empty: none (taxi-learner's main picks the
  // default name). Its checkpoint is <run_dir>/checkpoint unless TrainOptions::checkpoint.
  std::string run_dir;
  // Resume from the run's checkpoint when the file exists.
  bool resume = false;
  // One JSON line per exact check; empty: <run_dir>/metrics.jsonl, or none.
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

// Adds --bind, --heartbeat-ms, --heartbeat-liveness, --checkpoint-interval, --run-dir,
// --resume, --metrics, --curve-key, --curve-allowed, --workers and --progress-interval.
void AddLearnerOptions(CLI::App* app, LearnerOptions* options);

// What the learner knows about the run, at any moment: the trainer's stats with the
// service's peers.
using LearnerStats = TrainingStats;

class LearnerService {
 public:
  // `options` and `learner` must be valid. With learner.resume and an existing checkpoint
  // file the server state is restored from it (Create fails if the file does not fit).
  // `config_text` (the effective options) goes to the run folder's config and metrics
  // header; empty: the config file is left as it is.
  static Result<std::unique_ptr<LearnerService>> Create(const TrainOptions& options,
                                                        const LearnerOptions& learner,
                                                        std::unique_ptr<ServerTransport> transport,
                                                        const std::string& config_text = "");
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
  // Handles at most one incoming frame (waiting up to `timeout`) and the periodic duties
  // (heartbeats, forgetting, evaluation, checkpoints); returns true once training is over.
  Result<bool> Serve(std::chrono::milliseconds timeout);
  // Stops training (if not yet stopped, with `reason`), tells every worker to stop,
  // answers late frames for the drain time and writes the final checkpoint.
  Status Finish(const std::string& reason);

  LearnerStats stats() const;

 private:
  struct Worker {
    PeerId peer;
    std::chrono::steady_clock::time_point last_heard;
    std::chrono::steady_clock::time_point last_sent;
    uint64_t seed = 0;
  };
  // A gradient waiting for the a2c step of its version.
  struct PendingGradient {
    std::string worker_id;
    PeerId peer;
    bool want_weights = false;
  };

  LearnerService(const TrainOptions& options, const LearnerOptions& learner,
                 std::unique_ptr<ServerTransport> transport, std::unique_ptr<Trainer> trainer);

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
  PeerCounters Peers() const;
  void FillStats(wire::StatsReply* reply) const;

  TrainOptions options_;
  LearnerOptions learner_;
  std::unique_ptr<ServerTransport> transport_;
  std::unique_ptr<Trainer> trainer_;
  ParameterServer* server_;  // the trainer's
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

  mutable std::mutex stats_mutex_;  // guards the peer counters below
  int workers_alive_ = 0;
  int64_t workers_seen_ = 0;
  int64_t malformed_ = 0;
  int64_t invalid_ = 0;
};

// The greedy policy of `weights` on the grid: one action symbol per cell (ActionSymbol)
// for a passenger waiting at R bound for B, and for the same passenger aboard.
std::string PolicyGrid(const TrainOptions& options, const Eigen::VectorXf& weights);

// A StatsReply as the stats it carries, and as the trainer's progress line.
TrainingStats StatsFromWire(const wire::StatsReply& stats);
std::string ProgressLine(const wire::StatsReply& stats);

}  // namespace taxirl
