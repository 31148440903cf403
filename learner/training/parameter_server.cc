#include "learner/training/parameter_server.h"

#include <cstdio>
#include <cstdlib>
#include <string>

namespace taxirl {

namespace {

// ComputePolicies forwards the states in batches of this size.
constexpr int kEvaluationBatch = 100;

ApplyResult RefusedNonFinite(int64_t version, int64_t* rejected_invalid) {
  ApplyResult result;
  result.verdict = ApplyVerdict::kNonFinite;
  result.reason = "gradient: required finite values, got NaN or inf";
  result.version = version;
  ++*rejected_invalid;
  return result;
}

}  // namespace

ParameterServerOptions ParameterServerOptions::From(const TrainOptions& o) {
  ParameterServerOptions options;
  options.shape = o.network_shape();
  options.game = o.game;
  options.gamma = o.gamma;
  options.masking = o.masking;
  options.seed = o.seed;
  options.optimizer = o.optimizer_options();
  options.schedule = o.schedule();
  options.grad_clip = o.grad_clip;
  options.max_staleness = o.max_staleness;
  return options;
}

Status ParameterServerOptions::Validate() const {
  if (Status s = shape.Validate(); !s.ok()) return s;
  if (Status s = game.Validate(); !s.ok()) return s;
  if (shape.game != game.game) {
    return Status::InvalidArgument("parameter server: required a network for the game " +
                                   std::string(GameName(game.game)) + ", got one for " +
                                   std::string(GameName(shape.game)));
  }
  if (!(gamma > 0.0 && gamma < 1.0)) {
    return Status::InvalidArgument("gamma: required (0, 1), got " + std::to_string(gamma));
  }
  if (Status s = optimizer.Validate(); !s.ok()) return s;
  if (Status s = schedule.Validate(); !s.ok()) return s;
  if (!(grad_clip >= 0.0)) {
    return Status::InvalidArgument("grad-clip: required >= 0, got " + std::to_string(grad_clip));
  }
  if (max_staleness < 0) {
    return Status::InvalidArgument("max-staleness: required >= 0, got " +
                                   std::to_string(max_staleness));
  }
  return Status::Ok();
}

ParameterServer::ParameterServer(const ParameterServerOptions& options)
    : options_(options), optimizer_(options.optimizer, options.shape.num_parameters()) {
  if (Status s = options.Validate(); !s.ok()) {
    std::fprintf(stderr, "ParameterServer: %s\n", s.message().c_str());
    std::abort();
  }
  scorer_ = std::make_unique<const ExactScorer>(options.game, options.gamma);
  eval_net_ = std::make_unique<ActorCriticNet>(options.shape, kEvaluationBatch);
  eval_net_->Initialize(options.seed);
  weights_ = eval_net_->parameters();
}

ApplyResult ParameterServer::CheckPush(int64_t gradient_size, int64_t version) {
  ApplyResult result;
  if (gradient_size != weights_.size()) {
    result.verdict = ApplyVerdict::kWrongSize;
    result.reason = "gradient: required " + std::to_string(weights_.size()) + " values, got " +
                    std::to_string(gradient_size);
    ++counters_.rejected_invalid;
  } else if (version < version_ - options_.max_staleness || version > version_) {
    result.verdict = ApplyVerdict::kStale;
    result.reason =
        "gradient from version " + std::to_string(version) + ": required a version in [" +
        std::to_string(version_ - options_.max_staleness) + ", " + std::to_string(version_) + "]";
    ++counters_.rejected_stale;
  }
  result.version = version_;
  return result;
}

float ParameterServer::CountAccepted(const RolloutGradient& update) {
  // Only an accepted push's counters count: a refused one may claim anything (a stale
  // push's 1e308 return, added, would make every later checkpoint fail).
  counters_.env_steps += update.env_steps;
  counters_.episodes += update.episodes_finished;
  counters_.episode_return_sum += update.episode_return_sum;
  ++version_;
  ++counters_.updates;
  // The rate for the experience counted so far, this push's included.
  return static_cast<float>(options_.schedule.At(counters_.env_steps));
}

ApplyResult ParameterServer::Apply(const RolloutGradient& update, int64_t computed_from_version) {
  std::lock_guard<std::mutex> lock(mutex_);
  ApplyResult result = CheckPush(update.gradient.size(), computed_from_version);
  if (!result.accepted()) return result;
  if (!update.gradient.allFinite()) return RefusedNonFinite(version_, &counters_.rejected_invalid);
  clipped_ = update.gradient;
  result.gradient_norm = ClipGlobalNorm(&clipped_, options_.grad_clip);
  optimizer_.Step(CountAccepted(update), clipped_, &weights_);
  result.version = version_;
  return result;
}

ApplyResult ParameterServer::ApplySteps(const RolloutGradient& update,
                                        int64_t computed_from_version, int steps,
                                        const GradientAt& gradient_at) {
  std::lock_guard<std::mutex> lock(mutex_);
  ApplyResult result = CheckPush(weights_.size(), computed_from_version);
  if (!result.accepted()) return result;
  // The rate of the counters with this push's, as Apply() takes it.
  const float rate = static_cast<float>(
      options_.schedule.At(counters_.env_steps + std::max<int64_t>(0, update.env_steps)));
  draft_weights_ = weights_;
  draft_optimizer_ = optimizer_;
  double norm_sum = 0.0;
  for (int step = 0; step < steps; ++step) {
    gradient_at(draft_weights_, &clipped_);
    if (!clipped_.allFinite()) {
      return RefusedNonFinite(version_, &counters_.rejected_invalid);
    }
    norm_sum += ClipGlobalNorm(&clipped_, options_.grad_clip);
    draft_optimizer_->Step(rate, clipped_, &draft_weights_);
  }
  CountAccepted(update);
  weights_.swap(draft_weights_);
  std::swap(optimizer_, *draft_optimizer_);
  result.gradient_norm = steps > 0 ? norm_sum / steps : 0.0;
  result.version = version_;
  return result;
}

int64_t ParameterServer::version() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return version_;
}

