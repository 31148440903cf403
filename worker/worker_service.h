// WorkerService: one worker on the wire (SPEC 6), what taxi-worker runs.
//
// It registers with the learner, takes the game, the network shape and the run's options
// from the reply, pulls the weights, and then loops: make a push with the run's learning
// rule (worker/rules/learning_rules.h: the rollouts of one push, summed) from the weights it
// holds, send it tagged with the version it was computed from and the version it holds,
// and take the fresh weights that follow the acknowledgement when the learner sends them.
// With pushes in flight (TrainOptions::pushes_in_flight; a3c and vpg) the worker computes
// its next push while up to that many await their acknowledgement, so a push is computed
// from weights up to that many round trips older, and its version says so (the learner
// counts and bounds the staleness); answers that have come are taken between pushes
// without waiting. With none, a push is computed, sent and answered before the next: the
// sequence of updates an in-process actor makes (learner/training/trainer.h). Liveness follows the
// Paranoid Pirate pattern: the worker sends a heartbeat when it has sent nothing for a
// heartbeat interval, takes any frame from the learner as a sign of life, and when the
// learner has been silent for heartbeat_interval * liveness it drops the connection, waits
// (back-off doubling from kInitialReconnectDelay to kMaxReconnectDelay), reconnects and
// registers again. It returns when the learner says training is over (Stop) or when
// interrupted.
//
// Thread safety: one thread calls Run(); the object is not shared.
#pragma once

#include <CLI/CLI.hpp>
#include <Eigen/Core>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <string>

#include "common/base/log_limiter.h"
#include "common/base/status.h"
#include "common/net/actor_critic_net.h"
#include "common/training/experience.h"
#include "common/training/learning_rule.h"
#include "common/training/train_options.h"
#include "common/wire/frame_limits.h"
#include "common/wire/heartbeat.h"
#include "common/wire/transport.h"
#include "common/wire/wire_codec.h"
#include "proto/taxirl.pb.h"

namespace taxirl {

// Reconnect back-off (Paranoid Pirate): the first retry after this long, each next one
// twice as late, never later than the maximum.
inline constexpr std::chrono::milliseconds kInitialReconnectDelay{100};
inline constexpr std::chrono::milliseconds kMaxReconnectDelay{3200};

struct WorkerOptions {
  std::string connect = "tcp://127.0.0.1:5555";  // the learner's endpoint
  std::string id;                                // unique per worker; empty: "worker-<host>-<pid>"
  uint64_t seed = 1;  // of this worker's environments and action sampling
  // How gradients travel: the one-hot first layer as the rows a rollout touched, when
  // that is smaller, or always dense.
  GradientEncoding gradient_encoding = GradientEncoding::kSparseWhenSmaller;
  // CURVE: this worker's key pair file and the learner's public key file (taxi keygen).
  std::string curve_key;
  std::string curve_server_key;
  // Give up after the learner has been unreachable this long (0: retry for ever).
  double give_up_seconds = 0.0;

  Status Validate() const;
};

// Adds --connect, --id, --seed, --gradient-encoding, --curve-key, --curve-server-key and
// --give-up-after.
void AddWorkerOptions(CLI::App* app, WorkerOptions* options);

struct WorkerStats {
  int64_t pushes = 0;
  int64_t applied = 0;
  int64_t rejected_stale = 0;  // the learner said the gradient was too old
  int64_t rejected_other = 0;  // invalid or duplicate
  int64_t env_steps = 0;
  int64_t episodes = 0;
  int64_t registrations = 0;
  int64_t reconnects = 0;
  int64_t bytes_pushed = 0;      // serialized gradient frames
  int64_t weights_received = 0;  // weight frames taken (the first pull included)
  // Sum over acknowledged pushes of (the learner's version at the Ack - the version the
  // push was computed from): divided by `pushes`, the mean staleness the learner saw.
  int64_t staleness_sum = 0;
  double seconds = 0.0;          // from the first registration to the end
  double seconds_waiting = 0.0;  // on the learner: from a push to its acknowledgement
  std::string stop_reason;       // the learner's, or "interrupted", "gave up"
};

class WorkerService {
 public:
  // `options` must be valid; `transport` is connected to options.connect.
  static Result<std::unique_ptr<WorkerService>> Create(const WorkerOptions& options,
                                                       std::unique_ptr<ClientTransport> transport);

