#include "worker/rules/vpg.h"

#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>

namespace taxirl {

namespace {

constexpr uint64_t kActionStream = 1'000'003;
constexpr uint64_t kEnvironmentStream = 0;

// The network columns of a rule about to be built. Invalid or disagreeing arguments are a
// programmer error (TrainOptions::Validate() bounds every size first): the abort comes
// before the network asks for memory.
int CheckedColumns(const VpgOptions& options, const NetworkShape& shape, const GameConfig& game) {
  const int64_t columns = VpgColumns(options.episodes, game.time_limit);
  if (!options.Validate().ok() || !game.Validate().ok() || shape.game != game.game ||
      columns > kMaxNetworkColumns ||
      ActorCriticNet::WorkSpaceBytes(shape, columns) > kMaxWorkSpaceBytes) {
    std::fprintf(stderr, "Vpg: invalid or disagreeing options\n");
    std::abort();
  }
  return static_cast<int>(columns);
}

}  // namespace

Status VpgOptions::Validate() const {
  if (episodes < 1 || episodes > kMaxVpgEpisodes) {
    return Status::InvalidArgument("vpg: required episodes in [1, " +
                                   std::to_string(kMaxVpgEpisodes) + "], got " +
                                   std::to_string(episodes));
  }
  return loss.Validate("vpg");
}

VpgOptions VpgOptionsFrom(const TrainOptions& o) {
  VpgOptions options;
  options.episodes = o.vpg_episodes;
  options.baseline = o.vpg_baseline;
  options.loss = LossTermsFrom(o);
  return options;
}

void DiscountedReturns(std::span<const float> rewards, float gamma, std::span<float> returns) {
  float next_return = 0.0f;
  for (int t = static_cast<int>(rewards.size()) - 1; t >= 0; --t) {
    next_return = rewards[t] + gamma * next_return;
    returns[t] = next_return;
  }
}

Vpg::Vpg(const VpgOptions& options, const NetworkShape& shape, const GameConfig& game,
         uint64_t seed)
    : options_(options),
      time_limit_(game.time_limit),
      net_(shape, CheckedColumns(options, shape, game)),
      rng_(Rng::DeriveSeed(seed, kActionStream)),
      world_(game) {
  world_.Reset(Rng::DeriveSeed(seed, kEnvironmentStream));
  const int columns = net_.max_batch();
  actions_.resize(columns);
  masks_.resize(columns);
  rewards_.resize(columns);
  returns_.resize(columns);
}

void Vpg::ComputeGradient(std::span<const float> weights, RolloutGradient* out) {
  net_.SetParameters(weights);
  const float scale = static_cast<float>(options_.loss.reward_scale);
  out->env_steps = 0;
  out->episodes_finished = 0;
  out->episode_return_sum = 0.0;

  // 1. Whole episodes with the stochastic masked policy, one network column per step.
  int column = 0;
  float probabilities[kNumActions];
  for (int episode = 0; episode < options_.episodes; ++episode) {
    const int first = column;
    int state = world_.Reset().state;
    double episode_return = 0.0;
    while (true) {
      net_.ForwardAt(column, state);
      const ActionMask mask = PolicyMask(state, options_.loss.masking);
      MaskedSoftmax(net_.output(column), mask, probabilities);
      const int action = SampleAction(probabilities, &rng_);
      const StepResult result = world_.Step(action);
      actions_[column] = action;
      masks_[column] = mask;
      rewards_[column] = static_cast<float>(result.reward) * scale;
      episode_return += result.reward;
      state = result.state;
      ++column;
      if (result.terminated || result.truncated) break;
    }
    ++out->episodes_finished;
    out->episode_return_sum += episode_return;
    // 2. G_t, the discounted return to the end of this episode.
    DiscountedReturns(std::span<const float>(rewards_.data() + first, column - first),
                      static_cast<float>(options_.loss.gamma),
                      std::span<float>(returns_.data() + first, column - first));
  }
  out->env_steps = column;

  // 3. d loss / d outputs: -log pi(a|s) (G - b) - beta H [+ c_v (G - V)^2 / 2], averaged
  // over the episodes.
  const bool learned = options_.baseline == Baseline::kLearned;
  const float inverse_episodes = 1.0f / static_cast<float>(options_.episodes);
  double policy_loss = 0.0, value_loss = 0.0, entropy = 0.0;
  for (int c = 0; c < column; ++c) {
    const float value = net_.value(c);
    const float advantage = returns_[c] - (learned ? value : 0.0f);
    float* g = net_.output_gradient(c);
    float log_probability = 0.0f;
    entropy +=
        PolicyLossGradient(net_.output(c), masks_[c], actions_[c], advantage,
                           static_cast<float>(options_.loss.entropy_beta), g, &log_probability);
    policy_loss -= log_probability * advantage;
    value_loss += 0.5 * (returns_[c] - value) * (returns_[c] - value);
    g[kValueOutput] =
        learned ? -static_cast<float>(options_.loss.value_coefficient) * (returns_[c] - value)
                : 0.0f;
    for (int k = 0; k < kNumOutputs; ++k) g[k] *= inverse_episodes;
  }

  out->policy_loss = policy_loss / column;
  out->value_loss = learned ? value_loss / column : std::numeric_limits<double>::quiet_NaN();
  out->entropy = entropy / column;

  // 4. One backward pass over every step of the batch.
  out->gradient.setZero(net_.num_parameters());
  net_.Backward(column, &out->gradient);
}

std::vector<std::array<uint64_t, 4>> Vpg::rng_states() {
  return {rng_.state(), world_.rng().state()};
}

Status Vpg::SetRngStates(const std::vector<std::array<uint64_t, 4>>& states) {
  if (states.size() != 2) {
    return Status::InvalidArgument("vpg: required 2 random streams, got " +
                                   std::to_string(states.size()));
  }
  rng_.set_state(states[0]);
  world_.rng().set_state(states[1]);
  return Status::Ok();
}

}  // namespace taxirl
