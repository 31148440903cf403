// TrainOptions: every hyper-parameter of a policy-gradient training run, in one struct.
//
// The defaults are a recipe that learns both games in both modes (bench/RESULTS.md,
// "Defaults of the one learning loop", records the 5-seed sweep behind them): invalid-action
// masking, rewards divided by 20, the `features` input, one hidden layer of 256 ReLU units, RMSProp
// at 1.4e-3, t_max 20, entropy 0.01, gradient clip 40. `taxi train` and `taxi-learner` map the
// command line onto it with AddTrainOptions() (common/cli/train_flags.h); this struct does not know
// the command-line library. It is the one place a default is written: the components' option
// structs (ActorCriticOptions, VpgOptions, ParameterServerOptions) default to these values.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "common/base/status.h"
#include "common/game/taxi_world.h"
#include "common/net/actor_critic_net.h"
#include "common/net/optimizer.h"

namespace taxirl {

enum class Algorithm {
  kA3c,  // n-step actor-critic, one environment per worker, asynchronous updates
  kA2c,  // the same rule, synchronous: several environments, one averaged gradient
  kVpg,  // REINFORCE over whole episodes
  // IMPALA (Espeholt et al. 2018): workers only act; the learner computes the update from
  // their experience with V-trace's off-policy correction.
  kImpala,
  // PPO (Schulman et al. 2017): workers only act; the learner makes K epochs of clipped-
  // surrogate minibatch steps over each batch of their experience.
  kPpo,
};
inline constexpr Algorithm kAllAlgorithms[] = {Algorithm::kA3c, Algorithm::kA2c, Algorithm::kVpg,
                                               Algorithm::kImpala, Algorithm::kPpo};
std::string_view AlgorithmName(Algorithm algorithm);  // "a3c", "a2c", "vpg", "impala", "ppo"
// Whether a push of `algorithm` carries experience (common/training/experience.h) rather
// than a gradient.
bool LearnsFromExperience(Algorithm algorithm);

enum class Baseline { kNone, kLearned };
std::string_view BaselineName(Baseline baseline);  // "none", "learned"

enum class StopWhenSolved { kNo, kYes };

// The upper bounds of the sizes in TrainOptions, checked by Validate(). Options reach a
// process from the command line, a config file, TAXIRL_* variables and, for a worker, the
// learner's RegisterReply; every one of these ends in Validate(), so a size that would not
// fit an int or the memory is refused with "required X, got Y" before anything is allocated.
// The network's widths and layers are bounded by NetworkShape::Validate()
// (kMaxHiddenWidth, kMaxHiddenLayers), which a checkpoint's shape passes as well; a
// checkpoint's options map is informational and never read back into TrainOptions.
inline constexpr int kMaxTMax = 100'000;      // a3c steps per rollout
inline constexpr int kMaxA2cEnvs = 4096;      // a2c environments stepped together
inline constexpr int kMaxA2cSteps = 100'000;  // a2c steps per environment per update
inline constexpr int kMaxVpgEpisodes = 4096;  // vpg episodes per gradient

// The most rollouts a worker sums into one push: beyond it a push carries seconds of work.
inline constexpr int kMaxRolloutsPerPush = 1024;
// The most pushes a worker keeps awaiting their answer: each adds a version of staleness.
inline constexpr int kMaxPushesInFlight = 8;
// The largest experience push: 1024 environments of 1000 steps (a batch of a million steps).
inline constexpr int kMaxActorEnvs = 1024;
inline constexpr int kMaxUnroll = 1000;
// PPO's passes over one batch, and the minibatches of each: beyond them one batch would
// hold the learner for seconds.
inline constexpr int kMaxPpoEpochs = 100;
inline constexpr int kMaxPpoMinibatches = 4096;

// Updates between exact checks: a billion is more than any run makes, so larger values
// would only mean "never".
inline constexpr int kMaxEvalInterval = 1'000'000'000;

// Versions a gradient may lag (and a worker's weights, max_weights_lag <= max_staleness):
// beyond a million updates behind, a gradient says nothing about the current weights.
inline constexpr int kMaxStaleness = 1'000'000;

// The columns (states of one rollout) of a learning rule's network, and the bytes of that
// network's work space (ActorCriticNet::WorkSpaceBytes): one rollout must fit well inside
// an int and a worker's memory, whatever product of the bounds above the options make.
inline constexpr int64_t kMaxNetworkColumns = int64_t{1} << 20;
inline constexpr int64_t kMaxWorkSpaceBytes = int64_t{1} << 30;

// The network columns of a rollout: actor-critic's num_envs * t_max steps, num_envs
// bootstrap values and one scratch column (worker/rules/actor_critic.h); vpg's episodes *
// time_limit steps (worker/rules/vpg.h); impala's learner, the actor_envs * unroll steps
// of a batch and at most as many bootstrap states (learner/experience/impala.h, and PPO's
// learner/experience/ppo.h). In int64_t, so that an unchecked product cannot wrap.
int64_t ActorCriticColumns(int num_envs, int t_max);
int64_t VpgColumns(int episodes, int time_limit);
int64_t ImpalaColumns(int actor_envs, int unroll);

struct TrainOptions {
  // --- What is trained ---
  Algorithm algorithm = Algorithm::kA3c;
  GameConfig game;      // --game, --rainy, reward settings, --time-limit
  double gamma = 0.99;  // discount of the returns, (0, 1)
  uint64_t seed = 1;    // every random stream of the run derives from it

