#include "python/src/vector_env.h"

#include <array>
#include <bit>
#include <cstring>
#include <string>

namespace taxirl::python {
namespace {

Encoding EncodingOf(ObservationType type) {
  return type == ObservationType::kOneHot ? Encoding::kOneHot : Encoding::kFeatures;
}

// The 0/1 bytes of every mask, so that writing one is a single 8-byte copy, not six shifts.
constexpr std::array<uint64_t, 64> ComputeMaskBytes() {
  std::array<uint64_t, 64> bytes{};
  for (int bits = 0; bits < 64; ++bits) {
    for (int a = 0; a < kNumActions; ++a) {
      // Little-endian: byte a of the word is action a.
      bytes[bits] |= static_cast<uint64_t>((bits >> a) & 1) << (8 * a);
    }
  }
  return bytes;
}
constexpr auto kMaskBytes = ComputeMaskBytes();
static_assert(std::endian::native == std::endian::little, "kMaskBytes assumes little-endian");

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

VectorEnv::VectorEnv(const GameConfig& config, ObservationType type, AutoresetMode mode,
                     int num_envs, VectorBuffers buffers)
    : type_(type),
      mode_(mode),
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
  std::memcpy(&out_.action_masks[static_cast<size_t>(env) * kNumActions], &kMaskBytes[mask.bits()],
              kNumActions);
}

// A new episode: its first observation, reward 0, both flags false.
void VectorEnv::WriteReset(int env) {
  const Observation obs = worlds_[env].Reset();
  WriteObservation(env, obs.state, obs.action_mask);
  out_.rewards[env] = 0.0;
  out_.terminated[env] = out_.truncated[env] = needs_reset_[env] = 0;
  if (mode_ == AutoresetMode::kSameStep) out_.has_final[env] = 0;
}

void VectorEnv::Reset(std::span<const uint64_t> seeds) {
  for (int env = 0; env < num_envs(); ++env) worlds_[env].rng().Seed(seeds[env]);
  Reset();
}

void VectorEnv::Reset() {
  for (int env = 0; env < num_envs(); ++env) WriteReset(env);
}

Status VectorEnv::Step(const int64_t* actions) {
  // Checked first, without branches (so that it vectorises), and only then searched.
  uint64_t out_of_range = 0;
  for (int env = 0; env < num_envs(); ++env) {
    out_of_range |= static_cast<uint64_t>(actions[env]) >= kNumActions;
  }
  if (out_of_range) [[unlikely]] {
    int env = 0;
    while (actions[env] >= 0 && actions[env] < kNumActions) ++env;
    return Status::InvalidArgument("actions[" + std::to_string(env) +
                                   "]: required an action in [0, 6), got " +
                                   std::to_string(actions[env]));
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
    const bool ended = step.terminated | step.truncated;
    if (mode_ == AutoresetMode::kNextStep) {
      needs_reset_[env] = ended;
      continue;
    }
    out_.has_final[env] = ended;
    if (ended) [[unlikely]] {
      out_.final_index_observations[env] = step.state;
      if (type_ != ObservationType::kIndex) {
        const size_t row = static_cast<size_t>(env) * observation_size_;
        std::memcpy(&out_.final_dense_observations[row], &out_.dense_observations[row],
                    observation_size_);
      }
      const Observation obs = worlds_[env].Reset();
      WriteObservation(env, obs.state, obs.action_mask);
    }
  }
  return Status::Ok();
}

}  // namespace taxirl::python