int64_t ParameterServer::CopyWeights(Eigen::VectorXf* weights) const {
  std::lock_guard<std::mutex> lock(mutex_);
  *weights = weights_;
  return version_;
}

TrainingCounters ParameterServer::counters() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return counters_;
}

double ParameterServer::learning_rate() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return options_.schedule.At(counters_.env_steps);
}

PolicyScore ParameterServer::Evaluate() const {
  std::lock_guard<std::mutex> eval_lock(eval_mutex_);
  CopyWeights(&eval_net_->mutable_parameters());
  const NetworkPolicies policies = ComputePolicies(eval_net_.get(), options_.masking);
  return scorer_->ScoreDeterministic(policies.greedy);
}

ParameterServerState ParameterServer::SaveState() const {
  std::lock_guard<std::mutex> lock(mutex_);
  ParameterServerState state;
  state.weights = weights_;
  state.optimizer_state = optimizer_.state();
  state.optimizer_steps = optimizer_.steps();
  state.version = version_;
  state.counters = counters_;
  return state;
}

Status ParameterServer::RestoreState(ParameterServerState state) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (state.weights.size() != weights_.size()) {
    return Status::InvalidArgument("weights: required " + std::to_string(weights_.size()) +
                                   " values for " + options_.shape.Describe() + ", got " +
                                   std::to_string(state.weights.size()));
  }
  if (!state.weights.allFinite()) {
    return Status::InvalidArgument("weights: required finite values, got NaN or inf");
  }
  if (state.version < 0) {
    return Status::InvalidArgument("version: required >= 0, got " + std::to_string(state.version));
  }
  if (Status s = optimizer_.SetState(std::move(state.optimizer_state), state.optimizer_steps);
      !s.ok()) {
    return s;
  }
  weights_ = std::move(state.weights);
  version_ = state.version;
  counters_ = state.counters;
  return Status::Ok();
}

}  // namespace taxirl