  // --- The network ---
  Encoding encoding = Encoding::kFeatures;  // SPEC 3 input; onehot works but is less stable
  // Hidden layer widths. One layer of 256 needs fewer steps than the peers' 128x128 on
  // both games (5 seeds of 5) and costs a quarter of the time: no 128x128 product.
  std::vector<int> hidden = {256};
  Activation activation = Activation::kRelu;

  // --- The optimiser (held by the parameter server) ---
  OptimizerKind optimizer = OptimizerKind::kRmsProp;
  double learning_rate = kDefaultLearningRate;  // common/net/optimizer.h says why
  ScheduleKind lr_schedule = ScheduleKind::kConstant;
  // kLinear: env steps over which the rate falls to 0; 0 means max_steps.
  int64_t lr_decay_steps = 0;
  float rmsprop_alpha = 0.99f;    // SPEC 5's alpha
  float rmsprop_epsilon = 1e-5f;  // SPEC 5's eps, inside the square root
  float adam_beta1 = 0.9f;
  float adam_beta2 = 0.999f;
  float adam_epsilon = 1e-8f;
  // Global L2 norm the gradient is clipped to before it is applied; 0 turns clipping off.
  double grad_clip = 40.0;

  // --- The learning rule ---
  int t_max = 20;        // a3c: steps per rollout (fewer at the end of an episode)
  int a2c_envs = 16;     // a2c: environments stepped together
  int a2c_steps = 5;     // a2c: steps per environment per update
  int vpg_episodes = 4;  // vpg: whole episodes per gradient
  Baseline vpg_baseline = Baseline::kLearned;  // vpg: learned value baseline or none
  // impala, ppo: environments a worker (or in-process actor) steps together; a push holds
  // one segment of each, and the learner makes one update (one version) of the whole push.
  int actor_envs = 16;
  int unroll = 20;           // impala, ppo: steps per segment (IMPALA's unroll length)
  double rho_bar = 1.0;      // impala: V-trace's clip of the TD error's importance weight
  double c_bar = 1.0;        // impala: V-trace's clip of the trace's importance weight
  int ppo_epochs = 4;        // ppo: passes over each batch (the paper's K)
  int ppo_minibatches = 4;   // ppo: minibatches each pass splits the batch into
  double ppo_clip = 0.2;     // ppo: the surrogate's clip epsilon
  double gae_lambda = 0.95;  // ppo: GAE's lambda
  // ppo: advantages normalised per minibatch (SPEC 8). With it, 4 of 30 classic seeds
  // stall at a gap of 52 for 1.5 M steps; without, 30 of 30 solve (bench/RESULTS.md).
  enum class AdvantageNormalization { kPerMinibatch, kNone };
  AdvantageNormalization ppo_normalize = AdvantageNormalization::kPerMinibatch;
  double entropy_beta = 0.01;      // weight of the entropy bonus
  double value_coefficient = 0.5;  // c_v, weight of the value loss (R - V)^2 / 2
  // Rewards are multiplied by this before they enter the returns (the critic's scale);
  // scores and reported returns stay in the game's own rewards.
  double reward_scale = 0.05;
  Masking masking = Masking::kOn;  // invalid-action masking (SPEC 5)

