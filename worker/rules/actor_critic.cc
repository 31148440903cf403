#include "worker/rules/actor_critic.h"

#include <cstdio>
#include <cstdlib>
#include <string>

namespace taxirl {

namespace {

// The stream of action draws, apart from the environments' streams 0..num_envs-1.
constexpr uint64_t kActionStream = 1'000'003;

// The network columns of a rule about to be built. Invalid or disagreeing arguments are a
// programmer error (TrainOptions::Validate() bounds every size first): the abort comes
// before the network asks for memory.
int CheckedColumns(const ActorCriticOptions& options, const NetworkShape& shape,
                   const GameConfig& game) {
  const int64_t columns = ActorCriticColumns(options.num_envs, options.t_max);
  if (!options.Validate().ok() || !game.Validate().ok() || shape.game != game.game ||
      ActorCriticNet::WorkSpaceBytes(shape, columns) > kMaxWorkSpaceBytes) {
    std::fprintf(stderr, "ActorCritic: invalid or disagreeing options\n");
    std::abort();
  }
  return static_cast<int>(columns);
}

}  // namespace

Status ActorCriticOptions::Validate() const {
  if (num_envs < 1) {
    return Status::InvalidArgument("actor-critic: required num_envs >= 1, got " +
                                   std::to_string(num_envs));
  }
  if (t_max < 1) {
    return Status::InvalidArgument("actor-critic: required t_max >= 1, got " +
                                   std::to_string(t_max));
  }
  if (const int64_t columns = ActorCriticColumns(num_envs, t_max); columns > kMaxNetworkColumns) {
    return Status::InvalidArgument("actor-critic: required num_envs * (t_max + 1) + 1 <= " +
                                   std::to_string(kMaxNetworkColumns) + ", got " +
                                   std::to_string(columns));
  }
  return loss.Validate("actor-critic");
}

ActorCriticOptions ActorCriticOptionsFrom(const TrainOptions& o) {
  ActorCriticOptions options;
  if (o.algorithm == Algorithm::kA2c) {
    options.num_envs = o.a2c_envs;
    options.t_max = o.a2c_steps;
  } else {
    options.num_envs = 1;
    options.t_max = o.t_max;
  }
  options.loss = LossTermsFrom(o);
  return options;
}

void NStepReturns(std::span<const float> rewards, std::span<const StepEnd> ends,
                  std::span<const float> truncation_values, float bootstrap_value, float gamma,
                  std::span<float> returns) {
  float next_return = bootstrap_value;
  for (int t = static_cast<int>(rewards.size()) - 1; t >= 0; --t) {
    switch (ends[t]) {
      case StepEnd::kTerminal:
        next_return = rewards[t];
        break;
      case StepEnd::kTruncated:
        next_return = rewards[t] + gamma * truncation_values[t];
        break;
      case StepEnd::kContinues:
        next_return = rewards[t] + gamma * next_return;
        break;
    }
    returns[t] = next_return;
  }
}

ActorCritic::ActorCritic(const ActorCriticOptions& options, const NetworkShape& shape,
                         const GameConfig& game, uint64_t seed)
    : options_(options),
      // Columns: t * num_envs + e for the steps, then num_envs bootstrap columns, then one
      // scratch column for the value of a truncated state.
      net_(shape, CheckedColumns(options, shape, game)),
      rng_(Rng::DeriveSeed(seed, kActionStream)) {
  for (int e = 0; e < options.num_envs; ++e) {
    Env env{TaxiWorld(game)};
    env.state = env.world.Reset(Rng::DeriveSeed(seed, e)).state;
    envs_.push_back(std::move(env));
  }
  const int columns = options.num_envs * options.t_max;
  actions_.resize(columns);
  masks_.resize(columns);
  rewards_.resize(columns);
  ends_.resize(columns);
  truncation_values_.resize(columns);
  returns_.resize(columns);
  states_scratch_.resize(options.num_envs);
  env_rewards_.resize(options.t_max);
  env_truncation_values_.resize(options.t_max);
  env_returns_.resize(options.t_max);
  env_ends_.resize(options.t_max);
}

void ActorCritic::ComputeGradient(std::span<const float> weights, RolloutGradient* out) {
  net_.SetParameters(weights);
  const int num_envs = options_.num_envs;
  // 1. Act for up to t_max steps with the stochastic masked policy.
  const int steps = Act(out);
  out->env_steps = static_cast<int64_t>(steps) * num_envs;

  // 2. V at the cut: the state each environment is in now (unused after an episode end).
  for (int e = 0; e < num_envs; ++e) states_scratch_[e] = envs_[e].state;
  net_.Forward(states_scratch_, num_envs * options_.t_max);

  // 3. n-step returns per environment, then the loss gradient at the outputs.
  LossGradient(steps, out);

  // 4. Backpropagate through every step of the rollout at once.
  out->gradient.setZero(net_.num_parameters());
  net_.Backward(steps * num_envs, &out->gradient);
}

int ActorCritic::Act(RolloutGradient* out) {
  const int num_envs = options_.num_envs;
  const float scale = static_cast<float>(options_.loss.reward_scale);
  const int truncation_column = num_envs * (options_.t_max + 1);
  // A3C's single worker ends its rollout with the episode; A2C's environments go on.
  const bool rollout_ends_with_episode = num_envs == 1;
  out->env_steps = 0;
  out->episodes_finished = 0;
  out->episode_return_sum = 0.0;
  int steps = 0;
  bool episode_ended = false;
  float probabilities[kNumActions];
  while (steps < options_.t_max && !(rollout_ends_with_episode && episode_ended)) {
    for (int e = 0; e < num_envs; ++e) states_scratch_[e] = envs_[e].state;
    net_.Forward(states_scratch_, steps * num_envs);
    for (int e = 0; e < num_envs; ++e) {
      const int column = steps * num_envs + e;
      Env& env = envs_[e];
      const ActionMask mask = PolicyMask(env.state, options_.loss.masking);
      MaskedSoftmax(net_.output(column), mask, probabilities);
      const int action = SampleAction(probabilities, &rng_);
      const StepResult result = env.world.Step(action);
      actions_[column] = action;
      masks_[column] = mask;
      rewards_[column] = static_cast<float>(result.reward) * scale;
      env.episode_return += result.reward;
      ends_[column] = StepEnd::kContinues;
      env.state = result.state;
      if (result.terminated || result.truncated) {
        if (result.truncated && !result.terminated) {
          // The time limit is not a terminal state: bootstrap from V of where it stopped.
          ends_[column] = StepEnd::kTruncated;
          net_.ForwardAt(truncation_column, result.state);
          truncation_values_[column] = net_.value(truncation_column);
        } else {
          ends_[column] = StepEnd::kTerminal;
        }
        ++out->episodes_finished;
        out->episode_return_sum += env.episode_return;
        env.episode_return = 0.0;
        env.state = env.world.Reset().state;
        episode_ended = true;
      }
    }
    ++steps;
  }
  return steps;
}

void ActorCritic::LossGradient(int steps, RolloutGradient* out) {
  const int num_envs = options_.num_envs;
  const float gamma = static_cast<float>(options_.loss.gamma);
  const int bootstrap_column = num_envs * options_.t_max;
  const float inverse_envs = 1.0f / static_cast<float>(num_envs);
  double policy_loss = 0.0, value_loss = 0.0, entropy = 0.0;
  for (int e = 0; e < num_envs; ++e) {
    for (int t = 0; t < steps; ++t) {
      const int column = t * num_envs + e;
      env_rewards_[t] = rewards_[column];
      env_ends_[t] = ends_[column];
      env_truncation_values_[t] = truncation_values_[column];
    }
    NStepReturns(std::span<const float>(env_rewards_.data(), steps),
                 std::span<const StepEnd>(env_ends_.data(), steps),
                 std::span<const float>(env_truncation_values_.data(), steps),
                 net_.value(bootstrap_column + e), gamma,
                 std::span<float>(env_returns_.data(), steps));
    for (int t = 0; t < steps; ++t) {
      const int column = t * num_envs + e;
      const float value = net_.value(column);
      const float advantage = env_returns_[t] - value;
      float* g = net_.output_gradient(column);
      // -log pi(a|s) A - beta H, then c_v (R - V)^2 / 2, whose derivative in V is -c_v (R - V).
      float log_probability = 0.0f;
      entropy +=
          PolicyLossGradient(net_.output(column), masks_[column], actions_[column], advantage,
                             static_cast<float>(options_.loss.entropy_beta), g, &log_probability);
      policy_loss -= log_probability * advantage;
      value_loss += 0.5 * advantage * advantage;
      g[kValueOutput] = -static_cast<float>(options_.loss.value_coefficient) * advantage;
      if (num_envs > 1) {
        for (int k = 0; k < kNumOutputs; ++k) g[k] *= inverse_envs;
      }
    }
  }
  const double inverse_steps = 1.0 / static_cast<double>(out->env_steps);
  out->policy_loss = policy_loss * inverse_steps;
  out->value_loss = value_loss * inverse_steps;
  out->entropy = entropy * inverse_steps;
}

std::vector<ActorCritic::EpisodePosition> ActorCritic::episode_positions() const {
  std::vector<EpisodePosition> positions;
  for (const Env& env : envs_) {
    positions.push_back({env.state, env.world.elapsed_steps(), env.episode_return});
  }
  return positions;
}

Status ActorCritic::RestoreRollout(const std::vector<std::array<uint64_t, 4>>& states,
                                   const std::vector<EpisodePosition>& positions) {
  if (states.size() != envs_.size() + 1) {
    return Status::InvalidArgument("actor-critic: required " + std::to_string(envs_.size() + 1) +
                                   " random streams, got " + std::to_string(states.size()));
  }
  if (positions.size() != envs_.size()) {
    return Status::InvalidArgument("actor-critic: required " + std::to_string(envs_.size()) +
                                   " episode positions, got " + std::to_string(positions.size()));
  }
  for (size_t e = 0; e < envs_.size(); ++e) {
    const EpisodePosition& position = positions[e];
    if (position.state < 0 || position.state >= envs_[e].world.config().num_states() ||
        position.elapsed_steps < 0 ||
        position.elapsed_steps >= envs_[e].world.config().time_limit) {
      return Status::InvalidArgument(
          "actor-critic: required a state and elapsed steps inside "
          "the game, got state " +
          std::to_string(position.state) + " after " + std::to_string(position.elapsed_steps) +
          " steps");
    }
  }
  // Checked first, then applied: a bad checkpoint leaves the rule as it was.
  rng_.set_state(states[0]);
  for (size_t e = 0; e < envs_.size(); ++e) {
    envs_[e].world.rng().set_state(states[e + 1]);
    envs_[e].world.SetState(positions[e].state, positions[e].elapsed_steps);
    envs_[e].state = positions[e].state;
    envs_[e].episode_return = positions[e].episode_return;
  }
  return Status::Ok();
}

std::vector<std::array<uint64_t, 4>> ActorCritic::rng_states() {
  std::vector<std::array<uint64_t, 4>> states = {rng_.state()};
  for (Env& env : envs_) states.push_back(env.world.rng().state());
  return states;
}

Status ActorCritic::SetRngStates(const std::vector<std::array<uint64_t, 4>>& states) {
  if (states.size() != envs_.size() + 1) {
    return Status::InvalidArgument("actor-critic: required " + std::to_string(envs_.size() + 1) +
                                   " random streams, got " + std::to_string(states.size()));
  }
  rng_.set_state(states[0]);
  for (size_t e = 0; e < envs_.size(); ++e) {
    envs_[e].world.rng().set_state(states[e + 1]);
    envs_[e].state = envs_[e].world.Reset().state;
    envs_[e].episode_return = 0.0;
  }
  return Status::Ok();
}

}  // namespace taxirl
