#include "common/train_options.h"

#include <cmath>
#include <cstdio>
#include <string>

#include "common/cli.h"

namespace taxirl {

namespace {

Status Required(const std::string& option, const std::string& wanted, const std::string& got) {
  return Status::InvalidArgument(option + ": required " + wanted + ", got " + got);
}

std::string ToString(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%g", value);
  return buffer;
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
  }
  return "?";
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

Status TrainOptions::Validate() const {
  if (Status s = game.Validate(); !s.ok()) return s;
  if (!(gamma > 0.0 && gamma < 1.0)) return Required("gamma", "(0, 1)", ToString(gamma));
  if (Status s = network_shape().Validate(); !s.ok()) return s;
  if (Status s = optimizer_options().Validate(); !s.ok()) return s;
  if (Status s = schedule().Validate(); !s.ok()) return s;
  if (!(grad_clip >= 0.0) || !std::isfinite(grad_clip)) {
    return Required("grad-clip", ">= 0 (0: off)", ToString(grad_clip));
  }
  if (t_max < 1) return Required("t-max", ">= 1", std::to_string(t_max));
  if (a2c_envs < 1) return Required("a2c-envs", ">= 1", std::to_string(a2c_envs));
  if (a2c_steps < 1) return Required("a2c-steps", ">= 1", std::to_string(a2c_steps));
  if (vpg_episodes < 1) return Required("vpg-episodes", ">= 1", std::to_string(vpg_episodes));
  if (!(entropy_beta >= 0.0) || !std::isfinite(entropy_beta)) {
    return Required("entropy-beta", ">= 0", ToString(entropy_beta));
  }
  if (!(value_coefficient >= 0.0) || !std::isfinite(value_coefficient)) {
    return Required("value-coefficient", ">= 0", ToString(value_coefficient));
  }
  if (!(reward_scale > 0.0) || !std::isfinite(reward_scale)) {
    return Required("reward-scale", "> 0", ToString(reward_scale));
  }
  if (max_steps < 0) return Required("max-steps", ">= 0 (0: no limit)", std::to_string(max_steps));
  if (!(max_seconds >= 0.0)) {
    return Required("max-seconds", ">= 0 (0: no limit)", ToString(max_seconds));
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
  if (max_weights_lag < 0 || max_weights_lag > max_staleness) {
    return Required("max-weights-lag",
                    "in [0, max-staleness = " + std::to_string(max_staleness) + "]",
                    std::to_string(max_weights_lag));
  }
  return Status::Ok();
}

void AddTrainOptions(CLI::App* app, TrainOptions* o) {
  cli::AddChoiceOption(
      app, "--algo", {{"a3c", Algorithm::kA3c}, {"a2c", Algorithm::kA2c}, {"vpg", Algorithm::kVpg}},
      &o->algorithm,
      "a3c: n-step actor-critic, asynchronous; a2c: the same, synchronous over "
      "--a2c-envs environments; vpg: REINFORCE over whole episodes");
  cli::AddGameOptions(app, &o->game);
  app->add_option("--gamma", o->gamma, "Discount of the returns, in (0, 1)")->capture_default_str();
  app->add_option("--seed", o->seed, "Seed of every random stream of the run")
      ->capture_default_str();

  cli::AddChoiceOption(app, "--encoding",
                       {{"features", Encoding::kFeatures}, {"onehot", Encoding::kOneHot}},
                       &o->encoding,
                       "Network input: features (row, col, passenger, destination one-hots) or "
                       "onehot (the state index)");
  app->add_option("--hidden", o->hidden, "Hidden layer widths, comma-separated")
      ->delimiter(',')
      ->capture_default_str();
  cli::AddChoiceOption(app, "--activation",
                       {{"relu", Activation::kRelu}, {"tanh", Activation::kTanh}}, &o->activation,
                       "Nonlinearity of the hidden layers");

  cli::AddChoiceOption(app, "--optimizer",
                       {{"rmsprop", OptimizerKind::kRmsProp},
                        {"adam", OptimizerKind::kAdam},
                        {"sgd", OptimizerKind::kSgd}},
                       &o->optimizer, "Optimiser, held by the parameter server");
  app->add_option("--learning-rate", o->learning_rate, "Learning rate at step 0")
      ->capture_default_str();
  cli::AddChoiceOption(app, "--lr-schedule",
                       {{"constant", ScheduleKind::kConstant}, {"linear", ScheduleKind::kLinear}},
                       &o->lr_schedule, "constant, or linear to 0 over --lr-decay-steps");
  app->add_option("--lr-decay-steps", o->lr_decay_steps,
                  "Env steps over which the linear schedule reaches 0 (0: --max-steps)")
      ->capture_default_str();
  app->add_option("--rmsprop-alpha", o->rmsprop_alpha, "RMSProp decay alpha, in [0, 1)")
      ->capture_default_str();
  app->add_option("--rmsprop-epsilon", o->rmsprop_epsilon, "RMSProp eps, under the square root")
      ->capture_default_str();
  app->add_option("--adam-beta1", o->adam_beta1, "Adam beta1")->capture_default_str();
  app->add_option("--adam-beta2", o->adam_beta2, "Adam beta2")->capture_default_str();
  app->add_option("--adam-epsilon", o->adam_epsilon, "Adam epsilon")->capture_default_str();
  app->add_option("--grad-clip", o->grad_clip, "Global gradient-norm clip (0: off)")
      ->capture_default_str();

  app->add_option("--t-max", o->t_max, "a3c: steps per rollout")->capture_default_str();
  app->add_option("--a2c-envs", o->a2c_envs, "a2c: environments per update")->capture_default_str();
  app->add_option("--a2c-steps", o->a2c_steps, "a2c: steps per environment per update")
      ->capture_default_str();
  app->add_option("--vpg-episodes", o->vpg_episodes, "vpg: whole episodes per gradient")
      ->capture_default_str();
  cli::AddChoiceOption(app, "--vpg-baseline",
                       {{"learned", Baseline::kLearned}, {"none", Baseline::kNone}},
                       &o->vpg_baseline, "vpg: subtract a learned value baseline, or none");
  app->add_option("--entropy-beta", o->entropy_beta, "Weight of the entropy bonus")
      ->capture_default_str();
  app->add_option("--value-coefficient", o->value_coefficient,
                  "Weight c_v of the value loss (R - V)^2 / 2")
      ->capture_default_str();
  app->add_option("--reward-scale", o->reward_scale,
                  "Rewards are multiplied by this inside the learner (scores are not)")
      ->capture_default_str();
  cli::AddChoiceOption(app, "--masking", {{"on", Masking::kOn}, {"off", Masking::kOff}},
                       &o->masking, "Invalid-action masking in acting, loss and the greedy policy");

  app->add_option("--max-steps", o->max_steps, "Stop after this many env steps (0: no limit)")
      ->capture_default_str();
  app->add_option("--max-seconds", o->max_seconds, "Stop after this wall time (0: no limit)")
      ->capture_default_str();
  app->add_option("--eval-interval", o->eval_interval,
                  "Updates between exact checks of the greedy policy")
      ->capture_default_str();
  cli::AddChoiceOption(app, "--stop-when-solved",
                       {{"yes", StopWhenSolved::kYes}, {"no", StopWhenSolved::kNo}},
                       &o->stop_when_solved, "Stop at the first exact check with gap < 0.01");
  app->add_option("--max-staleness", o->max_staleness,
                  "Distributed: reject gradients more than this many versions old")
      ->capture_default_str();
  app->add_option("--rollouts-per-push", o->rollouts_per_push,
                  "Distributed a3c/vpg: rollouts a worker sums into one gradient push")
      ->capture_default_str();
  app->add_option("--max-weights-lag", o->max_weights_lag,
                  "Distributed: send a worker fresh weights only when its copy is more than "
                  "this many versions old")
      ->capture_default_str();
  app->add_option("--checkpoint", o->checkpoint, "Save the final model to this file")
      ->capture_default_str();
}

}  // namespace taxirl