  // --- When to stop, how to watch ---
  int64_t max_steps = 20'000'000;  // env steps; 0 means no limit
  double max_seconds = 0.0;        // wall time; 0 means no limit
  // Rollouts between exact checks of the greedy policy (an a3c push sums rollouts_per_push
  // of them, an a2c or vpg push is one): updates_per_check() derives the update count.
  int eval_interval = 100;
  StopWhenSolved stop_when_solved = StopWhenSolved::kYes;  // stop at the first solved check

  // --- How pushes are made and travel ---
  // In one process and over the service alike, a run's workers (or in-process actors) each
  // compute pushes from the weights they hold and the parameter server applies each push
  // as one update.
  int max_staleness = 16;  // a push from more than this many versions ago is rejected
  // a3c: rollouts summed into one push, all from the same weights (a2c and vpg: see
  // rollouts_summed_per_push()). More work per update amortises a round trip and lowers
  // the gradient's variance; 1 is the paper's one update per rollout. bench/RESULTS.md
  // holds the sweep behind the default.
  int rollouts_per_push = 16;
  // Pushes a worker may keep awaiting their answer while it computes the next (a3c, vpg;
  // an a2c step always waits). 0: one rollout, one round trip, as in the paper; each more
  // hides a round trip and adds about one version of staleness. Distributed only: in one
  // process an actor's push is applied before the next is computed.
  int pushes_in_flight = 2;
  // The learner sends fresh weights with an Ack only when the worker's copy is more than
  // this many versions behind; 0: whenever there are newer ones. Distributed only.
  int max_weights_lag = 0;

  // --- Checkpoints (common/files/checkpoint.h) ---
  std::string checkpoint;  // file to save the final model to; empty: none

  // Derived values.
  NetworkShape network_shape() const;
  OptimizerOptions optimizer_options() const;
  LearningRateSchedule schedule() const;
  // Rollouts a worker sums into one push: a3c's rollouts_per_push; one for a2c (its step is
  // the mean over the workers) and for vpg, whose rollout is already a batch of whole
  // episodes (vpg_episodes sizes its push: summing batches cost 3x the env steps to solve).
  int rollouts_summed_per_push() const;
  // Updates between exact checks: eval_interval rollouts' worth (at least one), so that a
  // check comes after as many env steps whatever a push sums.
  int updates_per_check() const;

  // The network columns of this algorithm's rollout (ActorCriticColumns, VpgColumns).
  int64_t network_columns() const;

  // Says which field is wrong: "required X, got Y". Every size is bounded above (the
  // constants at the top of this file).
  Status Validate() const;

  // Every field as `option -> value`, named as the command-line option and written as the
  // config file writes it ("algo" -> "a3c", "hidden" -> "[256]", "rainy" -> "off"): the
  // options map of a checkpoint. tests/common/cli/train_flags_test.cc holds it to the flags.
  std::map<std::string, std::string> OptionValues() const;
};

}  // namespace taxirl
