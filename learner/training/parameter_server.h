// ParameterServer: the global model of A3C (SPEC 5-6) and the core the learner service wraps.
//
// It holds the global flat weights, the optimiser and its state (SPEC 5's shared RMSProp:
// the statistics live here, with the weights), the weight version (incremented by every
// applied update), the learning-rate schedule and the run's counters. Apply() takes a
// gradient computed from some version and applies it at once, or rejects it when it is
// stale (more than max_staleness versions old), of the wrong size or not finite.
// Evaluate() scores the greedy (masked) policy of the current weights exactly.
// Thread-safe: every method may be called from any thread; Apply() and the weight copies
// are serialised by one mutex, Evaluate() runs on a copy of the weights outside it.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "common/base/status.h"
#include "common/net/actor_critic_net.h"
#include "common/net/optimizer.h"
#include "common/training/train_options.h"
#include "learner/tabular/exact_score.h"

namespace taxirl {

// A default-constructed ParameterServerOptions is From(TrainOptions{}): the defaults are
// written in TrainOptions only.
struct ParameterServerOptions {
  NetworkShape shape = TrainOptions{}.network_shape();
  GameConfig game = TrainOptions{}.game;     // must agree with shape.game
  double gamma = TrainOptions{}.gamma;       // for the exact scorer's Q* (optimal-action share)
  Masking masking = TrainOptions{}.masking;  // of the greedy policy that is scored
  uint64_t seed = TrainOptions{}.seed;       // initial weights: ActorCriticNet::Initialize(seed)
  OptimizerOptions optimizer = TrainOptions{}.optimizer_options();
  LearningRateSchedule schedule = TrainOptions{}.schedule();
  double grad_clip = TrainOptions{}.grad_clip;       // global-norm clip before the step; 0: off
  int max_staleness = TrainOptions{}.max_staleness;  // >= 0

  static ParameterServerOptions From(const TrainOptions& options);
  Status Validate() const;
};

enum class ApplyVerdict { kAccepted, kStale, kWrongSize, kNonFinite };

struct ApplyResult {
  ApplyVerdict verdict = ApplyVerdict::kAccepted;
  std::string reason;          // empty when accepted: "gradient from version 3 is 20 ..."
  int64_t version = 0;         // the version after this call
  double gradient_norm = 0.0;  // before clipping (accepted gradients only)
  bool accepted() const { return verdict == ApplyVerdict::kAccepted; }
};

struct TrainingCounters {
  int64_t env_steps = 0;            // of the accepted gradients (a refused push's are not
                                    // trusted: they could claim anything)
  int64_t episodes = 0;             // episodes finished, ditto
  double episode_return_sum = 0.0;  // their returns, in game rewards
  int64_t updates = 0;              // accepted gradients (== version - initial version)
  int64_t rejected_stale = 0;
  int64_t rejected_invalid = 0;  // wrong size or not finite
};

// Everything a checkpoint needs to restart the server where it was.
struct ParameterServerState {
  Eigen::VectorXf weights;
  std::vector<Eigen::VectorXf> optimizer_state;
  int64_t optimizer_steps = 0;
  int64_t version = 0;
  TrainingCounters counters;
};

class ParameterServer {
 public:
  // `options` must be valid. Builds the exact scorer (value iteration over the model).
  explicit ParameterServer(const ParameterServerOptions& options);

  const ParameterServerOptions& options() const { return options_; }
  int64_t num_parameters() const { return options_.shape.num_parameters(); }

  // Applies `update.gradient` (clipped, at the schedule's rate for the env steps counted so
  // far) if computed_from_version is at most max_staleness behind, and then adds its
  // counters; a refused update changes nothing but the rejection counts.
  ApplyResult Apply(const RolloutGradient& update, int64_t computed_from_version);
  // The gradient of the loss at `weights` into *gradient (resized to num_parameters()).
  using GradientAt = std::function<void(const Eigen::VectorXf& weights, Eigen::VectorXf* gradient)>;
  // The update of a rule that makes several optimiser steps of one push (PPO's epochs over
  // a batch). With Apply()'s check of computed_from_version, `steps` times: the gradient at
  // the weights as they are after the steps before, clipped, one optimiser step. The steps
  // make one version and one update, and `update`'s counters count once (its gradient is
  // unused). Under the lock throughout: no one sees the weights between two steps. A
  // non-finite gradient leaves the server as it was. gradient_norm: the steps' mean.
  ApplyResult ApplySteps(const RolloutGradient& update, int64_t computed_from_version, int steps,
                         const GradientAt& gradient_at);

  int64_t version() const;
  // Copies the weights into *weights (resized) and returns their version.
  int64_t CopyWeights(Eigen::VectorXf* weights) const;
  TrainingCounters counters() const;
  double learning_rate() const;  // the rate the next update will use

  // The exact score of the current greedy policy (masked as options().masking says).
  PolicyScore Evaluate() const;
  const ExactScorer& scorer() const { return *scorer_; }

  ParameterServerState SaveState() const;
  // Checks the sizes against this server's shape and optimiser before restoring.
  Status RestoreState(ParameterServerState state);

 private:
  // The refusal of a push of `gradient_size` values computed from `version` (kAccepted when
  // it may be applied), counted. Requires mutex_.
  ApplyResult CheckPush(int64_t gradient_size, int64_t version);
  // Adds the counters of an accepted push and returns the rate its steps use. Requires mutex_.
  float CountAccepted(const RolloutGradient& update);

  ParameterServerOptions options_;
  std::unique_ptr<const ExactScorer> scorer_;
  mutable std::mutex mutex_;  // guards everything below
  Eigen::VectorXf weights_;
  Optimizer optimizer_;
  int64_t version_ = 0;
  TrainingCounters counters_;
  Eigen::VectorXf clipped_;  // scratch: the gradient after clipping
  // ApplySteps()'s scratch: the weights and optimiser the steps move until all are finite.
  Eigen::VectorXf draft_weights_;
  std::optional<Optimizer> draft_optimizer_;
  // Evaluate() uses its own network, guarded by its own mutex.
  mutable std::mutex eval_mutex_;
  mutable std::unique_ptr<ActorCriticNet> eval_net_;
};

}  // namespace taxirl
