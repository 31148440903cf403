#include "python/src/vector_env.h"

#include <string>

namespace taxirl::python {
namespace {

Encoding EncodingOf(ObservationType type) {
  return type == ObservationType::kOneHot ? Encoding::kOneHot : Encoding::kFeatures;
}

}  // namespace

int ObservationSize(Game game, ObservationType type) {
  return type == ObservationType::kIndex ? 1 : ObservationWidth(game, EncodingOf(type));
}

void WriteDenseObservation(Game game, ObservationType type, int state,
                           const SparseObservation* previous, int8_t* out,
                           SparseObservation* written) {
  if (previous != nullptr) {
    for (int i = 0; i < previous->size; ++i) out[previous->active[i]] = 0;
  }
  *written = Observe(game, EncodingOf(type), state);
  for (int i = 0; i < written->size; ++i) out[written->active[i]] = 1;
}

VectorEnv::VectorEnv(const GameConfig& config, ObservationType type, int num_envs,
                     VectorBuffers buffers)
    : type_(type),
      observation_size_(ObservationSize(config.game, type)),
      worlds_(num_envs, TaxiWorld(config)),
      needs_reset_(num_envs, 0),
      written_(num_envs),
      out_(buffers) {}

void VectorEnv::WriteObservation(int env, int state, ActionMask mask) {
  out_.index_observations[env] = state;
  if (type_ != ObservationType::kIndex) {
    int8_t* row = &out_.dense_observations[static_cast<size_t>(env) * observation_size_];
    WriteDenseObservation(config().game, type_, state, &written_[env], row, &written_[env]);
  }
  uint8_t* mask_row = &out_.action_masks[static_cast<size_t>(env) * kNumActions];
  for (int a = 0; a < kNumActions; ++a) mask_row[a] = mask.allows(a);
}

// A new episode: its first observation, reward 0, both flags false.
void VectorEnv::WriteReset(int env) {
  const Observation obs = worlds_[env].Reset();
  WriteObservation(env, obs.state, obs.action_mask);
  out_.rewards[env] = 0.0;
  out_.terminated[env] = out_.truncated[env] = needs_reset_[env] = 0;
}

void VectorEnv::Reset(std::span<const uint64_t> seeds) {
  for (int env = 0; env < num_envs(); ++env) worlds_[env].rng().Seed(seeds[env]);
  Reset();
}

void VectorEnv::Reset() {
  for (int env = 0; env < num_envs(); ++env) WriteReset(env);
}

Status VectorEnv::Step(const int64_t* actions) {
  for (int env = 0; env < num_envs(); ++env) {
    if (actions[env] < 0 || actions[env] >= kNumActions) [[unlikely]] {
      return Status::InvalidArgument("actions[" + std::to_string(env) +
                                     "]: required an action in [0, 6), got " +
                                     std::to_string(actions[env]));
    }
  }
  for (int env = 0; env < num_envs(); ++env) {
    if (needs_reset_[env]) [[unlikely]] {
      WriteReset(env);
      continue;
    }
    const StepResult step = worlds_[env].Step(static_cast<int>(actions[env]));
    WriteObservation(env, step.state, step.action_mask);
    out_.rewards[env] = step.reward;
    out_.terminated[env] = step.terminated;
    out_.truncated[env] = step.truncated;
    needs_reset_[env] = step.terminated | step.truncated;
  }
  return Status::Ok();
}

}  // namespace taxirl::python
