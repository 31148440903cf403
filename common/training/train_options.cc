#include "common/training/train_options.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "common/base/format.h"

namespace taxirl {

namespace {

Status Required(const std::string& option, const std::string& wanted, const std::string& got) {
  return Status::InvalidArgument(option + ": required " + wanted + ", got " + got);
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
  }
  return "?";
}

bool LearnsFromExperience(Algorithm algorithm) { return algorithm == Algorithm::kImpala; }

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
  if (t_max < 1) return Required("t-max", ">= 1", std::to_string(t_max));
  if (a2c_envs < 1) return Required("a2c-envs", ">= 1", std::to_string(a2c_envs));
  if (a2c_steps < 1) return Required("a2c-steps", ">= 1", std::to_string(a2c_steps));
  if (vpg_episodes < 1) return Required("vpg-episodes", ">= 1", std::to_string(vpg_episodes));
  if (actor_envs < 1 || actor_envs > kMaxActorEnvs) {
    return Required("actor-envs", "in [1, " + std::to_string(kMaxActorEnvs) + "]",
                    std::to_string(actor_envs));
  }
  if (unroll < 1 || unroll > kMaxUnroll) {
    return Required("unroll", "in [1, " + std::to_string(kMaxUnroll) + "]", std::to_string(unroll));
  }
  if (!(rho_bar > 0.0) || !(c_bar > 0.0)) {
    return Required(rho_bar > 0.0 ? "c-bar" : "rho-bar", "> 0",
                    ShortNumber(rho_bar > 0.0 ? c_bar : rho_bar));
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
  if (eval_interval < 1) {
    return Required("eval-interval", ">= 1", std::to_string(eval_interval));
  }
  if (max_staleness < 0) {
    return Required("max-staleness", ">= 0", std::to_string(max_staleness));
  }
  if (rollouts_per_push < 1 || rollouts_per_push > kMaxRolloutsPerPush) {
    return Required("rollouts-per-push", "in [1, " + std::to_string(kMaxRolloutsPerPush) + "]",
                    std::to_string(rollouts_per_push));
  }
  if (pushes_in_flight < 0 || pushes_in_flight > kMaxPushesInFlight) {
    return Required("pushes-in-flight", "in [0, " + std::to_string(kMaxPushesInFlight) + "]",
                    std::to_string(pushes_in_flight));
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
