#include "common/training/train_options.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

#include "common/base/format.h"

namespace taxirl {

namespace {

Status Required(const std::string& option, const std::string& wanted, const std::string& got) {
  return Status::InvalidArgument(option + ": required " + wanted + ", got " + got);
}

// OK when `value` is in [low, high]; else "option: required in [low, high], got value".
Status CheckRange(const std::string& option, int64_t value, int64_t low, int64_t high) {
  if (value >= low && value <= high) return Status::Ok();
  return Required(option, "in [" + std::to_string(low) + ", " + std::to_string(high) + "]",
                  std::to_string(value));
}

std::string Mebibytes(int64_t bytes) {
  return ShortNumber(static_cast<double>(bytes) / static_cast<double>(int64_t{1} << 20)) + " MiB";
}

// The rollout's sizes one by one, then what they make together: the network columns and
// the bytes of the network's work space, for the algorithm that runs.
Status CheckRolloutSizes(const TrainOptions& o) {
  for (Status s : {CheckRange("t-max", o.t_max, 1, kMaxTMax),
                   CheckRange("a2c-envs", o.a2c_envs, 1, kMaxA2cEnvs),
                   CheckRange("a2c-steps", o.a2c_steps, 1, kMaxA2cSteps),
                   CheckRange("vpg-episodes", o.vpg_episodes, 1, kMaxVpgEpisodes),
                   CheckRange("actor-envs", o.actor_envs, 1, kMaxActorEnvs),
                   CheckRange("unroll", o.unroll, 1, kMaxUnroll),
                   CheckRange("ppo-epochs", o.ppo_epochs, 1, kMaxPpoEpochs),
                   CheckRange("ppo-minibatches", o.ppo_minibatches, 1, kMaxPpoMinibatches)}) {
    if (!s.ok()) return s;
  }
  std::string sizes;
  switch (o.algorithm) {
    case Algorithm::kA3c:
      sizes = "t-max " + std::to_string(o.t_max);
      break;
    case Algorithm::kA2c:
      sizes =
          "a2c-envs " + std::to_string(o.a2c_envs) + " x a2c-steps " + std::to_string(o.a2c_steps);
      break;
    case Algorithm::kVpg:
      sizes = "vpg-episodes " + std::to_string(o.vpg_episodes) + " x time-limit " +
              std::to_string(o.game.time_limit);
      break;
    case Algorithm::kImpala:
    case Algorithm::kPpo:
      sizes =
          "actor-envs " + std::to_string(o.actor_envs) + " x unroll " + std::to_string(o.unroll);
      break;
  }
  if (o.algorithm == Algorithm::kPpo && o.ppo_minibatches > int64_t{o.actor_envs} * o.unroll) {
    return Required("ppo-minibatches", "at most the batch's " + sizes + " steps",
                    std::to_string(o.ppo_minibatches));
  }
  const int64_t columns = o.network_columns();
  if (columns > kMaxNetworkColumns) {
    return Required(sizes, "at most " + std::to_string(kMaxNetworkColumns) + " network columns",
                    std::to_string(columns));
  }
  const int64_t bytes = ActorCriticNet::WorkSpaceBytes(o.network_shape(), columns);
  if (bytes > kMaxWorkSpaceBytes) {
    return Required(sizes + " with hidden " + o.OptionValues().at("hidden"),
                    "a network work space of at most " + Mebibytes(kMaxWorkSpaceBytes),
                    Mebibytes(bytes) + " for " + std::to_string(columns) + " columns");
  }
  return Status::Ok();
}

}  // namespace

std::string_view AlgorithmName(Algorithm algorithm) {
  switch (algorithm) {
    case Algorithm::kA3c:
      return "a3c";
    case Algorithm::kA2c:
      return "a2c";
    case Algorithm::kVpg:
      return "vpg";
    case Algorithm::kImpala:
      return "impala";
    case Algorithm::kPpo:
      return "ppo";
  }
  return "?";
}

bool LearnsFromExperience(Algorithm algorithm) {
  return algorithm == Algorithm::kImpala || algorithm == Algorithm::kPpo;
}

std::string_view BaselineName(Baseline baseline) {
  return baseline == Baseline::kLearned ? "learned" : "none";
}

NetworkShape TrainOptions::network_shape() const {
  NetworkShape shape;
  shape.game = game.game;
  shape.encoding = encoding;
  shape.hidden = hidden;
  shape.activation = activation;
  return shape;
}

OptimizerOptions TrainOptions::optimizer_options() const {
  OptimizerOptions o;
  o.kind = optimizer;
  o.rmsprop_alpha = rmsprop_alpha;
  o.rmsprop_epsilon = rmsprop_epsilon;
  o.adam_beta1 = adam_beta1;
  o.adam_beta2 = adam_beta2;
  o.adam_epsilon = adam_epsilon;
  return o;
}

LearningRateSchedule TrainOptions::schedule() const {
  LearningRateSchedule s;
  s.kind = lr_schedule;
  s.base = learning_rate;
  s.decay_steps = lr_decay_steps > 0 ? lr_decay_steps : max_steps;
  return s;
}

int64_t ActorCriticColumns(int num_envs, int t_max) {
  return int64_t{num_envs} * (int64_t{t_max} + 1) + 1;
}

int64_t VpgColumns(int episodes, int time_limit) { return int64_t{episodes} * time_limit; }

int64_t ImpalaColumns(int actor_envs, int unroll) { return 2 * int64_t{actor_envs} * unroll; }

int64_t TrainOptions::network_columns() const {
  switch (algorithm) {
    case Algorithm::kA3c:
      return ActorCriticColumns(1, t_max);
    case Algorithm::kA2c:
      return ActorCriticColumns(a2c_envs, a2c_steps);
    case Algorithm::kVpg:
      return VpgColumns(vpg_episodes, game.time_limit);
    case Algorithm::kImpala:
    case Algorithm::kPpo:
      return ImpalaColumns(actor_envs, unroll);
  }
  return 0;
}

int TrainOptions::rollouts_summed_per_push() const {
  return algorithm == Algorithm::kA3c ? rollouts_per_push : 1;
}

int TrainOptions::updates_per_check() const {
  return std::max(1, eval_interval / rollouts_summed_per_push());
}

Status TrainOptions::Validate() const {
  if (Status s = game.Validate(); !s.ok()) return s;
  if (!(gamma > 0.0 && gamma < 1.0)) return Required("gamma", "(0, 1)", ShortNumber(gamma));
  if (Status s = network_shape().Validate(); !s.ok()) return s;
  if (Status s = optimizer_options().Validate(); !s.ok()) return s;
  if (Status s = schedule().Validate(); !s.ok()) return s;
  if (!(grad_clip >= 0.0) || !std::isfinite(grad_clip)) {
    return Required("grad-clip", ">= 0 (0: off)", ShortNumber(grad_clip));
  }
  if (Status s = CheckRolloutSizes(*this); !s.ok()) return s;
  if (!(rho_bar > 0.0) || !(c_bar > 0.0)) {
    return Required(rho_bar > 0.0 ? "c-bar" : "rho-bar", "> 0",
                    ShortNumber(rho_bar > 0.0 ? c_bar : rho_bar));
  }
  if (!(ppo_clip > 0.0 && ppo_clip < 1.0))
    return Required("ppo-clip", "(0, 1)", ShortNumber(ppo_clip));
  if (!(gae_lambda >= 0.0 && gae_lambda <= 1.0)) {
    return Required("gae-lambda", "[0, 1]", ShortNumber(gae_lambda));
  }
  if (!(entropy_beta >= 0.0) || !std::isfinite(entropy_beta)) {
    return Required("entropy-beta", ">= 0", ShortNumber(entropy_beta));
  }
  if (!(value_coefficient >= 0.0) || !std::isfinite(value_coefficient)) {
    return Required("value-coefficient", ">= 0", ShortNumber(value_coefficient));
  }
  if (!(reward_scale > 0.0) || !std::isfinite(reward_scale)) {
    return Required("reward-scale", "> 0", ShortNumber(reward_scale));
  }
  if (max_steps < 0) return Required("max-steps", ">= 0 (0: no limit)", std::to_string(max_steps));
  if (!(max_seconds >= 0.0)) {
    return Required("max-seconds", ">= 0 (0: no limit)", ShortNumber(max_seconds));
  }
  for (Status s : {CheckRange("eval-interval", eval_interval, 1, kMaxEvalInterval),
                   CheckRange("max-staleness", max_staleness, 0, kMaxStaleness),
                   CheckRange("rollouts-per-push", rollouts_per_push, 1, kMaxRolloutsPerPush),
                   CheckRange("pushes-in-flight", pushes_in_flight, 0, kMaxPushesInFlight)}) {
    if (!s.ok()) return s;
  }
  if (max_weights_lag < 0 || max_weights_lag > max_staleness) {
    return Required("max-weights-lag",
                    "in [0, max-staleness = " + std::to_string(max_staleness) + "]",
                    std::to_string(max_weights_lag));
  }
  return Status::Ok();
}

std::map<std::string, std::string> TrainOptions::OptionValues() const {
  std::string widths = "[";
  for (size_t i = 0; i < hidden.size(); ++i) {
    if (i > 0) widths += ',';
    widths += std::to_string(hidden[i]);
  }
  widths += "]";
  return {
      {"algo", std::string(AlgorithmName(algorithm))},
      {"game", std::string(GameName(game.game))},
      {"rainy", game.rainy() ? ShortNumber(game.move_success_probability) : "off"},
      {"step-reward", ShortNumber(game.rewards.step)},
      {"delivery-reward", ShortNumber(game.rewards.delivery)},
      {"illegal-reward", ShortNumber(game.rewards.illegal)},
      {"time-limit", std::to_string(game.time_limit)},
      {"gamma", ShortNumber(gamma)},
      {"seed", std::to_string(seed)},
      {"encoding", std::string(EncodingName(encoding))},
      {"hidden", widths},
      {"activation", std::string(ActivationName(activation))},
      {"optimizer", std::string(OptimizerName(optimizer))},
      {"learning-rate", ShortNumber(learning_rate)},
      {"lr-schedule", std::string(ScheduleName(lr_schedule))},
      {"lr-decay-steps", std::to_string(lr_decay_steps)},
      {"rmsprop-alpha", ShortNumber(rmsprop_alpha)},
      {"rmsprop-epsilon", ShortNumber(rmsprop_epsilon)},
      {"adam-beta1", ShortNumber(adam_beta1)},
      {"adam-beta2", ShortNumber(adam_beta2)},
      {"adam-epsilon", ShortNumber(adam_epsilon)},
      {"grad-clip", ShortNumber(grad_clip)},
      {"t-max", std::to_string(t_max)},
      {"a2c-envs", std::to_string(a2c_envs)},
      {"a2c-steps", std::to_string(a2c_steps)},
      {"vpg-episodes", std::to_string(vpg_episodes)},
      {"vpg-baseline", std::string(BaselineName(vpg_baseline))},
      {"actor-envs", std::to_string(actor_envs)},
      {"unroll", std::to_string(unroll)},
      {"rho-bar", ShortNumber(rho_bar)},
      {"c-bar", ShortNumber(c_bar)},
      {"ppo-epochs", std::to_string(ppo_epochs)},
      {"ppo-minibatches", std::to_string(ppo_minibatches)},
      {"ppo-clip", ShortNumber(ppo_clip)},
      {"gae-lambda", ShortNumber(gae_lambda)},
      {"ppo-normalize",
       ppo_normalize == AdvantageNormalization::kPerMinibatch ? "minibatch" : "none"},
      {"entropy-beta", ShortNumber(entropy_beta)},
      {"value-coefficient", ShortNumber(value_coefficient)},
      {"reward-scale", ShortNumber(reward_scale)},
      {"masking", std::string(MaskingName(masking))},
      {"max-steps", std::to_string(max_steps)},
      {"max-seconds", ShortNumber(max_seconds)},
      {"eval-interval", std::to_string(eval_interval)},
      {"stop-when-solved", stop_when_solved == StopWhenSolved::kYes ? "yes" : "no"},
      {"max-staleness", std::to_string(max_staleness)},
      {"rollouts-per-push", std::to_string(rollouts_per_push)},
      {"pushes-in-flight", std::to_string(pushes_in_flight)},
      {"max-weights-lag", std::to_string(max_weights_lag)},
      {"checkpoint", checkpoint},
  };
}

}  // namespace taxirl
