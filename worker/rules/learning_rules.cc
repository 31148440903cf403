#include "worker/rules/learning_rules.h"

#include <bit>
#include <span>
#include <string>

#include "worker/rules/actor_critic.h"
#include "worker/rules/rollout_sum.h"
#include "worker/rules/vpg.h"

namespace taxirl {
namespace {

// The checkpoint stores named 4-word states; the names say what each one is. An episode
// position (state, elapsed steps, return so far) fits in one.
constexpr char kActionStream[] = "rule/actions";
std::string EnvStream(size_t e) { return "rule/env-" + std::to_string(e); }
std::string EnvPosition(size_t e) { return "rule/env-" + std::to_string(e) + "/position"; }

const NamedRngState* Find(const std::vector<NamedRngState>& states, const std::string& name) {
  for (const NamedRngState& state : states) {
    if (state.name == name) return &state;
  }
  return nullptr;
}

Status Missing(const std::string& name) {
  return Status::InvalidArgument("checkpoint: required the rule's state '" + name +
                                 "', got none (saved by another algorithm?)");
}

// The streams of a rule, named: the action stream first, then one per environment.
std::vector<NamedRngState> NameStreams(const std::vector<std::array<uint64_t, 4>>& streams) {
  std::vector<NamedRngState> named;
  for (size_t k = 0; k < streams.size(); ++k) {
    named.push_back({k == 0 ? kActionStream : EnvStream(k - 1), streams[k]});
  }
  return named;
}

Result<std::vector<std::array<uint64_t, 4>>> FindStreams(const std::vector<NamedRngState>& states,
                                                         size_t environments) {
  std::vector<std::array<uint64_t, 4>> streams;
  for (size_t k = 0; k <= environments; ++k) {
    const std::string name = k == 0 ? kActionStream : EnvStream(k - 1);
    const NamedRngState* state = Find(states, name);
    if (state == nullptr) return Missing(name);
    streams.push_back(state->state);
  }
  return streams;
}

// The rollouts of one push, summed: `Rule` is ActorCritic or Vpg.
template <typename Rule>
void SumPush(Rule* rule, int rollouts, RolloutGradient* scratch, RolloutGradient* out) {
  const Eigen::VectorXf& weights = *rule->weights_buffer();
  SumRollouts(
      [rule](std::span<const float> w, RolloutGradient* one) { rule->ComputeGradient(w, one); },
      std::span<const float>(weights.data(), weights.size()), rollouts, scratch, out);
}

class ActorCriticRule final : public LearningRule {
 public:
  ActorCriticRule(const TrainOptions& options, uint64_t seed)
      : rule_(ActorCriticOptionsFrom(options), options.network_shape(), options.game, seed),
        rollouts_(options.rollouts_summed_per_push()) {}

  Eigen::VectorXf* weights_buffer() override { return rule_.weights_buffer(); }
  void ComputePush(RolloutGradient* out) override { SumPush(&rule_, rollouts_, &scratch_, out); }

  std::vector<NamedRngState> SaveState() override {
    std::vector<NamedRngState> state = NameStreams(rule_.rng_states());
    const auto positions = rule_.episode_positions();
    for (size_t e = 0; e < positions.size(); ++e) {
      state.push_back({EnvPosition(e),
                       {static_cast<uint64_t>(positions[e].state),
                        static_cast<uint64_t>(positions[e].elapsed_steps),
                        std::bit_cast<uint64_t>(positions[e].episode_return), 0}});
    }
    return state;
  }

  Status RestoreState(const std::vector<NamedRngState>& state) override {
    const size_t environments = static_cast<size_t>(rule_.options().num_envs);
    auto streams = FindStreams(state, environments);
    if (!streams.ok()) return streams.status();
    std::vector<ActorCritic::EpisodePosition> positions;
    for (size_t e = 0; e < environments; ++e) {
      const NamedRngState* position = Find(state, EnvPosition(e));
      if (position == nullptr) return Missing(EnvPosition(e));
      positions.push_back({static_cast<int>(position->state[0]),
                           static_cast<int>(position->state[1]),
                           std::bit_cast<double>(position->state[2])});
    }
    return rule_.RestoreRollout(*streams, positions);
  }

 private:
  ActorCritic rule_;
  int rollouts_;
  RolloutGradient scratch_;
};

class VpgRule final : public LearningRule {
 public:
  VpgRule(const TrainOptions& options, uint64_t seed)
      : rule_(VpgOptionsFrom(options), options.network_shape(), options.game, seed),
        rollouts_(options.rollouts_summed_per_push()) {}

  Eigen::VectorXf* weights_buffer() override { return rule_.weights_buffer(); }
  void ComputePush(RolloutGradient* out) override { SumPush(&rule_, rollouts_, &scratch_, out); }
  std::vector<NamedRngState> SaveState() override { return NameStreams(rule_.rng_states()); }
  Status RestoreState(const std::vector<NamedRngState>& state) override {
    auto streams = FindStreams(state, 1);
    if (!streams.ok()) return streams.status();
    return rule_.SetRngStates(*streams);
  }

 private:
  Vpg rule_;
  int rollouts_;
  RolloutGradient scratch_;
};

}  // namespace

std::unique_ptr<LearningRule> MakeLearningRule(const TrainOptions& options, uint64_t seed) {
  if (options.algorithm == Algorithm::kVpg) return std::make_unique<VpgRule>(options, seed);
  return std::make_unique<ActorCriticRule>(options, seed);
}

}  // namespace taxirl