  const std::string& id() const { return id_; }

  // Works until the learner says stop, *interrupted becomes true, or the learner has been
  // unreachable for give_up_seconds. Fails only when the transport itself failed.
  Result<WorkerStats> Run(const std::atomic<bool>* interrupted);

 private:
  WorkerService(const WorkerOptions& options, std::unique_ptr<ClientTransport> transport);

  // What came while waiting for an answer (kNothing: nothing yet, when not blocking).
  enum class Wait { kGot, kNothing, kStop, kLost, kNotRegistered, kInterrupted };
  enum class Blocking { kYes, kNo };
  // Waits for a message with body `wanted`, heartbeating and handling the rest; with
  // Blocking::kNo it takes only what has already come.
  Result<Wait> Await(wire::Envelope::BodyCase wanted, const std::atomic<bool>* interrupted,
                     Blocking blocking = Blocking::kYes);
  // Takes the answers to pushes in flight until at most `keep` remain, waiting only for
  // those beyond `keep`, and the weights that follow them.
  Result<Wait> TakeAnswers(size_t keep, const std::atomic<bool>* interrupted);
  Status Send(wire::Envelope* envelope);
  // Registers and pulls the weights: kGot when both came; kLost when not let in (register
  // again after the back-off), kNotRegistered when the weights did not come (at once),
  // kStop or kInterrupted.
  Result<Wait> Join(const std::atomic<bool>* interrupted);
  // Sends gradient_ as the next push, tagged with its versions, and counts it in flight.
  Status Push();
  Status Register(const wire::RegisterReply& reply);
  Status TakeWeights(const wire::WeightsReply& reply);
  // Computes the next push from the weights held into gradient_.
  void ComputePush();
  // Drops the connection and reconnects after the back-off; false when giving up.
  Result<bool> Reconnect(const std::atomic<bool>* interrupted);

  WorkerOptions options_;
  std::string id_;
  std::unique_ptr<ClientTransport> transport_;

  // From the learner.
  std::optional<TrainOptions> train_;
  NetworkShape shape_;
  std::chrono::milliseconds heartbeat_interval_ = kDefaultHeartbeatInterval;
  int heartbeat_liveness_ = kDefaultHeartbeatLiveness;
  // The run's rule, or for a rule that learns from experience its actor; the weights it
  // acts with are in its weights_buffer().
  std::unique_ptr<LearningRule> rule_;
  std::unique_ptr<ExperienceSource> actor_;
  ExperienceBatch experience_;  // the next experience push's, collected from computed_from_
  uint64_t version_ = 0;        // of the rule's weights
  RolloutGradient gradient_;    // the next push's, computed from computed_from_
  uint64_t computed_from_ = 0;
  std::deque<uint64_t> in_flight_;  // the versions the unanswered pushes were computed from
  wire::Envelope in_;
  wire::Envelope out_;
  std::string frame_;
  // The learner's frame limit for shape_ (common/wire/frame_limits.h): a larger message would be
  // dropped with the connection, so it is an error here instead of a silent retry loop.
  int64_t frame_limit_ = kMaxFrameBytes;
  std::chrono::steady_clock::time_point last_sent_;
  std::chrono::milliseconds reconnect_delay_ = kInitialReconnectDelay;
  std::optional<std::chrono::steady_clock::time_point> unreachable_since_;
  WorkerStats stats_;
  LogLimiter refused_log_;  // the learner's refusals: a run that cannot learn has one a push
};

}  // namespace taxirl
