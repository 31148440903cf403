// Rng: the one random-number generator of taxirl (xoshiro256**, seeded by splitmix64).
//
// Every random stream in taxirl is an Rng built from an explicit seed, so a seed gives
// the same numbers on every platform: unlike std::uniform_int_distribution, the
// mappings below are fixed. Not thread-safe; give each thread its own Rng.
#pragma once

#include <array>
#include <cstdint>
#include <string>

namespace taxirl {

class Rng {
 public:
  explicit Rng(uint64_t seed = 0) { Seed(seed); }

  void Seed(uint64_t seed) {
    for (uint64_t& word : state_) word = SplitMix64(&seed);
  }

  uint64_t Next() {
    const uint64_t result = RotateLeft(state_[1] * 5, 7) * 9;
    const uint64_t t = state_[1] << 17;
    state_[2] ^= state_[0];
    state_[3] ^= state_[1];
    state_[1] ^= state_[2];
    state_[0] ^= state_[3];
    state_[2] ^= t;
    state_[3] = RotateLeft(state_[3], 45);
    return result;
  }

  // Uniform in [0, n), n > 0 (Lemire's multiply-shift; the bias is below 2^-32 for the
  // small n used here, far under any test's resolution).
  uint32_t UniformInt(uint32_t n) {
    return static_cast<uint32_t>(((Next() >> 32) * static_cast<uint64_t>(n)) >> 32);
  }

  // Uniform in [0, 1) with 53 random bits.
  double UniformDouble() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }

  // The full state, for checkpoints.
  std::array<uint64_t, 4> state() const { return state_; }
  void set_state(const std::array<uint64_t, 4>& state) { state_ = state; }

  // A seed for a derived stream (worker k of a run, say) that does not overlap the parent's.
  static uint64_t DeriveSeed(uint64_t seed, uint64_t stream) {
    uint64_t mixed = seed ^ (0x9E3779B97F4A7C15ULL * (stream + 1));
    return SplitMix64(&mixed);
  }

 private:
  static uint64_t RotateLeft(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  static uint64_t SplitMix64(uint64_t* x) {
    uint64_t z = (*x += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }

  std::array<uint64_t, 4> state_;
};

// The state of one named random stream ("rule/actions", "worker-3/rule/env-0", ...): the
// Rng::state() a checkpoint keeps under that name.
struct NamedRngState {
  std::string name;
  std::array<uint64_t, 4> state{};

  bool operator==(const NamedRngState&) const = default;
};

}  // namespace taxirl
