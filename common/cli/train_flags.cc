#include "common/cli/train_flags.h"

#include "common/cli/cli.h"

namespace taxirl {
namespace {

// Which learning rule, and its discount.
void AddAlgorithmOptions(CLI::App* app, TrainOptions* o) {
  const cli::HelpGroup group(app, cli::kLearningRuleGroup);
  cli::AddChoiceOption(
      app, "--algo",
      {{"a3c", Algorithm::kA3c},
       {"a2c", Algorithm::kA2c},
       {"vpg", Algorithm::kVpg},
       {"impala", Algorithm::kImpala},
       {"ppo", Algorithm::kPpo}},
      &o->algorithm,
      "a3c: n-step actor-critic, asynchronous; a2c: the same, synchronous over "
      "--a2c-envs environments; vpg: REINFORCE over whole episodes; impala: workers push "
      "experience, the learner learns from it with V-trace; ppo: workers push experience, the "
      "learner makes --ppo-epochs passes of clipped-surrogate minibatch steps over it");
  app->add_option("--gamma", o->gamma, "Discount of the returns, in (0, 1)")->capture_default_str();
}

// The shape of the network.
void AddNetworkOptions(CLI::App* app, TrainOptions* o) {
  const cli::HelpGroup group(app, cli::kNetworkGroup);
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
}

// The parameter server's optimiser and its learning-rate schedule.
void AddOptimizerOptions(CLI::App* app, TrainOptions* o) {
  const cli::HelpGroup group(app, cli::kLearningRuleGroup);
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
}

// What one gradient is made of, and the terms of its loss.
void AddRolloutAndLossOptions(CLI::App* app, TrainOptions* o) {
  const cli::HelpGroup group(app, cli::kLearningRuleGroup);
  app->add_option("--t-max", o->t_max, "a3c: steps per rollout")->capture_default_str();
  app->add_option("--a2c-envs", o->a2c_envs, "a2c: environments per update")->capture_default_str();
  app->add_option("--a2c-steps", o->a2c_steps, "a2c: steps per environment per update")
      ->capture_default_str();
  app->add_option("--vpg-episodes", o->vpg_episodes, "vpg: whole episodes per gradient")
      ->capture_default_str();
  cli::AddChoiceOption(app, "--vpg-baseline",
                       {{"learned", Baseline::kLearned}, {"none", Baseline::kNone}},
                       &o->vpg_baseline, "vpg: subtract a learned value baseline, or none");
  app->add_option(
         "--actor-envs", o->actor_envs,
         "impala, ppo: environments an actor steps together; a push holds a segment of each")
      ->capture_default_str();
  app->add_option("--unroll", o->unroll, "impala, ppo: steps per segment")->capture_default_str();
  app->add_option("--rho-bar", o->rho_bar, "impala: V-trace's clip of the TD error's weight")
      ->capture_default_str();
  app->add_option("--c-bar", o->c_bar, "impala: V-trace's clip of the trace's weight")
      ->capture_default_str();
  app->add_option("--ppo-epochs", o->ppo_epochs, "ppo: passes over each batch")
      ->capture_default_str();
  app->add_option("--ppo-minibatches", o->ppo_minibatches,
                  "ppo: minibatches each pass splits the batch into")
      ->capture_default_str();
  app->add_option("--ppo-clip", o->ppo_clip, "ppo: the clipped surrogate's epsilon")
      ->capture_default_str();
  app->add_option("--gae-lambda", o->gae_lambda, "ppo: GAE's lambda")->capture_default_str();
  cli::AddChoiceOption(app, "--ppo-normalize",
                       {{"minibatch", TrainOptions::AdvantageNormalization::kPerMinibatch},
                        {"none", TrainOptions::AdvantageNormalization::kNone}},
                       &o->ppo_normalize,
                       "ppo: normalise the advantages per minibatch (the paper's), or use them as "
                       "they are");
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
}

// When the run stops, and its seed.
void AddRunOptions(CLI::App* app, TrainOptions* o) {
  const cli::HelpGroup group(app, cli::kRunGroup);
  app->add_option("--seed", o->seed, "Seed of every random stream of the run")
      ->capture_default_str();
  app->add_option("--max-steps", o->max_steps, "Stop after this many env steps (0: no limit)")
      ->capture_default_str();
  app->add_option("--max-seconds", o->max_seconds, "Stop after this wall time (0: no limit)")
      ->capture_default_str();
  app->add_option("--eval-interval", o->eval_interval,
                  "Rollouts between exact checks of the greedy policy (an a3c push sums "
                  "--rollouts-per-push of them)")
      ->capture_default_str();
  cli::AddChoiceOption(app, "--stop-when-solved",
                       {{"yes", StopWhenSolved::kYes}, {"no", StopWhenSolved::kNo}},
                       &o->stop_when_solved, "Stop at the first exact check with gap < 0.01");
}

// How pushes are made and travel: the same in one process and over the service, but for
// the options marked distributed, which one process refuses.
void AddServiceOptions(CLI::App* app, TrainOptions* o) {
  const cli::HelpGroup group(app, cli::kServiceGroup);
  app->add_option("--max-staleness", o->max_staleness,
                  "Reject pushes computed from more than this many versions ago")
      ->capture_default_str();
  app->add_option("--rollouts-per-push", o->rollouts_per_push,
                  "a3c: rollouts a worker (or in-process actor) sums into one push, one update "
                  "(a2c and vpg push one; --vpg-episodes sizes a vpg push)")
      ->capture_default_str();
  app->add_option("--pushes-in-flight", o->pushes_in_flight,
                  "Distributed a3c, vpg: pushes a worker keeps awaiting their answer while it "
                  "computes the next (0: wait for each; in one process there are none)")
      ->check(CLI::Range(0, kMaxPushesInFlight))
      ->capture_default_str();
  app->add_option("--max-weights-lag", o->max_weights_lag,
                  "Distributed: send a worker fresh weights only when its copy is more than "
                  "this many versions old")
      ->capture_default_str();
}

}  // namespace

void AddTrainOptions(CLI::App* app, TrainOptions* o) {
  // In the order --help and --print-config list them, one heading each.
  cli::AddGameOptions(app, &o->game);
  AddAlgorithmOptions(app, o);
  AddNetworkOptions(app, o);
  AddOptimizerOptions(app, o);
  AddRolloutAndLossOptions(app, o);
  AddRunOptions(app, o);
  AddServiceOptions(app, o);
  const cli::HelpGroup group(app, cli::kOutputGroup);
  app->add_option("--checkpoint", o->checkpoint, "Save the final model to this file")
      ->capture_default_str();
}

}  // namespace taxirl
