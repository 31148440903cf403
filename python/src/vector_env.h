// VectorEnv: N Taxi Worlds stepped together, writing into buffers the caller owns (the
// Python binding, python/src/module.cc, gives it the memory of numpy arrays, so that the
// results reach Python without a copy).
//
// Auto-reset as Gymnasium 1.x's vector API does it, in one of its two modes:
//   - next-step (its default): the step that ends an episode reports its last observation
//     with terminated or truncated set; the next Step() ignores that environment's action,
//     resets it and reports the first observation of the new episode with reward 0 and both
//     flags false;
//   - same-step: the step that ends an episode reports its reward and flags, but the first
//     observation of the next episode; the last one goes to the final-observation buffer,
//     flagged in has_final.
// Environment i is seeded with seeds[i] (Gymnasium's vector reset(seed=s) gives
// environment i the seed s + i).
//
// Allocation-free after construction. Not thread-safe: one VectorEnv per thread.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "common/base/status.h"
#include "common/game/observation.h"
#include "common/game/taxi_world.h"

namespace taxirl::python {

// What an observation is (SPEC 3): the state index, or one of the two 0/1 encodings.
enum class ObservationType { kIndex, kOneHot, kFeatures };

// The width of one observation: 1 for the index (a scalar), else the encoding's width.
int ObservationSize(Game game, ObservationType type);

// Writes the 0/1 encoding of `state` into out[0, width), clearing only the units of
// `previous` (the observation that was there, or nullptr for a zeroed row).
void WriteDenseObservation(Game game, ObservationType type, int state,
                           const SparseObservation* previous, int8_t* out,
                           SparseObservation* written);

enum class AutoresetMode { kNextStep, kSameStep };

// Where Reset() and Step() write, num_envs rows each; owned by the caller, and alive as long
// as the VectorEnv.
struct VectorBuffers {
  int64_t* index_observations;  // the state index per environment (every type)
  int8_t* dense_observations;   // num_envs x ObservationSize() 0/1 units; null for kIndex
  double* rewards;
  uint8_t* terminated;  // 0/1 bytes: numpy's bool layout
  uint8_t* truncated;
  uint8_t* action_masks;  // num_envs x kNumActions 0/1 bytes (SPEC 1's action mask)
  // Same-step mode only (null otherwise): the last observation of an episode that ended in
  // this step (index, and dense rows unless kIndex), valid where has_final is 1.
  int64_t* final_index_observations;
  int8_t* final_dense_observations;
  uint8_t* has_final;
};

class VectorEnv {
 public:
  // `config` must be valid; num_envs >= 1; the dense buffer zeroed.
  VectorEnv(const GameConfig& config, ObservationType type, AutoresetMode mode, int num_envs,
            VectorBuffers buffers);

  int num_envs() const { return static_cast<int>(worlds_.size()); }
  int observation_size() const { return observation_size_; }
  const GameConfig& config() const { return worlds_.front().config(); }

  // Resets every environment; environment i reseeded with seeds[i] (num_envs entries).
  void Reset(std::span<const uint64_t> seeds);
  // Resets every environment, each random stream going on.
  void Reset();
  // One step of every environment, actions[i] for environment i (num_envs entries, each
  // in [0, 6)). An out-of-range action fails before any environment moves.
  Status Step(const int64_t* actions);

  // The state of each environment.
  int state(int env) const { return worlds_[env].state(); }

 private:
  void WriteObservation(int env, int state, ActionMask mask);
  void WriteReset(int env);

  ObservationType type_;
  AutoresetMode mode_;
  int observation_size_;
  std::vector<TaxiWorld> worlds_;
  std::vector<uint8_t> needs_reset_;
  std::vector<SparseObservation> written_;  // the units set in each dense row
  VectorBuffers out_;
};

}  // namespace taxirl::python
