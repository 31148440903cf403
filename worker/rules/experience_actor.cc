#include "worker/rules/experience_actor.h"

#include <bit>
#include <cmath>
#include <string>

#include "common/game/action_choice.h"

namespace taxirl {
namespace {

// The stream of action draws, apart from the environments' streams 0..actor_envs-1.
constexpr uint64_t kActionStream = 1'000'003;

constexpr char kActionStreamName[] = "actor/actions";
std::string EnvStreamName(size_t e) { return "actor/env-" + std::to_string(e); }
std::string EnvPositionName(size_t e) { return EnvStreamName(e) + "/position"; }

const NamedRngState* Find(const std::vector<NamedRngState>& states, const std::string& name) {
  for (const NamedRngState& state : states) {
    if (state.name == name) return &state;
  }
  return nullptr;
}

}  // namespace

ExperienceActor::ExperienceActor(const TrainOptions& options, uint64_t seed)
    : unroll_(options.unroll),
      masking_(options.masking),
      net_(options.network_shape(), options.actor_envs),
      rng_(Rng::DeriveSeed(seed, kActionStream)) {
  for (int e = 0; e < options.actor_envs; ++e) {
    Env env{TaxiWorld(options.game)};
    env.state = env.world.Reset(Rng::DeriveSeed(seed, e)).state;
    envs_.push_back(std::move(env));
  }
  states_scratch_.resize(envs_.size());
}

void ExperienceActor::Collect(ExperienceBatch* out) {
  const int num_envs = static_cast<int>(envs_.size());
  const size_t size = static_cast<size_t>(num_envs) * unroll_;
  out->num_envs = num_envs;
  out->steps = unroll_;
  out->states.resize(size);
  out->actions.resize(size);
  out->rewards.resize(size);
  out->ends.resize(size);
  out->behaviour_log_probs.resize(size);
  out->next_states.resize(size);
  out->episodes_finished = 0;
  out->episode_return_sum = 0.0;
  float probabilities[kNumActions];
  for (int t = 0; t < unroll_; ++t) {
    for (int e = 0; e < num_envs; ++e) states_scratch_[e] = envs_[e].state;
    net_.Forward(states_scratch_);
    for (int e = 0; e < num_envs; ++e) {
      Env& env = envs_[e];
      const size_t i = static_cast<size_t>(e) * unroll_ + t;
      const ActionMask mask = PolicyMask(env.state, masking_);
      MaskedSoftmax(net_.output(e), mask, probabilities);
      const int action = SampleAction(probabilities, &rng_);
      const StepResult result = env.world.Step(action);
      out->states[i] = env.state;
      out->actions[i] = action;
      out->rewards[i] = static_cast<float>(result.reward);
      out->behaviour_log_probs[i] = MaskedLogProbability(net_.output(e), mask, action);
      out->next_states[i] = result.state;
      out->ends[i] = result.terminated  ? SegmentStepEnd::kTerminal
                     : result.truncated ? SegmentStepEnd::kTruncated
                                        : SegmentStepEnd::kContinues;
      env.episode_return += result.reward;
      env.state = result.state;
      if (result.terminated || result.truncated) {
        ++out->episodes_finished;
        out->episode_return_sum += env.episode_return;
        env.episode_return = 0.0;
        env.state = env.world.Reset().state;
      }
    }
  }
}

std::vector<NamedRngState> ExperienceActor::SaveState() {
  std::vector<NamedRngState> state = {{kActionStreamName, rng_.state()}};
  for (size_t e = 0; e < envs_.size(); ++e) {
    const Env& env = envs_[e];
    state.push_back({EnvStreamName(e), envs_[e].world.rng().state()});
    state.push_back(
        {EnvPositionName(e),
         {static_cast<uint64_t>(env.state), static_cast<uint64_t>(env.world.elapsed_steps()),
          std::bit_cast<uint64_t>(env.episode_return), 0}});
  }
  return state;
}

Status ExperienceActor::RestoreState(const std::vector<NamedRngState>& state) {
  auto missing = [](const std::string& name) {
    return Status::InvalidArgument("checkpoint: required the actor's state '" + name +
                                   "', got none (saved by another algorithm?)");
  };
  const NamedRngState* actions = Find(state, kActionStreamName);
  if (actions == nullptr) return missing(kActionStreamName);
  std::vector<const NamedRngState*> streams, positions;
  for (size_t e = 0; e < envs_.size(); ++e) {
    streams.push_back(Find(state, EnvStreamName(e)));
    positions.push_back(Find(state, EnvPositionName(e)));
    if (streams.back() == nullptr) return missing(EnvStreamName(e));
    if (positions.back() == nullptr) return missing(EnvPositionName(e));
    const GameConfig& game = envs_[e].world.config();
    const uint64_t at = positions.back()->state[0], elapsed = positions.back()->state[1];
    if (at >= static_cast<uint64_t>(game.num_states()) ||
        elapsed >= static_cast<uint64_t>(game.time_limit)) {
      return Status::InvalidArgument(
          "checkpoint: required a state and elapsed steps inside the "
          "game, got state " +
          std::to_string(at) + " after " + std::to_string(elapsed) + " steps");
    }
  }
  // Checked first, then applied: a bad checkpoint leaves the actor as it was.
  rng_.set_state(actions->state);
  for (size_t e = 0; e < envs_.size(); ++e) {
    Env& env = envs_[e];
    env.world.rng().set_state(streams[e]->state);
    env.state = static_cast<int>(positions[e]->state[0]);
    env.world.SetState(env.state, static_cast<int>(positions[e]->state[1]));
    env.episode_return = std::bit_cast<double>(positions[e]->state[2]);
  }
  return Status::Ok();
}

}  // namespace taxirl
